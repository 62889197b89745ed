"""``GET /api/video`` and ``POST /api/video/offer``: the console's WebRTC peer, which carries
the camera's live video and the console's input channel.

The console asks for the camera's status every second and sends its WebRTC offer here
(every ICE candidate gathered) and gets the answer back with the service's candidates:
one REST round trip, behind the same session check as every other route. A logout or an
ended session closes that console's peer (:mod:`app.api.video_viewers`). Without a camera
(``LCP_CAMERA_SOURCE=none``) the console keeps the rendered camera view, and its offer
carries the input data channel only (:mod:`app.api.input_channels`); one that asks for
video is a 404.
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


def _viewers(request: Request) -> VideoViewers:
    return request.app.state.video.viewers


def _ice_servers(viewers: VideoViewers) -> list[IceServerItem]:
    return [
        IceServerItem(urls=list(s.urls), username=s.username, credential=s.credential)
        for s in viewers.peers.ice_servers
    ]


@router.get("", response_model=VideoStatus)
def read_video(request: Request, session: CurrentSession) -> VideoStatus:
    """The camera's status, the viewers, and the ICE servers the console's peer should use."""
    viewers = _viewers(request)
    peers = viewers.peers
    if peers.source is None:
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
            ice_servers=_ice_servers(viewers),
        )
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
        ice_servers=_ice_servers(viewers),
        stereo=right is not None,
        right_status=right.status if right is not None else "none",
        right_error=right.error if right is not None else None,
    )


@router.post("/offer", response_model=VideoAnswer)
async def offer_video(offer: VideoOffer, request: Request, session: CurrentSession) -> VideoAnswer:
    """Answer a console's WebRTC offer with the camera's track and its input channel.

    400: an offer aiortc cannot read or that asks for neither video nor an input channel;
    404: video asked for, or no input channel offered, with no camera configured; 503: the
    most peers are connected already (or no answer in time).
    """
    from app.video.video_peers import VideoOfferError

    viewers = _viewers(request)
    lines = offer.sdp.splitlines()
    if viewers.peers.source is None and (
        any(line.startswith("m=video") for line in lines)
        or not any(line.startswith("m=application") for line in lines)
    ):
        raise HTTPException(
            404, "no camera is configured (LCP_CAMERA_SOURCE=none): offer the input channel only"
        )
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
    digest = token_digest(session.token)
    viewers.add(name, digest, peer_id)
    request.app.state.input_channels.admit(peer_id, name, digest)
    return VideoAnswer(type="answer", sdp=sdp, peer=peer_id)
