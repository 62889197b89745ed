"""The memory sync with two cells on one database (SQLite and PostgreSQL): corrections
of both are kept, what is reported committed is in the database, a refused commit is
tried again."""

from __future__ import annotations

from collections.abc import Iterator
from datetime import UTC, datetime

import numpy as np
import pytest
import sqlalchemy as sa
from support.polling import wait_until

from app.learning import MRAN
from app.learning.journaled_memory import JournaledMemory
from app.learning.presets import preset_parameters
from app.store.commit_request import CommitRequest
from app.store.database import make_engine, upgrade
from app.store.memory_sync import MemorySync
from app.store.repository import CorrectionRecord, Repository

TOOL = "laser_vibrometer"
P1 = np.array([1.948, 0.0, 0.98])  # [m] places 0.5 m apart: their units do not mix
P2 = np.array([1.90, -0.45, 0.70])
GRID = np.stack(
    np.meshgrid(np.linspace(1.8, 2.05, 5), np.linspace(-0.55, 0.55, 7), np.linspace(0.6, 1.45, 6)), axis=-1
).reshape(-1, 3)


class Cell:
    """What a cell's control process holds of the memories: the live memory and its memory sync,
    on an engine of its own."""

    def __init__(self, url: str) -> None:
        self.engine = make_engine(url)
        self.repository = Repository(self.engine)
        self.memory = JournaledMemory(3, preset_parameters("product"))
        self.memory_sync = MemorySync(self.repository, self.memory, "product")
        for record in self.repository.memories():
            self.memory.load(record.operator, record.tool, record.state, revision=record.revision)
            self.memory_sync.loaded(record.operator, record.tool, record.revision)
        self.memory_sync.start()

    def teach(self, place: np.ndarray, error: float, count: int) -> int:
        """``count`` policy ticks that train ``error`` [m] at ``place``, handed to the
        memory sync as the loop's recorder does; returns the revision committed after them."""
        corrections = []
        for _ in range(count):
            self.memory.train("admin", TOOL, place, error)
            corrections.append(
                CorrectionRecord(
                    datetime.now(UTC),
                    "admin",
                    TOOL,
                    tuple(place),
                    error / 0.02,
                    error,
                    self.memory.revision("admin", TOOL),
                )
            )
        before = self.memory_sync.failures
        self.memory_sync.requests.put(CommitRequest("admin", TOOL, corrections))
        wait_until(
            lambda: (
                self.memory.journal_after("admin", TOOL, 0) == []  # all committed
                or self.memory_sync.failures > before
            )
        )
        return self.memory_sync.committed_revision("admin", TOOL)

    def stop(self) -> None:
        """Commit what is pending and let go of the database."""
        self.memory_sync.stop()
        self.engine.dispose()


@pytest.fixture
def cells(url: str) -> Iterator[tuple[Cell, Cell]]:
    """Two cells on one migrated database, started before anything was taught."""
    upgrade(url)
    engine = make_engine(url)
    store = Repository(engine)
    store.create_operator("admin", "hash", "admin")
    store.sync_tools([(TOOL, "Laser vibrometer")])
    engine.dispose()
    a, b = Cell(url), Cell(url)
    yield a, b
    a.stop()
    b.stop()


def _stored(cell: Cell) -> tuple[int, MRAN, list[int]]:
    record = cell.repository.memory("admin", TOOL)
    total, rows = cell.repository.corrections(operator="admin", offset=0, limit=1000)
    assert total == len(rows)
    return record.revision, MRAN.from_state(record.state), sorted(r["memory_revision"] for r in rows)


def test_a_commit_stores_exactly_the_live_network(cells: tuple[Cell, Cell]) -> None:
    a, _ = cells
    assert a.teach(P1, -0.02, 12) == 12
    revision, stored, logged = _stored(a)
    assert revision == 12 and logged == list(range(1, 13))
    assert stored.to_state() == a.memory.network("admin", TOOL).to_state(), "bit for bit"


def test_the_older_cell_merges_instead_of_overwriting_or_being_dropped(cells: tuple[Cell, Cell]) -> None:
    """The issue's case: A commits 15 corrections; B, which never saw them, commits 8 (its
    revision 8 < 14): B's are replayed after A's, and both cells end on the merged memory."""
    a, b = cells
    assert a.teach(P1, -0.02, 15) == 15
    a_alone = a.memory.network("admin", TOOL)
    assert b.memory.calc("admin", TOOL, P1) == 0.0, "B has not seen A's corrections"
    assert b.teach(P2, 0.02, 8) == 23, "B's revisions follow A's"
    assert b.memory_sync.merges == 1
    revision, stored, logged = _stored(a)
    assert revision == 23 and logged == list(range(1, 24)), "each correction once, none lost"
    assert stored.predict_one(P1) == pytest.approx(a_alone.predict_one(P1), rel=0.01)
    replayed, b_alone = a_alone.copy(), MRAN(3, **preset_parameters("product"))
    for _ in range(8):
        replayed.learn_error(P2, 0.02)
        b_alone.learn_error(P2, 0.02)
    np.testing.assert_array_equal(
        stored.predict_many(GRID), replayed.predict_many(GRID), "B's corrections replayed after A's"
    )
    # M-RAN's growth depends on what the network learned before: about what B had alone.
    assert stored.predict_one(P2) == pytest.approx(b_alone.predict_one(P2), rel=0.15)
    np.testing.assert_array_equal(
        b.memory.network("admin", TOOL).predict_many(GRID), stored.predict_many(GRID)
    )  # B's live memory moved onto it
    assert a.memory_sync.reload("admin", TOOL) == 23
    np.testing.assert_array_equal(
        a.memory.network("admin", TOOL).predict_many(GRID), stored.predict_many(GRID)
    )
    assert a.teach(P1, -0.02, 2) == 25 and a.memory_sync.merges == 0, "A now commits from 23"


