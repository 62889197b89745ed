"""population: a population memory per tool, the memories' origin, who contributes

A new operator (or an operator with a tool new to them) starts from the population
memory of the tool: the networks fitted to the other operators' memories. Each rebuild
is a new row of ``population_memories`` (a memory that started from one names its
revision in ``memories.origin``); ``operators.in_population`` (default true) lets an
admin keep an operator's memories out of it.

Revision ID: 0005_population
Revises: 0004_viewpoint
Create Date: 2026-12-23 20:10:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0005_population"
down_revision = "0004_viewpoint"
branch_labels = None
depends_on = None


def upgrade() -> None:
    """Create population_memories; add memories.origin and operators.in_population."""
    op.create_table(
        "population_memories",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("tool_id", sa.Integer(), sa.ForeignKey("tools.id", ondelete="CASCADE"), nullable=False),
        sa.Column("revision", sa.Integer(), nullable=False),
        sa.Column("operators", sa.Integer(), nullable=False),
        sa.Column("units", sa.Integer(), nullable=False),
        sa.Column("preset", sa.String(length=32), nullable=True),
        sa.Column("parameters", sa.JSON(), nullable=False),
        sa.Column("state", sa.JSON(), nullable=False),
        sa.Column("sources", sa.JSON(), nullable=False),
        sa.Column("built_at", sa.DateTime(timezone=True), nullable=False),
        sa.UniqueConstraint("tool_id", "revision", name="uq_population_tool_revision"),
    )
    with op.batch_alter_table("memories", schema=None) as batch_op:
        batch_op.add_column(sa.Column("origin", sa.JSON(), nullable=True))
    with op.batch_alter_table("operators", schema=None) as batch_op:
        batch_op.add_column(
            sa.Column("in_population", sa.Boolean(), nullable=False, server_default=sa.true())
        )


def downgrade() -> None:
    """Drop them."""
    with op.batch_alter_table("operators", schema=None) as batch_op:
        batch_op.drop_column("in_population")
    with op.batch_alter_table("memories", schema=None) as batch_op:
        batch_op.drop_column("origin")
    op.drop_table("population_memories")
