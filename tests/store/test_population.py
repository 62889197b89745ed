"""The population memories in the store (SQLite and PostgreSQL): the builder, the warm
start of a key never stored, who contributes, and that a memory keeps its origin."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import replace
from datetime import UTC, datetime

import pytest
from support.polling import wait_until

from app.learning import MRAN
from app.learning.journaled_memory import JournaledMemory
from app.learning.preference_networks import PreferenceNetworks
from app.learning.presets import preset_parameters
from app.store.commit_request import CommitRequest
from app.store.database import make_engine, upgrade
from app.store.memory_sync import MemorySync
from app.store.population_builder import PopulationBuilder
from app.store.repository import CorrectionRecord, MemoryRecord, Repository

TOOL = "gripper"
PRODUCT = preset_parameters("product")
PLACES = [(1.9, 0.0, 1.0), (1.9, 0.5, 0.8), (2.3, -0.4, 1.2)]  # [m]


@pytest.fixture
def repository(url: str) -> Iterator[Repository]:
    """A migrated database with three operators and the gripper."""
    upgrade(url)
    engine = make_engine(url)
    store = Repository(engine)
    for name in ("ada", "bob", "carol"):
        store.create_operator(name, "hash", "operator")
    store.sync_tools([(TOOL, "Gripper"), ("laser_vibrometer", "Laser vibrometer")])
    yield store
    engine.dispose()


def _teach(store: Repository, operator: str, offsets: list[float]) -> MemoryRecord:
    """Store ``operator``'s memory taught ``offsets`` [m] at the places, with its correction log."""
    net, corrections = MRAN(3, **PRODUCT), []
    for place, offset in zip(PLACES, offsets, strict=True):
        for _ in range(20):
            error = offset - net.predict_one(place)
            net.learn_error(place, error)
            corrections.append(
                CorrectionRecord(datetime.now(UTC), operator, TOOL, place, 1.0, error, len(corrections) + 1)
            )
    state = PreferenceNetworks(net).to_state()
    record = MemoryRecord(
        operator, TOOL, len(corrections), net.n_units, net.params(), state, "product", datetime.now(UTC)
    )
    store.save_memory(record, corrections)
    return record


def _builder(store: Repository) -> PopulationBuilder:
    return PopulationBuilder(store, [TOOL, "laser_vibrometer"], PRODUCT, "product", max_units=2000)


def test_the_builder_fits_the_stored_memories_and_only_rebuilds_on_change(repository: Repository) -> None:
    _teach(repository, "ada", [0.2, -0.1, 0.0])
    _teach(repository, "bob", [0.3, -0.2, 0.1])
    builder = _builder(repository)
    built = builder.rebuild_all()
    assert [(r.tool, r.revision, r.operators, r.units) for r in built] == [(TOOL, 1, 2, 3)]
    population = repository.population(TOOL)
    assert population is not None and population.sources == [("ada", 60), ("bob", 60)]
    networks = PreferenceNetworks.from_state(population.state)
    assert networks.predict_one(PLACES[0]) == pytest.approx(0.25, abs=0.01)
    assert builder.rebuild_all() == [], "nothing changed: no new revision"
    _teach(repository, "carol", [0.4, 0.0, 0.2])
    assert [r.revision for r in builder.rebuild_all()] == [2]
    assert PreferenceNetworks.from_state(repository.population(TOOL).state).predict_one(
        PLACES[0]
    ) == pytest.approx(0.3, abs=0.01)
    assert repository.population(TOOL, revision=1).revision == 1, "older revisions stay readable"


def test_an_excluded_operator_no_longer_teaches_the_population(repository: Repository) -> None:
    _teach(repository, "ada", [0.2, -0.1, 0.0])
    _teach(repository, "bob", [0.6, 0.3, 0.4])
    builder = _builder(repository)
    builder.rebuild_all()
    assert repository.set_in_population("bob", False) is True
    assert repository.operator("bob").in_population is False
    assert repository.set_in_population("nobody", False) is False
    (rebuilt,) = builder.rebuild_all()
    assert rebuilt.operators == 1 and rebuilt.sources == [("ada", 60)]
    assert PreferenceNetworks.from_state(rebuilt.state).predict_one(PLACES[0]) == pytest.approx(0.2, abs=0.01)


def test_a_corrupt_memory_is_left_out_with_a_log_line(repository: Repository, caplog) -> None:
    _teach(repository, "ada", [0.2, -0.1, 0.0])
    bad = MemoryRecord(
        "bob", TOOL, 1, 3, {}, {"format": "mran", "version": 1, "nonsense": True}, None, datetime.now(UTC)
    )
    repository.save_memory(bad)
    with caplog.at_level(logging.ERROR, logger="app.store.population_builder"):
        (built,) = _builder(repository).rebuild_all()
    assert built.operators == 1
    assert "'bob'" in caplog.text and "left out" in caplog.text


