"""``GET /api/recordings``, ``GET`` and ``DELETE /api/recordings/{id}``, ``GET
/api/recordings/{id}/video``: the session recordings and their camera videos.

An operator sees and downloads their own recordings, an admin everyone's; only an admin
deletes. A recording is one MCAP file (``app/recording``); its id is the file's name,
which only the service makes, so an id that is not one (``../``, an absolute path) is
simply not found. The recording in progress is listed (``end`` null) but can be neither
downloaded nor deleted until its session ends (409).
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Path, Response
from fastapi.responses import FileResponse

from app.api.deps import AdminOperator, CurrentOperator, ServiceDep
from app.api.messages import RecordingItem
from app.recording.recordings_folder import describe, is_finished, list_recordings, recording_path
from app.recording.video_file import video_path
from app.store.repository import OperatorRecord

router = APIRouter(prefix="/api", tags=["recordings"])
RecordingId = Annotated[str, Path(max_length=80, description="a recording's id, from GET /api/recordings")]


def _visible_to(caller: OperatorRecord, operator: str) -> bool:
    return caller.role == "admin" or caller.name == operator


@router.get("/recordings", response_model=list[RecordingItem])
def read_recordings(caller: CurrentOperator, service: ServiceDep) -> list[RecordingItem]:
    """The recordings, oldest first: the caller's own, or everyone's for an admin."""
    folder = service.settings.resolved_recordings_dir
    return [
        RecordingItem(
            id=info.id,
            operator=info.operator,
            tool=info.tool,
            start=info.start,
            end=info.end,
            bytes=info.bytes,
            finished=info.finished,
            video_bytes=info.video_bytes,
        )
        for info in list_recordings(folder)
        if _visible_to(caller, info.operator)
    ]


def _finished_recording(caller: OperatorRecord, service: ServiceDep, recording_id: str):
    path = recording_path(service.settings.resolved_recordings_dir, recording_id)
    info = describe(path) if path is not None else None
    if path is None or info is None:
        raise HTTPException(404, f"no recording {recording_id!r}")
    if not _visible_to(caller, info.operator):
        raise HTTPException(403, "an operator may only read their own recordings")
    if not info.finished:
        raise HTTPException(409, "this session is still being recorded")
    return path


@router.get(
    "/recordings/{recording_id}",
    response_class=FileResponse,
    responses={200: {"content": {"application/octet-stream": {}}, "description": "the MCAP file"}},
)
def download_recording(
    recording_id: RecordingId, caller: CurrentOperator, service: ServiceDep
) -> FileResponse:
    """The recording's MCAP file, streamed (open it in Foxglove or Lichtblick)."""
    path = _finished_recording(caller, service, recording_id)
    return FileResponse(path, media_type="application/octet-stream", filename=path.name)


@router.get(
    "/recordings/{recording_id}/video",
    response_class=FileResponse,
    responses={200: {"content": {"application/octet-stream": {}}, "description": "the MCAP file"}},
)
def download_recording_video(
    recording_id: RecordingId, caller: CurrentOperator, service: ServiceDep
) -> FileResponse:
    """The session's camera video, ``foxglove.CompressedVideo`` in its own MCAP file (open
    it in Foxglove together with the recording); 404 when the session had no camera."""
    path = _finished_recording(caller, service, recording_id)
    video = video_path(path.parent, recording_id)
    if not video.is_file():
        raise HTTPException(404, f"the recording {recording_id!r} has no camera video")
    if not is_finished(video):
        raise HTTPException(409, "this session's video is still being written")
    return FileResponse(video, media_type="application/octet-stream", filename=f"{recording_id}-video.mcap")


@router.delete("/recordings/{recording_id}", status_code=204)
def delete_recording(recording_id: RecordingId, admin: AdminOperator, service: ServiceDep) -> Response:
    """Delete a finished recording and its camera video (admin only)."""
    path = _finished_recording(admin, service, recording_id)
    path.unlink(missing_ok=True)
    video_path(path.parent, recording_id).unlink(missing_ok=True)
    return Response(status_code=204)
