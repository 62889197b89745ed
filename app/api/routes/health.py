"""``GET /api/health``."""

from fastapi import APIRouter

from app.api.deps import ServiceDep
from app.api.messages import Health

router = APIRouter(prefix="/api", tags=["health"])


@router.get("/health", response_model=Health)
def read_health(service: ServiceDep) -> Health:
    """Liveness: the service answers and whether its control loop runs."""
    return Health(status="ok", loop_running=service.loop.running)
