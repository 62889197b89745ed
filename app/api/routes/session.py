"""``GET/PUT /api/session``: the operator and the mounted tool."""

from fastapi import APIRouter, HTTPException

from app.api.deps import CurrentOperator, ServiceDep
from app.api.messages import SessionInfo, SessionUpdate
from app.kinematics import KinematicsError

router = APIRouter(prefix="/api", tags=["session"])


@router.get("/session", response_model=SessionInfo)
def read_session(service: ServiceDep) -> SessionInfo:
    """Whose memories the loop uses and which tool is mounted."""
    return SessionInfo(operator=service.loop.operator, tool=service.loop.tool)


@router.put("/session", response_model=SessionInfo)
def update_session(update: SessionUpdate, caller: CurrentOperator, service: ServiceDep) -> SessionInfo:
    """Mount another tool; refused while the robots move (a tool change needs a halt).

    Only the operator whose session the loop serves, or an admin, may change it.
    """
    if caller.role != "admin" and caller.name != service.loop.operator:
        raise HTTPException(403, f"the session is {service.loop.operator}'s; take control first")
    if update.tool not in service.cell.description.tools:
        raise HTTPException(
            404, f"unknown tool {update.tool!r}; available: {sorted(service.cell.description.tools)}"
        )
    try:
        service.loop.select_tool(update.tool)
    except RuntimeError as error:
        raise HTTPException(409, str(error)) from None
    except KinematicsError as error:
        raise HTTPException(404, str(error)) from None
    return SessionInfo(operator=service.loop.operator, tool=service.loop.tool)
