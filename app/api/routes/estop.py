"""``POST /api/estop`` and ``POST /api/estop/reset``.

Anyone logged in may latch an e-stop; only the operator in control of the robots (the
one whose console connection controls them) or an admin may reset it. The state names
who latched the last e-stop and who reset it.
"""

import time

from fastapi import APIRouter, HTTPException, Request

from app.api.deps import CurrentOperator, ServiceDep
from app.api.messages import EstopState
from app.runtime.control_client import ControlProcess

router = APIRouter(prefix="/api", tags=["estop"])
ESTOP_CONFIRM_S = 0.25  # [s] longest the REST e-stop waits for a snapshot to show it


@router.post("/estop", response_model=EstopState)
def create_estop(caller: CurrentOperator, service: ServiceDep) -> EstopState:
    """Latch an e-stop: both robots halt until it is reset. The wired e-stop stays primary."""
    reason = f"e-stop from the API by {caller.name}"
    service.loop.estop(reason, by=caller.name)
    # Answer once a snapshot shows it (at most a quarter second: the answer never waits
    # longer on the control core, and the latch is already on its way).
    deadline = time.monotonic() + ESTOP_CONFIRM_S
    while time.monotonic() < deadline:
        snapshot = service.loop.snapshot
        if snapshot is not None and snapshot.decision.mode == "estop":
            break
        time.sleep(0.002)
    return EstopState(mode="estop", halt_reason=reason, by=caller.name)


@router.post("/estop/reset", response_model=EstopState)
def reset_estop(request: Request, caller: CurrentOperator, service: ServiceDep) -> EstopState:
    """Release the e-stop latch; motion resumes only after the deadman is pressed again.

    Only the operator in control or an admin may (403 otherwise). If the control process
    has died, this starts a new one (the e-stop it read as).
    """
    in_control = request.app.state.hub.controller_name
    if caller.role != "admin" and caller.name != in_control:
        holder = f"{in_control}, who is in control," if in_control else "the operator in control"
        raise HTTPException(403, f"only {holder} or an admin may reset the e-stop")
    control = service.control
    if isinstance(control, ControlProcess) and not control.alive:
        control.restart()
        return EstopState(mode="halted", halt_reason="control process restarted: release and "
                                                     "press the deadman to resume", by=caller.name)
    service.loop.reset_estop(by=caller.name)
    return EstopState(mode="halted", halt_reason="release and press the deadman to resume",
                      by=caller.name)
