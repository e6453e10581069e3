"""Services: transactions, unit conversion at the edge, caching and calls into ttw_core.

A route calls one service function; services raise the errors of :mod:`.errors`, which
the API layer turns into HTTP responses.
"""
