"""Engines of each backend: a plain ``postgresql://`` URL uses psycopg 3 (the declared driver)."""

from sqlalchemy import text

from app.db.session import create_database


def test_a_plain_postgresql_url_uses_psycopg_3():
    db = create_database("postgresql://u:p@db.invalid:5432/ttw")   # no connection is made here
    assert db.engine.url.drivername == "postgresql+psycopg"
    assert db.engine.url.password == "p" and db.engine.url.database == "ttw"
    assert "***" in db.url   # the password is hidden in what is logged
    db.dispose()


def test_the_plain_url_of_a_real_server_connects(postgres_server):
    url = postgres_server.url().replace("postgresql+psycopg://", "postgresql://")
    db = create_database(url)
    with db.engine.connect() as conn:
        assert conn.execute(text("SELECT 1")).scalar() == 1
    db.dispose()
