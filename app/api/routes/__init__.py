"""Routers, one module per resource. A route parses, calls one service, returns a schema.

Reserved for later issues: ``/`` and ``/static`` (dashboard), comparisons/diagnoses/vehicle
versions/effects (validation issue) as further modules here.
"""
