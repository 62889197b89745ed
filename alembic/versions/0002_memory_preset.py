"""memories: the name of the parameter preset a memory was created with

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-13 09:40:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    """Add memories.preset (nullable: memories from before are of an unknown preset)."""
    with op.batch_alter_table("memories", schema=None) as batch_op:
        batch_op.add_column(sa.Column("preset", sa.String(length=32), nullable=True))


def downgrade() -> None:
    """Drop memories.preset."""
    with op.batch_alter_table("memories", schema=None) as batch_op:
        batch_op.drop_column("preset")
