"""The repository: every read and write of the database, one short transaction each.

Memories are written by compare-and-swap on their revision: a write names the revision it
was made from (``expected_revision``) and succeeds only if that is still the stored one,
so two cells that share the database never overwrite each other's corrections unseen (the
loser gets :class:`MemoryConflictError` and merges, see ``app/store/memory_sync.py``). A
memory's revision only grows: an import or a forget is a new revision of the same row
(a forgotten memory is a row with no network), never a deleted row whose numbers could
come back.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any, cast

from sqlalchemy import CursorResult, Engine, delete, func, select, update
from sqlalchemy.exc import IntegrityError

from app.store.database import session_factory
from app.store.models import Correction, LoginLink, LoginSession, Memory, Operator, PopulationMemory, Tool
from app.store.token_digest import token_digest


class StoreError(ValueError):
    """A write the database refused (an existing name, an unknown operator or tool)."""


class MemoryConflictError(StoreError):
    """A memory write made from a revision that is no longer the stored one."""

    def __init__(self, operator: str, tool: str, expected: int, stored: int) -> None:
        super().__init__(f"the memory of {operator} for {tool} is at revision {stored}, not {expected}")
        self.expected = expected
        self.stored = stored  # the revision in the database when the write was refused


REPLACE_ATTEMPTS = 20  # compare-and-swap tries of an import or a forget before giving up


@dataclass(frozen=True)
class OperatorRecord:
    """An account, without its password hash."""

    id: int
    name: str
    role: str
    created_at: datetime
    in_population: bool = True  # their memories teach the population


@dataclass(frozen=True)
class MemoryRecord:
    """A stored memory."""

    operator: str
    tool: str
    revision: int
    units: int
    parameters: dict[str, Any]
    state: dict[str, Any]
    preset: str | None
    updated_at: datetime
    origin: dict[str, Any] | None = None  # {"population": revision, "operators": N}; None: empty


@dataclass(frozen=True)
class PopulationRecord:
    """One revision of a tool's population memory."""

    tool: str
    revision: int
    operators: int  # memories that contributed
    units: int
    parameters: dict[str, Any]
    state: dict[str, Any]
    preset: str | None
    sources: list[tuple[str, int]]  # (operator, memory revision) it was built from
    built_at: datetime

    @property
    def origin(self) -> dict[str, Any]:
        """What a memory that starts from this one records as its origin."""
        return {"population": self.revision, "operators": self.operators}


@dataclass(frozen=True)
class CorrectionRecord:
    """A logged correction, ready to append."""

    time: datetime
    operator: str
    tool: str
    position: tuple[float, float, float]  # [m]
    joystick: float
    error: float  # [m] (0: the zoom was not trained, only the viewpoint)
    memory_revision: int
    azimuth_error: float | None = None  # [rad] the viewpoint's, None: not trained
    elevation_error: float | None = None  # [rad]

    @property
    def zoom_error(self) -> float | None:
        """The zoom's err [m] to replay, None when this correction trained the viewpoint only."""
        if self.error == 0.0 and (self.azimuth_error is not None or self.elevation_error is not None):
            return None
        return self.error


def _now() -> datetime:
    return datetime.now(UTC)


def _aware(moment: datetime) -> datetime:
    """``moment`` with a time zone (SQLite returns naive UTC datetimes)."""
    return moment if moment.tzinfo else moment.replace(tzinfo=UTC)


def _operator(record: Operator) -> OperatorRecord:
    return OperatorRecord(record.id, record.name, record.role, record.created_at, record.in_population)


