"""Engine and session factory, built by :func:`create_database` (at start-up, never at import)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker


@dataclass
class Database:
    """An engine and its session factory."""

    engine: Engine
    sessionmaker: sessionmaker[Session]

    @property
    def url(self) -> str:
        return self.engine.url.render_as_string(hide_password=True)

    @contextmanager
    def session(self) -> Iterator[Session]:
        """A session; rolled back on error, always closed (callers commit)."""
        session = self.sessionmaker()
        try:
            yield session
        except BaseException:
            session.rollback()
            raise
        finally:
            session.close()

    def dispose(self) -> None:
        self.engine.dispose()


def _sqlite_pragmas(dbapi_connection, connection_record) -> None:  # pragma: no cover - trivial
    cur = dbapi_connection.cursor()
    cur.execute("PRAGMA foreign_keys=ON")
    cur.execute("PRAGMA busy_timeout=10000")
    try:
        cur.execute("PRAGMA journal_mode=WAL")
    except Exception:
        pass
    cur.execute("PRAGMA synchronous=NORMAL")
    cur.close()


def create_database(url: str, *, echo: bool = False, pool_size: int | None = None) -> Database:
    """Engine for ``url``. SQLite gets foreign keys, WAL and a busy timeout (threads and
    worker processes share the file); other backends get pre-ping. ``postgresql://`` URLs use
    psycopg 3 (``postgresql+psycopg://``).

    ``pool_size``: connections kept (no overflow); the service passes its request threads plus
    its job workers, so a thread never waits for a connection another thread holds while it
    computes (no session is held during a computation either)."""
    parsed = make_url(url)
    if parsed.drivername in ("postgresql", "postgres"):
        # A plain postgresql:// URL means SQLAlchemy's default driver (psycopg2, not a dependency):
        # use psycopg 3, the driver the ``postgres`` extra installs.
        parsed = parsed.set(drivername="postgresql+psycopg")
        url = parsed.render_as_string(hide_password=False)
    kwargs: dict = {"echo": echo}
    if pool_size is not None and not (parsed.get_backend_name() == "sqlite" and parsed.database in (None, "", ":memory:")):
        kwargs.update(pool_size=int(pool_size), max_overflow=4, pool_timeout=60)
    if parsed.get_backend_name() == "sqlite":
        kwargs["connect_args"] = {"check_same_thread": False, "timeout": 10}
    else:
        kwargs["pool_pre_ping"] = True
    engine = create_engine(url, **kwargs)
    if parsed.get_backend_name() == "sqlite":
        event.listen(engine, "connect", _sqlite_pragmas)
    return Database(engine=engine, sessionmaker=sessionmaker(engine, expire_on_commit=False))
