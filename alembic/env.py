"""Alembic environment: the URL from the code's configuration, metadata from the models.

The service (``app/store/database.py``) sets the URL. A developer's ``alembic upgrade head``
from the repository (``alembic.ini``, which names no database) migrates the service's own
database: ``LCP_DATABASE_URL``, or the SQLite file in ``LCP_DATA_DIR`` (``./data``).
"""

from __future__ import annotations

from sqlalchemy import engine_from_config, pool

from alembic import context
from app.settings import Settings
from app.store.models import Base

config = context.config
target_metadata = Base.metadata

if not config.get_main_option("sqlalchemy.url"):
    settings = Settings()
    if not settings.database_url:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
    config.set_main_option("sqlalchemy.url", settings.resolved_database_url.replace("%", "%%"))


def run_migrations_offline() -> None:
    """Emit SQL without a connection."""
    context.configure(
        url=config.get_main_option("sqlalchemy.url"),
        target_metadata=target_metadata,
        literal_binds=True,
        render_as_batch=True,
    )
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_online() -> None:
    """Migrate over a connection (batch mode, so that SQLite can alter tables)."""
    connectable = engine_from_config(
        config.get_section(config.config_ini_section, {}),
        prefix="sqlalchemy.",
        poolclass=pool.NullPool,
    )
    with connectable.connect() as connection:
        context.configure(
            connection=connection, target_metadata=target_metadata, render_as_batch=True
        )
        with context.begin_transaction():
            context.run_migrations()


if context.is_offline_mode():
    run_migrations_offline()
else:
    run_migrations_online()
