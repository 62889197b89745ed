"""``GET /api/diagnostics/loop`` and ``POST /api/diagnostics/loop/reset``: loop timing."""

from dataclasses import asdict

from fastapi import APIRouter

from app.api.deps import ServiceDep
from app.api.messages import LoopTiming
from app.runtime.control_port import ReadTiming, ResetTiming

router = APIRouter(prefix="/api/diagnostics", tags=["diagnostics"])


@router.get("/loop", response_model=LoopTiming)
def read_loop_timing(service: ServiceDep) -> LoopTiming:
    """How long the latest control ticks took and how many were late."""
    return LoopTiming(**asdict(service.control.ask(ReadTiming())))


@router.post("/loop/reset", response_model=LoopTiming)
def reset_loop_timing(service: ServiceDep) -> LoopTiming:
    """Start the timing figures afresh (before a measurement)."""
    service.control.ask(ResetTiming())
    return LoopTiming(**asdict(service.control.ask(ReadTiming())))
