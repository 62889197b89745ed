"""Memories for the scene tests, stored as the service stores them: in the database (the
scene reads them there), and for the live key also in the in-process core, whose states
carry the committed revision."""

from __future__ import annotations

from app.learning.mran import MRAN
from app.learning.preference_networks import PreferenceNetworks
from app.service import Service


def live_key(service: Service) -> tuple[str, str]:
    """The (operator, tool) the loop serves, from its newest snapshot."""
    snapshot = service.control.state().snapshot
    return snapshot.operator, snapshot.tool


def store_memory(service: Service, key: tuple[str, str], network: MRAN | PreferenceNetworks) -> int:
    """Commit ``network`` (a zoom network, or a key's networks: a version 2 state when they
    have a viewpoint network) as the key's next revision (making the operator if needed), as
    an import does; returns the revision."""
    operator, tool = key
    if service.repository.operator(operator) is None:
        service.repository.create_operator(operator, "not-a-usable-hash", "operator")
    state = network.to_state()
    zoom = network.zoom if isinstance(network, PreferenceNetworks) else network
    record = service.repository.replace_memory(
        operator, tool, state=state, units=network.n_units, parameters=zoom.params(), preset="test"
    )
    if key == live_key(service):  # the core serves it: it loads it, as a reload would
        core = service.control.core
        core.memory.load(operator, tool, state, revision=record.revision)
        core.memory_sync.set_committed(operator, tool, record.revision)
    return record.revision
