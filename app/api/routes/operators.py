"""``GET /api/operators`` and ``POST /api/operators`` (admin)."""

from fastapi import APIRouter, HTTPException

from app.accounts.passwords import hash_password
from app.api.deps import AdminOperator, CurrentOperator, ServiceDep
from app.api.messages import OperatorCreate, OperatorInfo
from app.store.repository import StoreError

router = APIRouter(prefix="/api", tags=["operators"])


@router.get("/operators", response_model=list[OperatorInfo])
def read_operators(operator: CurrentOperator, service: ServiceDep) -> list[OperatorInfo]:
    """All accounts for an admin; an operator sees only their own."""
    records = service.repository.operators()
    if operator.role != "admin":
        records = [r for r in records if r.name == operator.name]
    return [OperatorInfo(name=r.name, role=r.role) for r in records]


@router.post("/operators", response_model=OperatorInfo, status_code=201)
def create_operator(body: OperatorCreate, _admin: AdminOperator, service: ServiceDep) -> OperatorInfo:
    """Create an account (admin only); 409 if the name is taken."""
    try:
        record = service.repository.create_operator(body.name, hash_password(body.password), body.role)
    except StoreError as error:
        raise HTTPException(409, str(error)) from None
    return OperatorInfo(name=record.name, role=record.role)
