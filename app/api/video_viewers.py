"""The consoles receiving the camera's video, watched like the websockets of their sessions.

Each answered offer is a :class:`VideoViewer` of the session that made it. The session
watch (:mod:`app.api.session_watch`) checks it with the websockets, and a logout through
this service ends it at once (:meth:`VideoViewers.end_session`): its peer connection is
then closed, so a logged-out console receives no more frames within a second. A session
keeps at most ``PER_SESSION`` peers; a new offer beyond that (a console that reconnected)
closes the session's oldest.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # aiortc loads only when a camera is configured
    from app.video.video_peers import VideoPeers

PER_SESSION = 2  # video peers of one session at once (a reconnect overlaps the old one)


@dataclass(eq=False)
class VideoViewer:
    """One console's video peer: whose session it is, and the event that ends it."""

    operator: str
    session: str  # SHA-256 of the session token that made the offer
    peer_id: str
    ended: asyncio.Event = field(default_factory=asyncio.Event)


class VideoViewers:
    """The open viewers of one service's :class:`VideoPeers` (on the web server's loop)."""

    def __init__(self, peers: VideoPeers) -> None:
        self.peers = peers
        self._viewers: list[VideoViewer] = []
        self._tasks: set[asyncio.Task[None]] = set()

    def add(self, operator: str, session: str, peer_id: str) -> VideoViewer:
        """Watch a new peer of ``session``; closes the session's oldest beyond PER_SESSION."""
        viewer = VideoViewer(operator, session, peer_id)
        same = [v for v in self.watched() if v.session == session]
        for old in same[: max(0, len(same) - PER_SESSION + 1)]:
            old.ended.set()
        self._viewers.append(viewer)
        task = asyncio.get_running_loop().create_task(self._close_when_ended(viewer))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)
        return viewer

    def watched(self) -> tuple[VideoViewer, ...]:
        """The viewers whose peer is still open (the session watch's list)."""
        self._viewers = [v for v in self._viewers if self.peers.alive(v.peer_id) and not v.ended.is_set()]
        return tuple(self._viewers)

    def end_session(self, session: str) -> int:
        """End every viewer of the session with token digest ``session``; how many."""
        ended = [v for v in self._viewers if v.session == session and not v.ended.is_set()]
        for viewer in ended:
            viewer.ended.set()
        return len(ended)

    async def _close_when_ended(self, viewer: VideoViewer) -> None:
        while not viewer.ended.is_set():
            if not self.peers.alive(viewer.peer_id):
                return
            try:
                await asyncio.wait_for(viewer.ended.wait(), 1.0)
            except TimeoutError:
                continue
        self.peers.close(viewer.peer_id)

    async def stop(self) -> None:
        """Stop watching (the peers are closed by :meth:`VideoPeers.stop`)."""
        for task in list(self._tasks):
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
