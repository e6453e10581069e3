"""Persistence: SQLAlchemy 2.0 declarative models, engine/session factory, migrations."""
