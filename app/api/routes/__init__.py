"""Routers, one module per resource. A route parses, calls one service, returns a schema."""
