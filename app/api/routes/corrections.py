"""``GET /api/corrections``: the paged, append-only log of zoom corrections."""

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query

from app.api.deps import CurrentOperator, ServiceDep
from app.api.messages import CorrectionItem, CorrectionPage

router = APIRouter(prefix="/api", tags=["corrections"])


@router.get("/corrections", response_model=CorrectionPage)
def read_corrections(
    caller: CurrentOperator,
    service: ServiceDep,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    operator: Annotated[str | None, Query(max_length=64)] = None,
) -> CorrectionPage:
    """Newest first. An operator sees their own; an admin all, or one ``operator``'s."""
    if caller.role != "admin":
        if operator not in (None, caller.name):
            raise HTTPException(403, "an operator may only read their own corrections")
        operator = caller.name
    total, rows = service.repository.corrections(operator=operator, offset=offset, limit=limit)
    return CorrectionPage(
        total=total, offset=offset, limit=limit, items=[CorrectionItem(**row) for row in rows]
    )
