"""The consoles' WebRTC peers in the web process: the camera's sources, the consoles'
viewers, their input channels and the session's video file, started and stopped with the
service (``LCP_CAMERA_SOURCE``).

Without a camera the peers still run, to carry the consoles' input channels
(:mod:`app.api.input_channels`), but no camera is opened and nothing is recorded.
"""

from __future__ import annotations

import asyncio
import logging
from typing import TYPE_CHECKING

from app.api.input_channels import InputChannels
from app.api.video_viewers import VideoViewers
from app.service import Service
from app.settings import Settings

if TYPE_CHECKING:
    from app.video.video_recorder import VideoRecorder

log = logging.getLogger(__name__)
RECORDING_FOLLOW_S = 0.1  # [s] how soon a session's video follows its recording's start and end


class CameraVideo:
    """The running peers (and camera, if any) of one service."""

    def __init__(self, viewers: VideoViewers, recorder: VideoRecorder | None) -> None:
        self.viewers = viewers
        self.recorder = recorder

    @classmethod
    def start(cls, settings: Settings, channels: InputChannels) -> CameraVideo:
        """Open the camera (and its right eye) if there is one, start the peers (their input
        channels go to ``channels``) and, with a camera and recordings on, the video
        recorder."""
        from app.video.camera_source import CameraSource
        from app.video.source_spec import parse_source
        from app.video.video_peers import IceServer, VideoPeers
        from app.video.video_recorder import VideoRecorder

        eyes = []
        if settings.camera_source.strip().lower() != "none":
            eyes.append((settings.camera_source, "camera-source"))
        if eyes and settings.camera_source_right.strip().lower() != "none":
            eyes.append((settings.camera_source_right, "camera-source-right"))
        cameras = [
            CameraSource(
                parse_source(eye),
                fps=settings.camera_fps,
                width=settings.camera_width,
                height=settings.camera_height,
                options=settings.camera_options,
                name=name,
            )
            for eye, name in eyes
        ]
        source = cameras[0] if cameras else None
        right = cameras[1:]
        if cameras and settings.control_cpu is None:
            # Measured (docs/performance.md, "Video"): unpinned, capture and encoding raise the
            # control tick's p99 by about 1.4×; with the control process on a CPU of its own,
            # not at all.
            log.warning(
                "the camera's capture and encoding share the control process's CPUs: on a cell "
                "PC give the control process a CPU of its own (LCP_CONTROL_CPU, docs/deployment.md)"
            )
        peers = VideoPeers(
            source,
            right=right[0] if right else None,
            ice_servers=tuple(
                IceServer(
                    urls=(s["urls"],) if isinstance(s["urls"], str) else tuple(s["urls"]),
                    username=str(s["username"]) if "username" in s else None,
                    credential=str(s["credential"]) if "credential" in s else None,
                )
                for s in settings.ice_servers
            ),
            codec=settings.video_codec,
            max_bitrate_bps=settings.video_max_bitrate_kbps * 1000,
            max_peers=settings.video_max_viewers,
            on_input=channels.receive,
        )
        channels.peers = peers
        for eye in peers.eyes:
            eye.start()
        peers.start()
        recorder = None
        if settings.recording and source is not None:
            recorder = VideoRecorder(
                source, settings.resolved_recordings_dir, fps=settings.camera_fps, right=peers.right
            )
            recorder.start()
        return cls(VideoViewers(peers), recorder)

    async def follow_recordings(self, service: Service) -> None:
        """Tell the video recorder which session recording is being made, until cancelled."""
        if self.recorder is None:
            return
        while True:
            state = service.control.state()
            facts = state.recording if state is not None else None
            self.recorder.follow(facts.file if facts is not None and facts.error is None else None)
            await asyncio.sleep(RECORDING_FOLLOW_S)

    async def stop(self) -> None:
        """Finish the session's video, close every peer, stop the cameras."""
        if self.recorder is not None:
            self.recorder.stop()
        await self.viewers.stop()
        self.viewers.peers.stop()
        for eye in self.viewers.peers.eyes:
            eye.stop()
