"""``/api/populations``: the tools' population memories, their export, import and rebuild.

A population memory is what a new operator's memory for a tool starts from (with
``LCP_WARM_START=population``): the networks fitted to the memories of every operator
in the population (:mod:`app.store.population_builder`, which rebuilds them in the
background when memories change). Every logged-in operator may read and export them; an
admin may import one (validated as a memory import is, stored as the tool's next
revision) or ask for a rebuild now. An imported population stays until the memories it
would be built from change.
"""

from __future__ import annotations

from datetime import UTC, datetime

from fastapi import APIRouter, HTTPException

from app.api.deps import AdminOperator, CurrentOperator, ServiceDep
from app.api.messages import PopulationDocument, PopulationSummary
from app.api.network_documents import validated_networks
from app.store.repository import PopulationRecord, StoreError

router = APIRouter(prefix="/api/populations", tags=["populations"])
SAVE_ATTEMPTS = 5  # an import races with the builders of other services for a revision


def _known_tool(service, tool: str) -> None:
    if tool not in service.cell.description.tools:
        raise HTTPException(404, f"unknown tool {tool!r}")


def _summary(record: PopulationRecord) -> PopulationSummary:
    return PopulationSummary(
        tool=record.tool,
        revision=record.revision,
        operators=record.operators,
        units=record.units,
        built_at=record.built_at,
    )


@router.get("", response_model=list[PopulationSummary])
def read_populations(_caller: CurrentOperator, service: ServiceDep) -> list[PopulationSummary]:
    """The newest population memory of every tool that has one."""
    records = (service.repository.population(tool) for tool in service.cell.description.tools)
    return [_summary(record) for record in records if record is not None]


@router.get("/{tool}", response_model=PopulationDocument)
def read_population(tool: str, _caller: CurrentOperator, service: ServiceDep) -> PopulationDocument:
    """Export the tool's newest population memory."""
    _known_tool(service, tool)
    record = service.repository.population(tool)
    if record is None:
        raise HTTPException(404, f"there is no population memory for {tool} yet")
    return PopulationDocument(
        tool=tool,
        revision=record.revision,
        operators=record.operators,
        units=record.units,
        parameters=record.parameters,
        network=record.state,
        built_at=record.built_at,
        exported_at=datetime.now(UTC),
    )


@router.put("/{tool}", response_model=PopulationSummary)
def update_population(
    tool: str, document: PopulationDocument, _admin: AdminOperator, service: ServiceDep
) -> PopulationSummary:
    """Import a population memory (admin): validated whole, then the tool's next revision."""
    _known_tool(service, tool)
    if document.tool != tool:
        raise HTTPException(422, f"the document is for {document.tool}, not {tool}")
    networks = validated_networks(document.network, document.parameters, service.settings.max_memory_units)
    sources = service.repository.population_sources(tool)  # rebuilt once these change
    for _ in range(SAVE_ATTEMPTS):
        latest = service.repository.population(tool)
        record = PopulationRecord(
            tool,
            (latest.revision if latest else 0) + 1,
            document.operators,
            networks.n_units,
            networks.zoom.params(),
            networks.to_state(),
            "import",
            sources,
            datetime.now(UTC),
        )
        try:
            if service.repository.save_population(record):
                return _summary(record)
        except StoreError as error:
            raise HTTPException(409, str(error)) from None
    raise HTTPException(409, f"the population memory of {tool} kept changing; try again")


@router.post("/{tool}/rebuild", response_model=PopulationSummary)
def rebuild_population(tool: str, _admin: AdminOperator, service: ServiceDep) -> PopulationSummary:
    """Fit the tool's population memory to the stored memories now (admin)."""
    _known_tool(service, tool)
    record = service.population.rebuild(tool, force=True)
    if record is None:
        record = service.repository.population(tool)  # another service stored it first
    if record is None:
        raise HTTPException(409, f"the population memory of {tool} could not be stored; try again")
    return _summary(record)
