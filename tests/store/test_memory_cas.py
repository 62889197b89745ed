"""Memory writes are compare-and-swap on the revision, on SQLite and on PostgreSQL."""

from __future__ import annotations

import threading
from datetime import UTC, datetime

import pytest

from app.store.database import make_engine, upgrade
from app.store.repository import (
    CorrectionRecord,
    MemoryConflictError,
    MemoryRecord,
    Repository,
    StoreError,
)

TOOL = "laser_vibrometer"


@pytest.fixture
def repository(url: str) -> Repository:
    """A migrated database with the operator ``ada`` and one tool."""
    upgrade(url)
    engine = make_engine(url)
    store = Repository(engine)
    store.create_operator("ada", "hash", "operator")
    store.sync_tools([(TOOL, "Laser vibrometer")])
    yield store
    engine.dispose()


def _record(revision: int, marker: float) -> MemoryRecord:
    state = {"format": "mran", "marker": marker}
    return MemoryRecord("ada", TOOL, revision, 1, {}, state, "product", datetime.now(UTC))


def _corrections(first: int, count: int) -> list[CorrectionRecord]:
    return [
        CorrectionRecord(datetime.now(UTC), "ada", TOOL, (2.0, 0.0, 1.0), -1.0, -0.02, first + i)
        for i in range(count)
    ]


def test_a_write_from_the_stored_revision_is_committed(repository: Repository) -> None:
    repository.save_memory(_record(3, 1.0), _corrections(1, 3))
    repository.save_memory(_record(5, 2.0), _corrections(4, 2), expected_revision=3)
    stored = repository.memory("ada", TOOL)
    assert stored.revision == 5 and stored.state["marker"] == 2.0
    assert repository.memory_revision("ada", TOOL) == 5
    total, rows = repository.corrections(operator="ada", offset=0, limit=10)
    assert total == 5 and sorted(r["memory_revision"] for r in rows) == [1, 2, 3, 4, 5]


@pytest.mark.parametrize("expected", [0, 1, 4])
def test_a_write_from_another_revision_is_refused_and_changes_nothing(
    repository: Repository, expected: int
) -> None:
    repository.save_memory(_record(3, 1.0), _corrections(1, 3))
    with pytest.raises(MemoryConflictError) as conflict:
        repository.save_memory(
            _record(expected + 8, 2.0), _corrections(expected + 1, 8), expected_revision=expected
        )
    assert conflict.value.stored == 3 and conflict.value.expected == expected
    stored = repository.memory("ada", TOOL)
    assert stored.revision == 3 and stored.state["marker"] == 1.0
    assert repository.corrections(operator="ada", offset=0, limit=10)[0] == 3, "no correction appended"


def test_a_revision_never_goes_back_nor_repeats(repository: Repository) -> None:
    repository.save_memory(_record(3, 1.0))
    for revision in (3, 2):
        with pytest.raises(StoreError, match="does not follow"):
            repository.save_memory(_record(revision, 9.0), expected_revision=3)
    assert repository.memory("ada", TOOL).state["marker"] == 1.0


def test_an_import_and_a_forget_are_next_revisions(repository: Repository) -> None:
    repository.save_memory(_record(4, 1.0), _corrections(1, 4))
    imported = repository.replace_memory(
        "ada", TOOL, state={"format": "mran", "marker": 5.0}, units=7, parameters={}, preset="import"
    )
    assert imported.revision == 5
    forgotten = repository.forget_memory("ada", TOOL)
    assert forgotten.revision == 6
    stored = repository.memory("ada", TOOL)
    assert stored.revision == 6 and stored.units == 0 and stored.state == {}
    with pytest.raises(MemoryConflictError):  # a cell that saw revision 4 must merge
        repository.save_memory(_record(5, 2.0), _corrections(5, 1), expected_revision=4)
    again = repository.replace_memory(
        "ada", TOOL, state={"marker": 6.0}, units=1, parameters={}, preset="import"
    )
    assert again.revision == 7


def test_forgetting_what_was_never_stored_writes_nothing(repository: Repository) -> None:
    assert repository.forget_memory("ada", TOOL) is None
    assert repository.memory("ada", TOOL) is None and repository.memory_revision("ada", TOOL) == 0


def test_an_unknown_operator_or_tool_is_refused(repository: Repository) -> None:
    with pytest.raises(StoreError, match="unknown operator"):
        repository.forget_memory("nobody", TOOL)
    with pytest.raises(StoreError, match="unknown tool"):
        repository.memory_revision("ada", "no_such_tool")


def test_concurrent_writers_lose_no_revision(repository: Repository, url: str) -> None:
    """Four writers, each with its own engine (as cells have), add 10 corrections each by
    read, compare-and-swap, and retry: all 40 are in, each revision exactly once."""
    errors: list[BaseException] = []

    def cell(name: int) -> None:
        engine = make_engine(url)
        own = Repository(engine)
        try:
            for _ in range(10):
                while True:
                    stored = own.memory_revision("ada", TOOL)
                    try:
                        own.save_memory(
                            _record(stored + 1, float(name)),
                            _corrections(stored + 1, 1),
                            expected_revision=stored,
                        )
                        break
                    except MemoryConflictError:
                        continue
        except BaseException as error:  # reported below
            errors.append(error)
        finally:
            engine.dispose()

    threads = [threading.Thread(target=cell, args=(n,)) for n in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(120)
    assert not errors
    assert repository.memory_revision("ada", TOOL) == 40
    total, rows = repository.corrections(operator="ada", offset=0, limit=100)
    assert total == 40 and sorted(r["memory_revision"] for r in rows) == list(range(1, 41))


def test_memory_revisions_list_every_key_without_its_network(repository: Repository) -> None:
    assert repository.memory_revisions() == []
    repository.replace_memory(
        "ada", TOOL, state={"format": "mran", "marker": 1.0}, units=3, parameters={}, preset="test"
    )
    repository.forget_memory("ada", TOOL)
    repository.create_operator("bea", "hash", "operator")
    repository.replace_memory(
        "bea", TOOL, state={"format": "mran", "marker": 2.0}, units=5, parameters={}, preset="test"
    )
    assert repository.memory_revisions() == [("ada", TOOL, 2, 0), ("bea", TOOL, 1, 5)]
    assert [
        (r.operator, r.tool, r.revision, r.units) for r in repository.memories()
    ] == repository.memory_revisions()
