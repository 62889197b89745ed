"""``GET /api/tools``."""

from fastapi import APIRouter

from app.api.deps import ServiceDep
from app.api.messages import ToolInfo

router = APIRouter(prefix="/api", tags=["tools"])


@router.get("/tools", response_model=list[ToolInfo])
def read_tools(service: ServiceDep) -> list[ToolInfo]:
    """The tools the GR can carry."""
    return [
        ToolInfo(name=t.name, label=t.label, tcp_xyz=list(t.tcp_xyz))
        for t in service.cell.description.tools.values()
    ]
