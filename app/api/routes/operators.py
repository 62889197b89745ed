"""``GET /api/operators`` and ``POST /api/operators`` (admin)."""

from fastapi import APIRouter, HTTPException

from app.accounts.passwords import hash_password
from app.api.deps import AdminOperator, CurrentOperator, ServiceDep
from app.api.messages import OperatorCreate, OperatorInfo, OperatorUpdate
from app.store.repository import StoreError

router = APIRouter(prefix="/api", tags=["operators"])


@router.get("/operators", response_model=list[OperatorInfo])
def read_operators(operator: CurrentOperator, service: ServiceDep) -> list[OperatorInfo]:
    """All accounts for an admin; an operator sees only their own."""
    records = service.repository.operators()
    if operator.role != "admin":
        records = [r for r in records if r.name == operator.name]
    return [OperatorInfo(name=r.name, role=r.role, in_population=r.in_population) for r in records]


@router.post("/operators", response_model=OperatorInfo, status_code=201)
def create_operator(body: OperatorCreate, _admin: AdminOperator, service: ServiceDep) -> OperatorInfo:
    """Create an account (admin only); 409 if the name is taken."""
    try:
        record = service.repository.create_operator(body.name, hash_password(body.password), body.role)
    except StoreError as error:
        raise HTTPException(409, str(error)) from None
    return OperatorInfo(name=record.name, role=record.role)


@router.patch("/operators/{name}", response_model=OperatorInfo)
def update_operator(
    name: str, body: OperatorUpdate, _admin: AdminOperator, service: ServiceDep
) -> OperatorInfo:
    """Keep an operator's memories in or out of the tools' population memories (admin);
    the population is rebuilt without (or with) them at the builder's next turn."""
    if not service.repository.set_in_population(name, body.in_population):
        raise HTTPException(404, f"unknown operator {name!r}")
    record = service.repository.operator(name)
    assert record is not None
    return OperatorInfo(name=record.name, role=record.role, in_population=record.in_population)