class Repository:
    """Operators, sessions, tools, memories and corrections."""

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self._session = session_factory(engine)

    # -- operators ------------------------------------------------------------------------
    def count_operators(self) -> int:
        """How many accounts there are."""
        with self._session() as session:
            return session.scalar(select(func.count(Operator.id))) or 0

    def create_operator(self, name: str, password_hash: str, role: str) -> OperatorRecord:
        """A new account; raises :class:`StoreError` if the name is taken."""
        with self._session() as session:
            record = Operator(name=name, password_hash=password_hash, role=role, created_at=_now())
            session.add(record)
            try:
                session.commit()
            except IntegrityError:
                raise StoreError(f"an operator called {name!r} exists already") from None
            return _operator(record)

    def operator(self, name: str) -> OperatorRecord | None:
        """The account called ``name``."""
        with self._session() as session:
            record = session.scalar(select(Operator).where(Operator.name == name))
            return _operator(record) if record else None

    def password_hash(self, name: str) -> str | None:
        """The stored hash of ``name``'s password (None for an unknown name)."""
        with self._session() as session:
            return session.scalar(select(Operator.password_hash).where(Operator.name == name))

    def operators(self) -> list[OperatorRecord]:
        """All accounts, by name."""
        with self._session() as session:
            return [_operator(r) for r in session.scalars(select(Operator).order_by(Operator.name))]

    def remove_operator(self, name: str) -> bool:
        """Delete an account with its sessions, memories and corrections."""
        with self._session() as session:
            record = session.scalar(select(Operator).where(Operator.name == name))
            if record is None:
                return False
            for table in (LoginSession, LoginLink, Memory, Correction):
                session.execute(delete(table).where(table.operator_id == record.id))
            session.delete(record)
            session.commit()
            return True

    # -- login sessions -------------------------------------------------------------------
    def create_session(self, name: str, token: str, lifetime: timedelta) -> None:
        """Store a session token of ``name``."""
        with self._session() as session:
            operator_id = self._operator_id(session, name)
            now = _now()
            session.add(
                LoginSession(
                    token_sha256=token_digest(token),
                    operator_id=operator_id,
                    created_at=now,
                    expires_at=now + lifetime,
                )
            )
            session.commit()

    def session_operator(self, token: str) -> OperatorRecord | None:
        """The operator a valid (known, unexpired) session token belongs to."""
        with self._session() as session:
            found = session.execute(
                select(LoginSession.expires_at, Operator)
                .join(Operator, Operator.id == LoginSession.operator_id)
                .where(LoginSession.token_sha256 == token_digest(token))
            ).first()
            if found is None or _aware(found[0]) < _now():
                return None
            return _operator(found[1])

    def live_sessions(self, digests: Iterable[str]) -> dict[str, str]:
        """Of the sessions with these token digests (SHA-256), the known, unexpired ones,
        each with its operator's name: one query for every open console's re-check."""
        wanted = sorted(set(digests))
        if not wanted:
            return {}
        now = _now()
        with self._session() as session:
            rows = session.execute(
                select(LoginSession.token_sha256, LoginSession.expires_at, Operator.name)
                .join(Operator, Operator.id == LoginSession.operator_id)
                .where(LoginSession.token_sha256.in_(wanted))
            ).all()
        return {digest: name for digest, expires, name in rows if _aware(expires) >= now}

    def end_session(self, token: str) -> None:
        """Forget a token (logout)."""
        with self._session() as session:
            session.execute(delete(LoginSession).where(LoginSession.token_sha256 == token_digest(token)))
            session.commit()

    # -- login links ----------------------------------------------------------------------
    def create_login_link(self, name: str, token: str, lifetime: timedelta) -> None:
        """Store a one-time login link of ``name`` (a token of its own kind)."""
        with self._session() as session:
            operator_id = self._operator_id(session, name)
            now = _now()
            session.add(
                LoginLink(
                    token_sha256=token_digest(token),
                    operator_id=operator_id,
                    created_at=now,
                    expires_at=now + lifetime,
                )
            )
            session.commit()

    def use_login_link(self, token: str) -> OperatorRecord | None:
        """Use up a login link: its operator if it was known and unexpired, else None.

        The link's row is deleted in the same transaction, and only the one transaction
        that deletes it gets the operator: two uses at once cannot both succeed. A
        session token is never a link.
        """
        digest = token_digest(token)
        with self._session() as session:
            found = session.execute(
                select(LoginLink.expires_at, Operator)
                .join(Operator, Operator.id == LoginLink.operator_id)
                .where(LoginLink.token_sha256 == digest)
            ).first()
            if found is None:
                return None
            deleted = cast(
                CursorResult, session.execute(delete(LoginLink).where(LoginLink.token_sha256 == digest))
            )
            session.commit()
            if deleted.rowcount != 1 or _aware(found[0]) < _now():
                return None
            return _operator(found[1])

    def _operator_id(self, session, name: str) -> int:
        operator_id = session.scalar(select(Operator.id).where(Operator.name == name))
        if operator_id is None:
            raise StoreError(f"unknown operator {name!r}")
        return operator_id

    # -- tools ----------------------------------------------------------------------------
    def sync_tools(self, tools: Iterable[tuple[str, str]]) -> None:
        """Make the tools table hold the cell's tools (name, label); keeps old ones."""
        with self._session() as session:
            known = {t.name: t for t in session.scalars(select(Tool))}
            for name, label in tools:
                if name in known:
                    known[name].label = label
                else:
                    session.add(Tool(name=name, label=label))
            session.commit()

    # -- memories -------------------------------------------------------------------------
    def _ids(self, session, operator: str, tool: str) -> tuple[int, int]:
        operator_id = session.scalar(select(Operator.id).where(Operator.name == operator))
        tool_id = session.scalar(select(Tool.id).where(Tool.name == tool))
        if operator_id is None:
            raise StoreError(f"unknown operator {operator!r}")
        if tool_id is None:
            raise StoreError(f"unknown tool {tool!r}")
        return operator_id, tool_id

    def save_memory(
        self,
        record: MemoryRecord,
        corrections: Sequence[CorrectionRecord] = (),
        *,
        expected_revision: int = 0,
        set_origin: bool = False,
    ) -> None:
        """Store a memory and append corrections, in one transaction, if the stored memory is
        still at ``expected_revision`` (0: none is stored yet). The stored origin is kept
        (a commit trains the memory it started from) unless ``set_origin`` or the row is new.

        Raises:
            MemoryConflictError: the stored revision is another (nothing is written).
            StoreError: an unknown operator or tool, or a revision that does not grow.
        """
        if record.revision <= expected_revision:
            raise StoreError(f"revision {record.revision} does not follow {expected_revision}")
        with self._session() as session:
            operator_id, tool_id = self._ids(session, record.operator, record.tool)
            values = {
                "revision": record.revision,
                "units": record.units,
                "parameters": record.parameters,
                "state": record.state,
                "preset": record.preset,
                "updated_at": record.updated_at,
            }
            if set_origin:
                values["origin"] = record.origin
            written = cast(
                CursorResult,
                session.execute(
                    update(Memory)
                    .where(
                        Memory.operator_id == operator_id,
                        Memory.tool_id == tool_id,
                        Memory.revision == expected_revision,
                    )
                    .values(**values)
                    .execution_options(synchronize_session=False)
                ),
            ).rowcount
            if written != 1:
                stored = session.scalar(
                    select(Memory.revision).where(
                        Memory.operator_id == operator_id, Memory.tool_id == tool_id
                    )
                )
                if stored is not None or expected_revision != 0:
                    session.rollback()
                    raise MemoryConflictError(record.operator, record.tool, expected_revision, stored or 0)
                values["origin"] = record.origin
                session.add(Memory(operator_id=operator_id, tool_id=tool_id, **values))
                try:
                    session.flush()  # a cell that inserted the same key first wins
                except IntegrityError:
                    session.rollback()
                    raise MemoryConflictError(
                        record.operator, record.tool, 0, self.memory_revision(record.operator, record.tool)
                    ) from None
            for c in corrections:
                c_operator, c_tool = self._ids(session, c.operator, c.tool)
                session.add(
                    Correction(
                        time=c.time,
                        operator_id=c_operator,
                        tool_id=c_tool,
                        x=c.position[0],
                        y=c.position[1],
                        z=c.position[2],
                        joystick=c.joystick,
                        error=c.error,
                        memory_revision=c.memory_revision,
                        azimuth_error=c.azimuth_error,
                        elevation_error=c.elevation_error,
                    )
                )
            session.commit()

    def replace_memory(
        self,
        operator: str,
        tool: str,
        *,
        state: dict[str, Any],
        units: int,
        parameters: dict[str, Any],
        preset: str | None,
        origin: dict[str, Any] | None = None,
    ) -> MemoryRecord:
        """Store ``state`` as the next revision of the memory, whatever the stored one is (an
        import; ``state`` ``{}`` forgets), with ``origin`` as where it started from:
        compare-and-swap, retried while other cells write.

        Raises:
            StoreError: an unknown operator or tool, or the memory changed on every try.
        """
        for _ in range(REPLACE_ATTEMPTS):
            expected = self.memory_revision(operator, tool)
            record = MemoryRecord(
                operator, tool, expected + 1, units, parameters, state, preset, _now(), origin
            )
            try:
                self.save_memory(record, expected_revision=expected, set_origin=True)
            except MemoryConflictError:
                continue
            return record
        raise StoreError(f"the memory of {operator} for {tool} kept changing; try again")

    def forget_memory(self, operator: str, tool: str) -> MemoryRecord | None:
        """Forget a memory: its next revision has no network (the row stays, so that the
        revision keeps growing); None if none was ever stored."""
        if self.memory_revision(operator, tool) == 0:
            return None
        return self.replace_memory(operator, tool, state={}, units=0, parameters={}, preset=None)

    def memory_revision(self, operator: str, tool: str) -> int:
        """The stored revision of the memory (0: none stored), without reading its state."""
        with self._session() as session:
            operator_id, tool_id = self._ids(session, operator, tool)
            return (
                session.scalar(
                    select(Memory.revision).where(
                        Memory.operator_id == operator_id, Memory.tool_id == tool_id
                    )
                )
                or 0
            )

    def memory(self, operator: str, tool: str) -> MemoryRecord | None:
        """The stored memory of ``operator`` for ``tool``."""
        records = self.memories(operator=operator, tool=tool)
        return records[0] if records else None

    def memory_revisions(self) -> list[tuple[str, str, int, int]]:
        """``(operator, tool, revision, units)`` of every stored memory, without reading or
        decoding the networks themselves (what a watcher of revisions needs)."""
        with self._session() as session:
            query = (
                select(Operator.name, Tool.name, Memory.revision, Memory.units)
                .join(Operator, Operator.id == Memory.operator_id)
                .join(Tool, Tool.id == Memory.tool_id)
                .order_by(Operator.name, Tool.name)
            )
            return [(o, t, revision, units) for o, t, revision, units in session.execute(query)]

    def memories(self, *, operator: str | None = None, tool: str | None = None) -> list[MemoryRecord]:
        """Stored memories, optionally of one operator and/or one tool."""
        with self._session() as session:
            query = (
                select(Memory, Operator.name, Tool.name)
                .join(Operator, Operator.id == Memory.operator_id)
                .join(Tool, Tool.id == Memory.tool_id)
                .order_by(Operator.name, Tool.name)
            )
            if operator is not None:
                query = query.where(Operator.name == operator)
            if tool is not None:
                query = query.where(Tool.name == tool)
            return [
                MemoryRecord(
                    o, t, m.revision, m.units, m.parameters, m.state, m.preset, m.updated_at, m.origin
                )
                for m, o, t in session.execute(query)
            ]

    # -- corrections ----------------------------------------------------------------------
    def corrections(self, *, operator: str | None, offset: int, limit: int) -> tuple[int, list[dict]]:
        """A page of the correction log (newest first) and the total count."""
        with self._session() as session:
            query = (
                select(Correction, Operator.name, Tool.name)
                .join(Operator, Operator.id == Correction.operator_id)
                .join(Tool, Tool.id == Correction.tool_id)
            )
            count = select(func.count(Correction.id)).join(Operator, Operator.id == Correction.operator_id)
            if operator is not None:
                query = query.where(Operator.name == operator)
                count = count.where(Operator.name == operator)
            rows = session.execute(query.order_by(Correction.id.desc()).offset(offset).limit(limit))
            page = [
                {
                    "id": c.id,
                    "time": c.time,
                    "operator": o,
                    "tool": t,
                    "position": [c.x, c.y, c.z],
                    "joystick": c.joystick,
                    "error": c.error,
                    "memory_revision": c.memory_revision,
                    "azimuth_error": c.azimuth_error,
                    "elevation_error": c.elevation_error,
                }
                for c, o, t in rows
            ]
            return session.scalar(count) or 0, page

    def correction_sites(
        self, operator: str, tool: str, limit: int = 500
    ) -> list[tuple[float, float, float]]:
        """Where [m] ``operator`` corrected with ``tool``: the newest ``limit`` places."""
        with self._session() as session:
            operator_id, tool_id = self._ids(session, operator, tool)
            rows = session.execute(
                select(Correction.x, Correction.y, Correction.z)
                .where(Correction.operator_id == operator_id, Correction.tool_id == tool_id)
                .order_by(Correction.id.desc())
                .limit(limit)
            )
            return [(x, y, z) for x, y, z in rows]

    # -- population memories --------------------------------------------------------------
    def set_in_population(self, name: str, included: bool) -> bool:
        """Whether ``name``'s memories teach the population; False for an unknown name."""
        with self._session() as session:
            written = cast(
                CursorResult,
                session.execute(update(Operator).where(Operator.name == name).values(in_population=included)),
            ).rowcount
            session.commit()
            return written == 1

    def population_sources(self, tool: str) -> list[tuple[str, int]]:
        """``(operator, revision)`` of every memory of ``tool`` that teaches the population:
        stored with a network, of an operator in the population (by name)."""
        with self._session() as session:
            query = (
                select(Operator.name, Memory.revision)
                .join(Operator, Operator.id == Memory.operator_id)
                .join(Tool, Tool.id == Memory.tool_id)
                .where(Tool.name == tool, Operator.in_population.is_(True), Memory.units > 0)
                .order_by(Operator.name)
            )
            return [(name, revision) for name, revision in session.execute(query)]

    def population(self, tool: str, revision: int | None = None) -> PopulationRecord | None:
        """The population memory of ``tool``: its newest revision, or ``revision``."""
        with self._session() as session:
            query = (
                select(PopulationMemory)
                .join(Tool, Tool.id == PopulationMemory.tool_id)
                .where(Tool.name == tool)
                .order_by(PopulationMemory.revision.desc())
                .limit(1)
            )
            if revision is not None:
                query = query.where(PopulationMemory.revision == revision)
            row = session.scalar(query)
            if row is None:
                return None
            return PopulationRecord(
                tool,
                row.revision,
                row.operators,
                row.units,
                row.parameters,
                row.state,
                row.preset,
                [(str(name), int(rev)) for name, rev in row.sources],
                _aware(row.built_at),
            )

    def save_population(self, record: PopulationRecord, *, keep: int = 20) -> bool:
        """Store ``record`` as the tool's newest population revision; False (nothing written)
        if that revision exists already (another service built it first). Revisions older
        than the newest ``keep`` are dropped, except those a memory started from.

        Raises:
            StoreError: an unknown tool.
        """
        with self._session() as session:
            tool_id = session.scalar(select(Tool.id).where(Tool.name == record.tool))
            if tool_id is None:
                raise StoreError(f"unknown tool {record.tool!r}")
            session.add(
                PopulationMemory(
                    tool_id=tool_id,
                    revision=record.revision,
                    operators=record.operators,
                    units=record.units,
                    preset=record.preset,
                    parameters=record.parameters,
                    state=record.state,
                    sources=[list(source) for source in record.sources],
                    built_at=record.built_at,
                )
            )
            try:
                session.flush()
            except IntegrityError:
                session.rollback()
                return False
            origins = session.scalars(
                select(Memory.origin).where(Memory.tool_id == tool_id, Memory.origin.is_not(None))
            )
            used = {o.get("population") for o in origins if isinstance(o, dict)}
            stale = session.scalars(
                select(PopulationMemory.revision).where(
                    PopulationMemory.tool_id == tool_id, PopulationMemory.revision <= record.revision - keep
                )
            )
            dropped = [revision for revision in stale if revision not in used]
            if dropped:
                session.execute(
                    delete(PopulationMemory).where(
                        PopulationMemory.tool_id == tool_id, PopulationMemory.revision.in_(dropped)
                    )
                )
            session.commit()
            return True

    def warm_start_memory(self, operator: str, tool: str) -> MemoryRecord | None:
        """Start ``operator``'s memory for ``tool`` as a copy of the tool's newest population
        memory (its revision 1, with the population as its origin), if no memory of the key
        was ever stored (a forgotten one stays empty) and the population has a network;
        None otherwise (nothing is written)."""
        if self.memory_revision(operator, tool) != 0:
            return None
        population = self.population(tool)
        if population is None or population.units == 0:
            return None
        record = MemoryRecord(
            operator,
            tool,
            1,
            population.units,
            population.parameters,
            population.state,
            population.preset,
            _now(),
            population.origin,
        )
        try:
            self.save_memory(record, expected_revision=0)
        except MemoryConflictError:  # a first correction or another cell came first
            return None
        return record
