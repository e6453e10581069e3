"""A throwaway PostgreSQL server for the service tests (a real server, not a mock).

``TTW_TEST_POSTGRES=1`` runs the database, service and API tests against PostgreSQL instead of
SQLite: a session fixture starts a server of Debian's ``postgresql`` package in a temporary
directory (``initdb`` refuses root, so as root the server runs as the ``postgres`` user), listening
on a unix socket only (no TCP port), with ``fsync`` off (a throwaway cluster: durability is not
what these tests check). The schema is migrated once into a template database (by Alembic, from
empty), and every test gets its own database copied from it (``CREATE DATABASE ... TEMPLATE``),
as the SQLite tests get their own file. ``TTW_TEST_POSTGRES=0`` (or unset) keeps SQLite.

The binaries are looked up in ``TTW_PG_BINDIR``, then ``/usr/lib/postgresql/<newest>/bin``, then
``PATH``. Tests that need a server whatever the backend (``tests/app/test_postgres_*.py``,
the migration tests) use :func:`postgres_server` directly and are skipped where no binaries exist.
"""

from __future__ import annotations

import itertools
import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import pytest

#: Read once at import: the autouse fixture of conftest.py strips TTW_* from each test's environment.
USE_POSTGRES = os.environ.get("TTW_TEST_POSTGRES", "0").strip().lower() in ("1", "true", "yes")
_PG_BINDIR = os.environ.get("TTW_PG_BINDIR")


def find_bindir() -> Path | None:
    """The directory holding ``initdb`` and ``pg_ctl``, or None."""
    if _PG_BINDIR:
        return Path(_PG_BINDIR) if (Path(_PG_BINDIR) / "initdb").exists() else None
    candidates = sorted(Path("/usr/lib/postgresql").glob("*/bin/initdb"),
                        key=lambda p: int(p.parent.parent.name) if p.parent.parent.name.isdigit() else 0)
    if candidates:
        return candidates[-1].parent
    found = shutil.which("initdb")
    return Path(found).parent if found else None


def _as_server_user(argv: list[str], **kw) -> subprocess.CompletedProcess:
    """Run a server binary as ``postgres`` when we are root (initdb and postgres refuse root)."""
    if os.geteuid() == 0:
        argv = ["runuser", "-u", "postgres", "--", *argv]
    return subprocess.run(argv, check=True, capture_output=True, text=True, **kw)


@dataclass
class PostgresServer:
    """A running throwaway server; :meth:`url` names a database on it (psycopg 3 driver)."""

    root: Path
    port: int
    socket_dir: Path
    bindir: Path
    _counter: Iterator[int] = field(default_factory=lambda: itertools.count())

    def url(self, database: str = "postgres") -> str:
        return f"postgresql+psycopg://postgres@/{database}?host={self.socket_dir}&port={self.port}"

    def admin(self, sql: str) -> None:
        """Run one statement outside a transaction (CREATE/DROP DATABASE need that)."""
        import psycopg

        with psycopg.connect(host=str(self.socket_dir), port=self.port, user="postgres", dbname="postgres",
                             autocommit=True) as conn:
            conn.execute(sql)

    def create_database(self, template: str | None = None) -> str:
        """A new empty (or template-copied) database; returns its name."""
        name = f"t{os.getpid()}_{next(self._counter)}"
        self.admin(f'CREATE DATABASE "{name}"' + (f' TEMPLATE "{template}"' if template else ""))
        return name

    def drop_database(self, name: str) -> None:
        self.admin(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')

    def stop(self) -> None:
        try:
            _as_server_user([str(self.bindir / "pg_ctl"), "-D", str(self.root / "data"), "-m", "immediate",
                             "-w", "stop"], timeout=60)
        finally:
            shutil.rmtree(self.root, ignore_errors=True)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server() -> PostgresServer:
    """initdb + pg_ctl start in a new temporary directory (about 2 s here)."""
    bindir = find_bindir()
    if bindir is None:
        raise RuntimeError("no PostgreSQL binaries (apt-get install postgresql, or set TTW_PG_BINDIR)")
    root = Path(tempfile.mkdtemp(prefix="ttw-pg-"))
    socket_dir = root / "sock"
    socket_dir.mkdir()
    if os.geteuid() == 0:
        shutil.chown(root, "postgres")
        shutil.chown(socket_dir, "postgres")
    try:
        _as_server_user([str(bindir / "initdb"), "-D", str(root / "data"), "-U", "postgres", "-A", "trust",
                         "-E", "UTF8", "--no-sync", "--locale=C.UTF-8"], timeout=120)
        port = _free_port()   # the socket file's name carries the port; nothing listens on TCP
        options = (f"-p {port} -k {socket_dir} -c listen_addresses='' -c fsync=off -c synchronous_commit=off "
                   "-c full_page_writes=off -c max_connections=300 -c shared_buffers=32MB")
        _as_server_user([str(bindir / "pg_ctl"), "-D", str(root / "data"), "-o", options, "-l",
                         str(root / "server.log"), "-w", "-t", "60", "start"], timeout=90)
    except subprocess.CalledProcessError as exc:
        log = (root / "server.log").read_text() if (root / "server.log").exists() else ""
        shutil.rmtree(root, ignore_errors=True)
        raise RuntimeError(f"could not start PostgreSQL: {exc.stderr}\n{log[-2000:]}") from exc
    return PostgresServer(root=root, port=port, socket_dir=socket_dir, bindir=bindir)


@pytest.fixture(scope="session")
def postgres_server() -> Iterator[PostgresServer]:
    """A throwaway server for the session (skips the test where no binaries are installed)."""
    if find_bindir() is None:
        if USE_POSTGRES:
            pytest.fail("TTW_TEST_POSTGRES=1 but no PostgreSQL binaries were found")
        pytest.skip("no PostgreSQL binaries (apt-get install postgresql)")
    server = start_server()
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="session")
def postgres_template(postgres_server: PostgresServer) -> str:
    """A database migrated to head from empty by Alembic, copied for each test."""
    from app.db import migrate
    from app.db.session import create_database

    name = postgres_server.create_database()
    db = create_database(postgres_server.url(name))
    migrate.upgrade(db.engine)
    db.dispose()
    return name


@pytest.fixture
def postgres_database(postgres_server: PostgresServer, postgres_template: str) -> Iterator[str]:
    """The URL of a fresh, migrated database of this test (dropped afterwards)."""
    names: list[str] = []
    name = postgres_server.create_database(template=postgres_template)
    names.append(name)
    yield postgres_server.url(name)
    for n in names:
        postgres_server.drop_database(n)


def wait_until(predicate, timeout_s: float = 30.0, interval_s: float = 0.05) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(interval_s)
    return True


@pytest.fixture
def new_test_database(request: pytest.FixtureRequest) -> Iterator:
    """``new()``: the URL of a fresh migrated PostgreSQL database when ``TTW_TEST_POSTGRES=1``, else
    None (the caller copies the migrated SQLite template). The server starts only when first needed."""
    if not USE_POSTGRES:
        yield lambda: None
        return
    server: PostgresServer = request.getfixturevalue("postgres_server")
    template: str = request.getfixturevalue("postgres_template")
    names: list[str] = []

    def new() -> str:
        names.append(server.create_database(template=template))
        return server.url(names[-1])
    yield new
    for n in names:
        server.drop_database(n)
