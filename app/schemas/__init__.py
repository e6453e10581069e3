"""Pydantic request/response schemas of the HTTP API (separate from the ORM tables)."""
