"""Persistence: SQLAlchemy models, the database engine, repositories and the memory sync thread."""
