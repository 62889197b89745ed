"""``POST /api/estop`` and ``POST /api/estop/reset``.

Anyone logged in may latch an e-stop; only the operator in control of the robots (the
one whose console connection controls them) or an admin may reset it. The state names
who latched the last e-stop and who reset it.
"""

from fastapi import APIRouter, HTTPException, Request

from app.api.deps import CurrentOperator, ServiceDep
from app.api.messages import EstopState

router = APIRouter(prefix="/api", tags=["estop"])


@router.post("/estop", response_model=EstopState)
def create_estop(caller: CurrentOperator, service: ServiceDep) -> EstopState:
    """Latch an e-stop: both robots halt until it is reset. The wired e-stop stays primary.

    Answered at once: the latch holds on the web side whatever the control core does, and
    a core that does not show it within 200 ms is killed (the robots hold).
    """
    reason = f"e-stop from the API by {caller.name}"
    service.control.estop(reason, by=caller.name)
    return EstopState(mode="estop", halt_reason=reason, by=caller.name)


@router.post("/estop/reset", response_model=EstopState)
def reset_estop(request: Request, caller: CurrentOperator, service: ServiceDep) -> EstopState:
    """Release the e-stop latch; motion resumes only after the deadman is pressed again.

    Only the operator in control or an admin may (403 otherwise). If the control process
    has died or was killed, this starts a new one (the e-stop it read as), from where the
    robots stood.
    """
    in_control = request.app.state.hub.controller_name
    if caller.role != "admin" and caller.name != in_control:
        holder = f"{in_control}, who is in control," if in_control else "the operator in control"
        raise HTTPException(403, f"only {holder} or an admin may reset the e-stop")
    if service.control.reset_estop(by=caller.name):
        return EstopState(
            mode="halted",
            halt_reason="control process restarted: release and press the deadman to resume",
            by=caller.name,
        )
    return EstopState(mode="halted", halt_reason="release and press the deadman to resume", by=caller.name)
