"""Alembic migration scripts of the ttw service (env.py, versions/).

Run programmatically by :mod:`app.db.migrate` (the service upgrades to head at start), or with
``alembic -c migrations/alembic.ini upgrade head``.
"""
