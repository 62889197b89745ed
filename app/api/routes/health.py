"""``GET /api/health``."""

from fastapi import APIRouter, Response

from app.api.deps import ServiceDep
from app.api.messages import Health

router = APIRouter(prefix="/api", tags=["health"])


@router.get("/health", response_model=Health, responses={503: {"model": Health}})
def read_health(service: ServiceDep, response: Response) -> Health:
    """Liveness: the service answers, and whether its control loop runs and answers
    (503 when it does not: stopped, or silent for longer than three periods and 50 ms)."""
    running = service.control.running
    if not running:
        response.status_code = 503
    return Health(status="ok" if running else "unavailable", loop_running=running)
