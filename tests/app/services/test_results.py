"""app.services.results: the store of answers, and the byte-level fast path of a stored answer."""

from app.services.results import ResultStore


def test_store_and_purge(tmp_path):
    from app.db import migrate
    from app.db.session import create_database

    db = create_database(f"sqlite:///{tmp_path / 'c.sqlite3'}")
    migrate.upgrade(db.engine)
    old = ResultStore(db, version="0.0.1")
    old.store("k1", "root-locus", '{"a":1}')
    old.store("k1", "root-locus", '{"a":1}')  # a concurrent duplicate insert is harmless
    new = ResultStore(db, version="0.0.2", memory_entries=0)
    assert new.lookup("k1") == '{"a":1}'  # found by key (keys embed the version, so this never happens by accident)
    assert new.purge_other_versions() == 1
    assert new.lookup("k1") is None
    db.dispose()


def test_memory_lru_is_bounded_by_entries_and_size(tmp_path):
    from app.db import migrate
    from app.db.session import create_database

    db = create_database(f"sqlite:///{tmp_path / 'c.sqlite3'}")
    migrate.upgrade(db.engine)
    store = ResultStore(db, memory_entries=3, memory_bytes=1600, version="1")
    for i in range(5):
        store.store(f"k{i}", "root-locus", '{"a":"' + "x" * 50 + '"}')
    assert [k for k in ("k0", "k1", "k2", "k3", "k4") if store.peek(k)] == ["k2", "k3", "k4"]
    store.store("big", "root-locus", '{"a":"' + "x" * 200 + '"}')  # > 1/16 of the size bound: table only
    assert store.peek("big") is None and store.lookup("big") is not None
    db.dispose()
