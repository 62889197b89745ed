"""``POST /api/estop`` and ``POST /api/estop/reset``."""

from fastapi import APIRouter

from app.api.deps import ServiceDep
from app.api.messages import EstopState
from app.runtime.control_client import ControlProcess

router = APIRouter(prefix="/api", tags=["estop"])


@router.post("/estop", response_model=EstopState)
def create_estop(service: ServiceDep) -> EstopState:
    """Latch an e-stop: both robots halt until it is reset. The wired e-stop stays primary."""
    service.loop.estop("e-stop from the API")
    return EstopState(mode="estop", halt_reason="e-stop from the API")


@router.post("/estop/reset", response_model=EstopState)
def reset_estop(service: ServiceDep) -> EstopState:
    """Release the e-stop latch; motion resumes only after the deadman is pressed again.

    If the control process has died, this starts a new one (the e-stop it read as).
    """
    control = service.control
    if isinstance(control, ControlProcess) and not control.alive:
        control.restart()
        return EstopState(mode="halted", halt_reason="control process restarted: release and "
                                                     "press the deadman to resume")
    service.loop.reset_estop()
    return EstopState(mode="halted", halt_reason="release and press the deadman to resume")
