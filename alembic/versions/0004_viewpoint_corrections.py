"""corrections: the viewpoint errors of a correction

A correction (one policy tick that trained) may train the viewpoint angles besides, or
instead of, the zoom. ``azimuth_error`` and ``elevation_error`` [rad] are null where that
angle was not trained (every correction from before); a correction that trained only the
viewpoint has ``error`` 0 (Algorithm 1 never trains a zoom err of 0).

Revision ID: 0004_viewpoint
Revises: 0003_login_links
Create Date: 2026-12-15 04:05:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0004_viewpoint"
down_revision = "0003_login_links"
branch_labels = None
depends_on = None


def upgrade() -> None:
    """Add corrections.azimuth_error and corrections.elevation_error (nullable)."""
    with op.batch_alter_table("corrections", schema=None) as batch_op:
        batch_op.add_column(sa.Column("azimuth_error", sa.Float(), nullable=True))
        batch_op.add_column(sa.Column("elevation_error", sa.Float(), nullable=True))


def downgrade() -> None:
    """Drop them."""
    with op.batch_alter_table("corrections", schema=None) as batch_op:
        batch_op.drop_column("elevation_error")
        batch_op.drop_column("azimuth_error")
