"""ttw REST service: a thin FastAPI layer over :mod:`ttw_core`.

Layout (full-stack-fastapi-template style): ``core/config.py`` (settings behind a
cached getter), ``db/`` (SQLAlchemy 2.0 models, engine built at start-up, never at
import time), ``schemas/`` (pydantic request/response models), ``services/``
(transactions, unit conversion at the edge, caching, calls into the core),
``api/routes/`` (a router parses, calls one service, returns a schema).
No physics here.
"""
