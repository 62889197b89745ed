"""``GET /api/state``: the same state the websocket sends."""

from fastapi import APIRouter, HTTPException, Request

from app.api.deps import ServiceDep
from app.api.messages import StateMessage
from app.api.state_view import state_message

router = APIRouter(prefix="/api", tags=["state"])


@router.get("/state", response_model=StateMessage)
def read_state(service: ServiceDep, request: Request) -> StateMessage:
    """The controller's latest state."""
    core_state = service.control.state()
    if core_state is None:
        raise HTTPException(503, "the control loop has not ticked yet")
    hub = request.app.state.hub
    return state_message(
        service, core_state, controller=False, controller_name=hub.controller_name, observers=hub.observers
    )
