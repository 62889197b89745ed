"""``GET /api/video`` and ``POST /api/video/offer``: the camera's live video over WebRTC.

The console asks for the camera's status every second and, when a camera is configured,
sends its WebRTC offer here (every ICE candidate gathered) and gets the answer back with
the service's candidates: one REST round trip, behind the same session check as every
other route. A logout or an ended session closes that console's peer
(:mod:`app.api.video_viewers`). Without a camera (``LCP_CAMERA_SOURCE=none``) an offer is a
404 and the console keeps the rendered camera view.
"""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, HTTPException, Request

from app.api.deps import CurrentSession
from app.api.messages import IceServerItem, VideoAnswer, VideoOffer, VideoStatus
from app.api.video_viewers import VideoViewers
from app.store.token_digest import token_digest

router = APIRouter(prefix="/api/video", tags=["video"])
ANSWER_TIMEOUT_S = 10.0  # [s] aiortc gathers its ICE candidates before it answers


def _viewers(request: Request) -> VideoViewers | None:
    video = getattr(request.app.state, "video", None)  # None without a camera
    return video.viewers if video is not None else None


@router.get("", response_model=VideoStatus)
def read_video(request: Request, session: CurrentSession) -> VideoStatus:
    """The camera's status, the viewers, and the ICE servers the console's peer should use."""
    viewers = _viewers(request)
    if viewers is None:
        return VideoStatus(
            configured=False,
            status="none",
            error=None,
            width=None,
            height=None,
            fps=0.0,
            frames=0,
            opens=0,
            paced_epoch_ms=None,
            nominal_fps=0.0,
            viewers=0,
            codec=request.app.state.service.settings.video_codec,
            ice_servers=[],
        )
    peers = viewers.peers
    facts = peers.source.facts()
    right = peers.right.facts() if peers.right is not None else None
    return VideoStatus(
        configured=True,
        status=facts.status,
        error=facts.error,
        width=facts.width,
        height=facts.height,
        fps=facts.fps,
        frames=facts.frames,
        opens=facts.opens,
        paced_epoch_ms=facts.paced_epoch_s * 1000.0 if facts.paced_epoch_s is not None else None,
        nominal_fps=facts.nominal_fps,
        viewers=peers.count,
        codec=peers.codec,
        ice_servers=[
            IceServerItem(urls=list(s.urls), username=s.username, credential=s.credential)
            for s in peers.ice_servers
        ],
        stereo=right is not None,
        right_status=right.status if right is not None else "none",
        right_error=right.error if right is not None else None,
    )


@router.post("/offer", response_model=VideoAnswer)
async def offer_video(offer: VideoOffer, request: Request, session: CurrentSession) -> VideoAnswer:
    """Answer a console's WebRTC offer with the camera's track.

    400: an offer aiortc cannot read or that asks for no video; 404: no camera configured;
    503: the most viewers are connected already (or no answer in time).
    """
    from app.video.video_peers import VideoOfferError  # aiortc loads only with a camera

    viewers = _viewers(request)
    if viewers is None:
        raise HTTPException(404, "no camera is configured (LCP_CAMERA_SOURCE=none)")
    name = session.operator.name
    try:
        peer_id, sdp = await asyncio.wait_for(
            asyncio.wrap_future(viewers.peers.answer(offer.sdp, name)), ANSWER_TIMEOUT_S
        )
    except VideoOfferError as error:
        raise HTTPException(400, str(error)) from None
    except OverflowError as error:
        raise HTTPException(503, str(error)) from None
    except TimeoutError:
        raise HTTPException(503, "the video peer did not answer in time; try again") from None
    viewers.add(name, token_digest(session.token), peer_id)
    return VideoAnswer(type="answer", sdp=sdp, peer=peer_id)
