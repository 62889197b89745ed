// The newest recordings this operator may download (#recordings), each a link to its MCAP
// file (and to its camera video's); read again when the session's recording changes.

import { $ } from "/static/dom.js";
import { api } from "/static/rest.js";

const RECORDINGS_SHOWN = 10; // the newest this many are listed

/** The recordings list. */
export class Recordings {
  constructor() {
    this.file = null; // the session's recording file in the last state (null: none)
  }

  /** A state: a recording that ended (or began) shows in the list. */
  onState(s) {
    const file = s.recording ? s.recording.file : null;
    if (file === this.file) return;
    this.file = file;
    this.refresh();
  }

  /** Read the list again from the service. */
  async refresh() {
    const answer = await api("GET", "/api/recordings");
    const list = $("recordings");
    if (!answer.ok || !Array.isArray(answer.data)) {
      list.replaceChildren();
      return;
    }
    const items = answer.data.slice(-RECORDINGS_SHOWN).reverse().map((r) => {
      const item = document.createElement("li");
      const when = r.start ? new Date(r.start).toLocaleString() : r.id;
      const label = `${when} · ${r.operator} · ${r.tool} · ${(r.bytes / 1e6).toFixed(1)} MB`;
      if (r.finished) {
        const link = document.createElement("a");
        link.href = `/api/recordings/${encodeURIComponent(r.id)}`;
        link.download = `${r.id}.mcap`;
        link.textContent = label;
        item.append(link);
        if (r.video_bytes) { // the session's camera video, a second file for Foxglove
          const video = document.createElement("a");
          video.href = `/api/recordings/${encodeURIComponent(r.id)}/video`;
          video.download = `${r.id}-video.mcap`;
          video.textContent = `video ${(r.video_bytes / 1e6).toFixed(1)} MB`;
          item.append(" · ", video);
        }
      } else {
        item.textContent = `${label} (recording)`;
      }
      return item;
    });
    list.replaceChildren(...items);
  }
}