def test_no_memory_builds_no_population_and_warms_nothing(repository: Repository) -> None:
    assert _builder(repository).rebuild_all() == []
    assert repository.population(TOOL) is None
    assert repository.warm_start_memory("carol", TOOL) is None
    assert repository.memory("carol", TOOL) is None


def test_a_warm_start_copies_the_population_once_and_never_over_a_stored_memory(
    repository: Repository,
) -> None:
    _teach(repository, "ada", [0.2, -0.1, 0.0])
    _builder(repository).rebuild_all()
    started = repository.warm_start_memory("carol", TOOL)
    assert started is not None and started.revision == 1
    assert started.origin == {"population": 1, "operators": 1}
    stored = repository.memory("carol", TOOL)
    assert stored.origin == started.origin and stored.state == repository.population(TOOL).state
    assert repository.warm_start_memory("carol", TOOL) is None, "stored now: never again"
    repository.forget_memory("ada", TOOL)
    assert repository.warm_start_memory("ada", TOOL) is None, "a forgotten memory stays empty"


def test_a_commit_keeps_the_origin_and_an_import_sets_it(repository: Repository) -> None:
    _teach(repository, "ada", [0.2, -0.1, 0.0])
    _builder(repository).rebuild_all()
    started = repository.warm_start_memory("carol", TOOL)
    assert started is not None
    repository.save_memory(replace(started, revision=2, origin=None), expected_revision=1)
    assert repository.memory("carol", TOOL).origin == {"population": 1, "operators": 1}, "a commit keeps it"
    repository.replace_memory("carol", TOOL, state={}, units=0, parameters={}, preset=None)
    assert repository.memory("carol", TOOL).origin is None, "a forget starts it empty"


def test_the_writer_warm_starts_a_new_key_and_trains_on_it(repository: Repository) -> None:
    _teach(repository, "ada", [0.2, -0.1, 0.0])
    _builder(repository).rebuild_all()
    memory = JournaledMemory(3, PRODUCT)
    writer = MemorySync(repository, memory, "product", warm_start=True)
    writer.start()
    try:
        assert writer.reload("carol", TOOL) == 1
        assert memory.calc("carol", TOOL, PLACES[0]) == pytest.approx(0.2, abs=0.01)
        assert writer.facts("carol", TOOL)[4] == {"population": 1, "operators": 1}
        memory.train("carol", TOOL, PLACES[1], 0.02)  # carol's own correction on top
        writer.requests.put(
            CommitRequest(
                "carol",
                TOOL,
                [
                    CorrectionRecord(
                        datetime.now(UTC), "carol", TOOL, PLACES[1], 1.0, 0.02, memory.revision("carol", TOOL)
                    )
                ],
            )
        )
        wait_until(lambda: writer.committed_revision("carol", TOOL) == 2)
        stored = repository.memory("carol", TOOL)
        assert stored.origin == {"population": 1, "operators": 1}
        assert PreferenceNetworks.from_state(stored.state).predict_one(PLACES[1]) == pytest.approx(
            memory.calc("carol", TOOL, PLACES[1]), abs=1e-12
        )
        assert writer.reload("bob", "laser_vibrometer") == 0, "no population for this tool: empty"
        assert writer.facts("bob", "laser_vibrometer")[4] is None
    finally:
        writer.stop()


def test_without_warm_start_a_new_key_stays_empty(repository: Repository) -> None:
    _teach(repository, "ada", [0.2, -0.1, 0.0])
    _builder(repository).rebuild_all()
    memory = JournaledMemory(3, PRODUCT)
    writer = MemorySync(repository, memory, "product", warm_start=False)
    writer.start()
    try:
        assert writer.reload("carol", TOOL) == 0
        assert memory.calc("carol", TOOL, PLACES[0]) == 0.0
    finally:
        writer.stop()


def test_old_population_revisions_are_dropped_unless_a_memory_started_from_one(
    repository: Repository,
) -> None:
    _teach(repository, "ada", [0.2, -0.1, 0.0])
    builder = _builder(repository)
    builder.rebuild(TOOL)
    repository.warm_start_memory("carol", TOOL)  # from revision 1
    latest = repository.population(TOOL)
    for revision in range(2, 6):
        assert repository.save_population(replace(latest, revision=revision), keep=2)
    assert not repository.save_population(replace(latest, revision=5)), "a revision is stored once"
    kept = [r for r in range(1, 6) if repository.population(TOOL, revision=r) is not None]
    assert kept == [1, 4, 5]
