"""The tables (SQLAlchemy 2, portable: nothing SQLite-only, so PostgreSQL works too).

- ``operators``: accounts, with an argon2 password hash and a role;
- ``sessions``: login tokens (only their SHA-256 is stored);
- ``login_links``: one-time login links (since 0003; SHA-256 only), a kind of token of
  their own: a session token is never a link, and a link is used up by its one use;
- ``tools``: the cell's tools, mirrored from ``robots/cell.toml``;
- ``memories``: one M-RAN state per operator × tool, with its parameters and a revision
  that grows with every committed change;
- ``corrections``: an append-only log of the operator's zoom corrections;
- ``population_memories`` (since 0005): per tool, the networks fitted to every
  contributing operator's memory (a new operator's warm start), one row per revision;
  ``operators.in_population`` says who contributes, ``memories.origin`` where a memory
  started from.
"""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    String,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column
from sqlalchemy.sql.expression import true as sa_true


class Base(DeclarativeBase):
    """Declarative base of all tables."""


class Operator(Base):
    """An account."""

    __tablename__ = "operators"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    password_hash: Mapped[str] = mapped_column(String(256))
    role: Mapped[str] = mapped_column(String(16), default="operator")  # operator | admin
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    # whether this operator's memories teach the population (since 0005)
    in_population: Mapped[bool] = mapped_column(Boolean, default=True, server_default=sa_true())


class LoginSession(Base):
    """A login token of an operator (the token itself is never stored)."""

    __tablename__ = "sessions"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    token_sha256: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    operator_id: Mapped[int] = mapped_column(ForeignKey("operators.id", ondelete="CASCADE"))
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    expires_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class LoginLink(Base):
    """A one-time login link of an operator (since 0003; the token itself is never stored)."""

    __tablename__ = "login_links"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    token_sha256: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    operator_id: Mapped[int] = mapped_column(ForeignKey("operators.id", ondelete="CASCADE"))
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    expires_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class Tool(Base):
    """A tool of the cell."""

    __tablename__ = "tools"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    label: Mapped[str] = mapped_column(String(128))


class Memory(Base):
    """The preference memory of one operator for one tool."""

    __tablename__ = "memories"
    __table_args__ = (UniqueConstraint("operator_id", "tool_id", name="uq_memory_operator_tool"),)
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    operator_id: Mapped[int] = mapped_column(ForeignKey("operators.id", ondelete="CASCADE"))
    tool_id: Mapped[int] = mapped_column(ForeignKey("tools.id", ondelete="CASCADE"))
    revision: Mapped[int] = mapped_column(Integer, default=0)
    units: Mapped[int] = mapped_column(Integer, default=0)
    preset: Mapped[str | None] = mapped_column(String(32), nullable=True)  # since 0002
    parameters: Mapped[dict] = mapped_column(JSON)
    state: Mapped[dict] = mapped_column(JSON)  # MRAN.to_state()
    updated_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    # where it started: {"population": revision, "operators": N}; null: empty (since 0005)
    origin: Mapped[dict | None] = mapped_column(JSON, nullable=True)


class Correction(Base):
    """One learned zoom correction (a policy tick that trained)."""

    __tablename__ = "corrections"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    time: Mapped[datetime] = mapped_column(DateTime(timezone=True), index=True)
    operator_id: Mapped[int] = mapped_column(ForeignKey("operators.id", ondelete="CASCADE"))
    tool_id: Mapped[int] = mapped_column(ForeignKey("tools.id", ondelete="CASCADE"))
    x: Mapped[float] = mapped_column(Float)  # [m] tool position, world
    y: Mapped[float] = mapped_column(Float)
    z: Mapped[float] = mapped_column(Float)
    joystick: Mapped[float] = mapped_column(Float)  # j in [−1, 1]
    error: Mapped[float] = mapped_column(Float)  # err [m] (0: the zoom was not trained)
    # the viewpoint angles' err [rad], null where not trained (since 0004)
    azimuth_error: Mapped[float | None] = mapped_column(Float, nullable=True)
    elevation_error: Mapped[float | None] = mapped_column(Float, nullable=True)
    memory_revision: Mapped[int] = mapped_column(Integer)  # the memory's revision after it


class PopulationMemory(Base):
    """One revision of a tool's population networks (since 0005)."""

    __tablename__ = "population_memories"
    __table_args__ = (UniqueConstraint("tool_id", "revision", name="uq_population_tool_revision"),)
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    tool_id: Mapped[int] = mapped_column(ForeignKey("tools.id", ondelete="CASCADE"))
    revision: Mapped[int] = mapped_column(Integer)
    operators: Mapped[int] = mapped_column(Integer)  # memories that contributed
    units: Mapped[int] = mapped_column(Integer)
    preset: Mapped[str | None] = mapped_column(String(32), nullable=True)
    parameters: Mapped[dict] = mapped_column(JSON)
    state: Mapped[dict] = mapped_column(JSON)  # PreferenceNetworks.to_state()
    # [[operator, memory revision], ...] it was built from ([]: imported)
    sources: Mapped[list] = mapped_column(JSON)
    built_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
