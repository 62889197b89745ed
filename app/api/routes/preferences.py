"""``/api/preferences``: the memories, their export, import and deletion.

An operator reads and changes only their own memories; an admin may read and import all.
An import is validated whole (document, finite numbers, the network state itself, its
hyper-parameters within their bounds, at most ``LCP_MAX_MEMORY_UNITS`` units) before
anything changes, then stored in one transaction as the memory's next revision (by
compare-and-swap: another cell's write in between is never overwritten unseen), and only
then replaces the memory in use: a bad document changes nothing and the answer says what
is wrong. A forget is a next revision too, with no network, so that revisions only grow. A reset
starts a memory again: empty (a forget), or as a copy of the tool's population memory.

Documents of version 1 (the zoom network alone, as exported before the viewpoint) import
as zoom-only memories; a memory with viewpoint networks exports as version 2.
"""

from __future__ import annotations

import logging
from datetime import UTC, datetime

from fastapi import APIRouter, HTTPException, Response

from app.api.deps import CurrentOperator, ServiceDep
from app.api.messages import MemoryDocument, MemoryOrigin, MemoryReset, PreferenceSummary
from app.api.network_documents import validated_networks
from app.learning.preference_networks import DOCUMENT_FORMAT
from app.runtime.control_port import ReloadMemory
from app.store.repository import MemoryRecord, OperatorRecord, StoreError

router = APIRouter(prefix="/api/preferences", tags=["preferences"])
log = logging.getLogger(__name__)
RELOAD_TIMEOUT_S = 5.0  # [s] for the loop to load a stored memory (it reads the database)


def _check_access(service, caller: OperatorRecord, operator: str, tool: str) -> None:
    if tool not in service.cell.description.tools:
        raise HTTPException(404, f"unknown tool {tool!r}")
    if caller.role != "admin" and caller.name != operator:
        raise HTTPException(403, "an operator may only use their own memories")
    if service.repository.operator(operator) is None:
        raise HTTPException(404, f"unknown operator {operator!r}")


def _use_now(service, operator: str, tool: str) -> None:
    """Load the stored memory into the running loop (with any correction of its own not yet
    committed on top). The change is committed already: if the loop cannot load it now
    (its process is restarting, the database just went away), it loads it later, when the
    memory sync tries again or the operator next takes control."""
    try:
        service.control.ask(ReloadMemory(operator, tool), timeout=RELOAD_TIMEOUT_S)
    except Exception as error:
        log.warning(
            "the memory of %s for %s is stored; the loop will load it later: %s", operator, tool, error
        )


@router.get("", response_model=list[PreferenceSummary])
def read_preferences(caller: CurrentOperator, service: ServiceDep) -> list[PreferenceSummary]:
    """The memories the caller may see, with unit counts and revisions."""
    operator = None if caller.role == "admin" else caller.name
    return [_summary(r) for r in service.repository.memories(operator=operator) if r.units > 0]


@router.get("/{operator}/{tool}", response_model=MemoryDocument)
def read_preference(operator: str, tool: str, caller: CurrentOperator, service: ServiceDep) -> MemoryDocument:
    """Export one memory as a versioned document (as committed to the database)."""
    _check_access(service, caller, operator, tool)
    record = service.repository.memory(operator, tool)
    if record is None or record.units == 0:
        raise HTTPException(404, f"{operator} has no memory for {tool}")
    version = 2 if record.state.get("format") == DOCUMENT_FORMAT else 1
    return MemoryDocument(
        version=version,
        operator=operator,
        tool=tool,
        revision=record.revision,
        units=record.units,
        parameters=record.parameters,
        network=record.state,
        exported_at=datetime.now(UTC),
        origin=MemoryOrigin(**record.origin) if record.origin else None,
    )


@router.put("/{operator}/{tool}", response_model=PreferenceSummary)
def update_preference(
    operator: str, tool: str, document: MemoryDocument, caller: CurrentOperator, service: ServiceDep
) -> PreferenceSummary:
    """Import a memory: validated and atomic; replaces the memory of ``operator`` for ``tool``."""
    _check_access(service, caller, operator, tool)
    if (document.operator, document.tool) != (operator, tool):
        raise HTTPException(
            422, f"the document is for {document.operator}/{document.tool}, not {operator}/{tool}"
        )
    if document.version == 1 and document.network.get("format") == DOCUMENT_FORMAT:
        raise HTTPException(
            422, "a version 1 document holds the zoom network's state only; viewpoint networks need version 2"
        )
    network = validated_networks(document.network, document.parameters, service.settings.max_memory_units)
    state = network.to_state()
    try:  # the next revision, whatever another cell wrote meanwhile (compare-and-swap)
        record = service.repository.replace_memory(
            operator,
            tool,
            state=state,
            units=network.n_units,
            parameters=network.zoom.params(),
            preset="import",
            origin=document.origin.model_dump() if document.origin else None,
        )
    except StoreError as error:
        raise HTTPException(409, str(error)) from None
    _use_now(service, operator, tool)
    return _summary(record)


@router.delete("/{operator}/{tool}", status_code=204)
def delete_preference(operator: str, tool: str, caller: CurrentOperator, service: ServiceDep) -> Response:
    """Forget a memory: the camera goes back to the nominal zoom for that tool."""
    _check_access(service, caller, operator, tool)
    try:
        service.repository.forget_memory(operator, tool)
    except StoreError as error:
        raise HTTPException(409, str(error)) from None
    _use_now(service, operator, tool)
    return Response(status_code=204)


@router.post("/{operator}/{tool}/reset", response_model=PreferenceSummary)
def reset_preference(
    operator: str, tool: str, body: MemoryReset, caller: CurrentOperator, service: ServiceDep
) -> PreferenceSummary:
    """Start a memory again, as its next revision: empty, or as a copy of the tool's
    current population memory (404 if the tool has none with a network yet)."""
    _check_access(service, caller, operator, tool)
    try:
        if body.to == "empty":
            record = service.repository.forget_memory(operator, tool)
            if record is None:  # never stored: empty already
                return PreferenceSummary(
                    operator=operator, tool=tool, units=0, revision=0, updated_at=datetime.now(UTC)
                )
        else:
            population = service.repository.population(tool)
            if population is None or population.units == 0:
                raise HTTPException(404, f"there is no population memory for {tool} yet")
            record = service.repository.replace_memory(
                operator,
                tool,
                state=population.state,
                units=population.units,
                parameters=population.parameters,
                preset=population.preset,
                origin=population.origin,
            )
    except StoreError as error:
        raise HTTPException(409, str(error)) from None
    _use_now(service, operator, tool)
    return _summary(record)


def _summary(record: MemoryRecord) -> PreferenceSummary:
    return PreferenceSummary(
        operator=record.operator,
        tool=record.tool,
        units=record.units,
        revision=record.revision,
        updated_at=record.updated_at,
    )
