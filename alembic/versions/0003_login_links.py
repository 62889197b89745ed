"""login_links: one-time login links become a kind of token of their own

Until 0002 a login link was a row of ``sessions`` with ``one_time`` set, and the link
route accepted any session token. Links move to ``login_links`` (pending ones are kept),
and ``sessions.one_time`` goes.

Revision ID: 0003_login_links
Revises: 0002
Create Date: 2026-12-15 00:50:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003_login_links"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    """Create login_links, move the pending links there, drop sessions.one_time."""
    op.create_table(
        "login_links",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("token_sha256", sa.String(length=64), nullable=False),
        sa.Column("operator_id", sa.Integer(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("expires_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["operator_id"], ["operators.id"], ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id"),
    )
    with op.batch_alter_table("login_links", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_login_links_token_sha256"), ["token_sha256"], unique=True)
    op.execute(
        "INSERT INTO login_links (token_sha256, operator_id, created_at, expires_at) "
        "SELECT token_sha256, operator_id, created_at, expires_at FROM sessions WHERE one_time"
    )
    op.execute("DELETE FROM sessions WHERE one_time")
    with op.batch_alter_table("sessions", schema=None) as batch_op:
        batch_op.drop_column("one_time")


def downgrade() -> None:
    """Put sessions.one_time back and the pending links into sessions."""
    with op.batch_alter_table("sessions", schema=None) as batch_op:
        batch_op.add_column(sa.Column("one_time", sa.Boolean(), nullable=False,
                                      server_default=sa.false()))
    op.execute(
        "INSERT INTO sessions (token_sha256, operator_id, created_at, expires_at, one_time) "
        "SELECT token_sha256, operator_id, created_at, expires_at, TRUE FROM login_links"
    )
    with op.batch_alter_table("login_links", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_login_links_token_sha256"))
    op.drop_table("login_links")
