// What the console tells the operator, all through notice(text, kind):
// - "note" (the default): kept in the notices list (#notices, newest first), with the time;
// - "alert": the page's error line (#error, role="alert": announced at once), with the time;
// - "status": said by the announcer (#announcer, role="status", visually hidden), as is.
// And ignored(): a message from the service the console could not read, noticed sparingly.

import { $ } from "/static/dom.js";

const NOTICES_KEPT = 8; // the list keeps the newest this many
const IGNORED_NOTICED_EVERY = 100; // an ignored message is noticed the 1st time, then every 100th

let ignoredCount = 0; // messages ignored since the page loaded

/** Tell the operator ``text``: as a "note", an "alert" or a "status" (see above). */
export function notice(text, kind = "note") {
  if (kind === "note") {
    const list = $("notices");
    const item = document.createElement("li");
    item.textContent = `${new Date().toLocaleTimeString()} ${text}`;
    list.prepend(item);
    while (list.children.length > NOTICES_KEPT) list.lastChild.remove();
  } else if (kind === "alert") {
    const line = $("error");
    line.textContent = `${new Date().toLocaleTimeString()} ${text}`;
    line.hidden = false;
  } else if (kind === "status") {
    $("announcer").textContent = text;
  } else {
    throw new Error(`no notice of kind ${kind}`);
  }
}

/**
 * A message from the service ignored (unreadable or malformed): counted, and noticed the
 * first time and every IGNORED_NOTICED_EVERY-th, in ``describe(count)``'s words.
 */
export function ignored(describe) {
  ignoredCount += 1;
  if (ignoredCount === 1 || ignoredCount % IGNORED_NOTICED_EVERY === 0) notice(describe(ignoredCount));
}
