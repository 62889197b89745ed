"""``GET/PUT /api/session``: the operator and the mounted tool."""

from fastapi import APIRouter, HTTPException

from app.api.deps import CurrentOperator, ServiceDep
from app.api.messages import SessionInfo, SessionUpdate
from app.runtime.control_port import SelectTool

router = APIRouter(prefix="/api", tags=["session"])


@router.get("/session", response_model=SessionInfo)
def read_session(service: ServiceDep) -> SessionInfo:
    """Whose memories the loop uses and which tool is mounted."""
    return SessionInfo(operator=service.control.operator, tool=service.control.tool)


@router.put("/session", response_model=SessionInfo)
def update_session(update: SessionUpdate, caller: CurrentOperator, service: ServiceDep) -> SessionInfo:
    """Mount another tool; refused while the robots move (a tool change needs a halt).

    Only the operator whose session the loop serves, or an admin, may change it.
    """
    if caller.role != "admin" and caller.name != service.control.operator:
        raise HTTPException(403, f"the session is {service.control.operator}'s; take control first")
    if update.tool not in service.cell.description.tools:
        raise HTTPException(
            404, f"unknown tool {update.tool!r}; available: {sorted(service.cell.description.tools)}"
        )
    service.control.ask(SelectTool(update.tool))  # 409 while the robots move
    return SessionInfo(operator=service.control.operator, tool=service.control.tool)
