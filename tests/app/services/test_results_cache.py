import math

import pytest
from hypothesis import given, settings, strategies as st

from app.services.results import RESULT_FORMAT, ResultStore, Task, canonical_json, with_cached_flag


def test_canonical_json_is_order_independent_and_refuses_nan():
    assert canonical_json({"b": 1, "a": [1.5, {"d": 2, "c": 3}]}) == '{"a":[1.5,{"c":3,"d":2}],"b":1}'
    with pytest.raises(ValueError):
        canonical_json({"x": math.nan})


@settings(max_examples=50, deadline=None)
@given(st.dictionaries(st.text(max_size=5), st.floats(allow_nan=False, allow_infinity=False), max_size=6))
def test_task_key_ignores_key_order(params):
    reordered = dict(reversed(list(params.items())))
    a = Task("root-locus", "m", params, {"speeds_kmh": [1.0]})
    b = Task("root-locus", "m", reordered, {"speeds_kmh": [1.0]})
    assert a.key("1") == b.key("1")


def test_task_key_depends_on_every_part():
    base = Task("root-locus", "m", {"p": 1.0}, {"speeds_kmh": [1.0]})
    keys = {base.key("1"), base.key("2"),
            Task("decay-rate", "m", {"p": 1.0}, {"speeds_kmh": [1.0]}).key("1"),
            Task("root-locus", "n", {"p": 1.0}, {"speeds_kmh": [1.0]}).key("1"),
            Task("root-locus", "m", {"p": 1.0000000001}, {"speeds_kmh": [1.0]}).key("1"),
            Task("root-locus", "m", {"p": 1.0}, {"speeds_kmh": [1.0, 2.0]}).key("1")}
    assert len(keys) == 6
    assert RESULT_FORMAT >= 1


def test_task_record_roundtrip():
    t = Task("steer-impulse", "m", {"a": {"b": 1}}, {"x": None})
    assert Task.from_record(t.to_record()) == t


def test_cached_flag_splice():
    import json

    assert json.loads(with_cached_flag('{"a":1}', True)) == {"cached": True, "a": 1}
    assert json.loads(with_cached_flag('{"a":1}', False)) == {"cached": False, "a": 1}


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


def test_key_is_the_sha256_of_the_canonical_payload():
    import hashlib

    t = Task("root-locus", "m", {"b": 1, "a": [1.5, {"z": None}]}, {"speeds_kmh": [1.0, 2.5]})
    payload = {"format": RESULT_FORMAT, "version": "1.2", "kind": t.kind, "model": t.model,
               "parameters": t.parameters, "inputs": t.inputs}
    assert t.key("1.2") == hashlib.sha256(canonical_json(payload).encode()).hexdigest()
    with_canon = Task(t.kind, t.model, t.parameters, t.inputs, canonical_json(t.parameters))
    assert with_canon.key("1.2") == t.key("1.2")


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
