"""Persistence: SQLAlchemy models, the database engine, repositories and the writer thread."""