def test_corrections_trained_while_a_newer_memory_is_installed_are_kept(cells: tuple[Cell, Cell]) -> None:
    a, b = cells
    a.teach(P1, -0.02, 10)
    b.memory.train("admin", TOOL, P2, 0.02)  # trained, not handed to the memory sync yet
    b.memory.train("admin", TOOL, P2, 0.02)
    assert b.memory_sync.reload("admin", TOOL) == 10
    expected = a.memory.network("admin", TOOL)
    expected.learn_error(P2, 0.02)
    expected.learn_error(P2, 0.02)
    np.testing.assert_array_equal(
        b.memory.network("admin", TOOL).predict_many(GRID),
        expected.predict_many(GRID),
        "A's memory with B's two on top",
    )
    assert b.memory.calc("admin", TOOL, P2) > 0.02


def test_a_reload_reports_the_new_revision_only_once_the_live_memory_holds_it(
    cells: tuple[Cell, Cell],
) -> None:
    """A state reads the committed revision and the live memory's units apart: between the
    two, it must never say the new revision with the old (here: empty) network."""
    a, b = cells
    assert a.teach(P1, -0.02, 10) == 10
    seen: list[tuple[int, int]] = []  # (committed revision, live units) when B installs
    install = b.memory_sync.run_between_ticks

    def between_ticks(change):
        seen.append((b.memory_sync.committed_revision("admin", TOOL), b.memory.n_units("admin", TOOL)))
        install(change)
        seen.append((b.memory_sync.committed_revision("admin", TOOL), b.memory.n_units("admin", TOOL)))

    b.memory_sync.run_between_ticks = between_ticks
    assert b.memory_sync.reload("admin", TOOL) == 10
    assert seen[0] == (0, 0), "the new revision reported before the network was installed"
    assert seen[-1][1] > 0
    assert b.memory_sync.committed_revision("admin", TOOL) == 10


def test_a_merged_commit_reports_its_revision_only_with_the_merged_network(cells: tuple[Cell, Cell]) -> None:
    a, b = cells
    assert a.teach(P1, -0.02, 10) == 10
    seen: list[int] = []  # the committed revision B reports when it installs the merge
    install = b.memory_sync.run_between_ticks

    def between_ticks(change):
        seen.append(b.memory_sync.committed_revision("admin", TOOL))
        install(change)

    b.memory_sync.run_between_ticks = between_ticks
    assert b.teach(P2, 0.02, 4) == 14 and b.memory_sync.merges == 1
    assert seen == [0], "the merged revision reported before the merged network was installed"


def test_a_commit_the_database_refuses_is_kept_and_committed_later(
    cells: tuple[Cell, Cell], url: str
) -> None:
    a, _ = cells
    a.teach(P1, -0.02, 5)
    other = make_engine(url)  # an operator's mistake: the table is away for a while
    with other.begin() as connection:
        connection.execute(sa.text("ALTER TABLE memories RENAME TO memories_away"))
    try:
        failures = a.memory_sync.failures
        a.teach(P2, 0.02, 4)
        wait_until(lambda: a.memory_sync.failures > failures)
        assert a.memory_sync.committed_revision("admin", TOOL) == 5, "nothing reported that is not stored"
    finally:
        with other.begin() as connection:
            connection.execute(sa.text("ALTER TABLE memories_away RENAME TO memories"))
        other.dispose()
    wait_until(lambda: a.memory_sync.committed_revision("admin", TOOL) == 9)
    revision, stored, logged = _stored(a)
    assert revision == 9 and logged == list(range(1, 10))
    assert stored.to_state() == a.memory.network("admin", TOOL).to_state()


def test_a_stored_state_that_cannot_be_decoded_is_built_on_afresh():
    from app.store.memory_sync import _network
    from app.store.repository import MemoryRecord

    broken = MemoryRecord(
        "admin", TOOL, 7, 1, {}, {"format": "not an M-RAN state"}, "import", datetime.now(UTC)
    )
    assert _network(broken) is None
