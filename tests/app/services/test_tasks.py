"""app.services.tasks: the content key of a task and the size rule of the synchronous answer."""

import hashlib
import math

import pytest
from hypothesis import given, settings, strategies as st

from app.core.config import Settings
from app.services.tasks import RESULT_FORMAT, SYNC_LIMITS, Task, canonical_json, runs_in_background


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


def test_task_key_depends_on_every_part_but_not_on_the_built_model():
    base = Task("root-locus", "m", {"p": 1.0}, {"speeds_kmh": [1.0]})
    keys = {base.key("1"), base.key("2"),
            Task("decay-rate", "m", {"p": 1.0}, {"speeds_kmh": [1.0]}).key("1"),
            Task("root-locus", "n", {"p": 1.0}, {"speeds_kmh": [1.0]}).key("1"),
            Task("root-locus", "m", {"p": 1.0000000001}, {"speeds_kmh": [1.0]}).key("1"),
            Task("root-locus", "m", {"p": 1.0}, {"speeds_kmh": [1.0, 2.0]}).key("1")}
    assert len(keys) == 6
    assert Task("root-locus", "m", {"p": 1.0}, {"speeds_kmh": [1.0]}, built=object()).key("1") == base.key("1")


def test_task_record_roundtrip_leaves_the_built_model_out():
    t = Task("steer-impulse", "m", {"a": {"b": 1}}, {"x": None}, built=object())
    assert Task.from_record(t.to_record()) == t and Task.from_record(t.to_record()).built is None


def test_key_is_the_sha256_of_the_canonical_payload():
    t = Task("root-locus", "m", {"b": 1, "a": [1.5, {"z": None}]}, {"speeds_kmh": [1.0, 2.5]})
    payload = {"format": RESULT_FORMAT, "version": "1.2", "kind": t.kind, "model": t.model,
               "parameters": t.parameters, "inputs": t.inputs}
    assert t.key("1.2") == hashlib.sha256(canonical_json(payload).encode()).hexdigest()
    with_canon = Task(t.kind, t.model, t.parameters, t.inputs, canonical_json(t.parameters))
    assert with_canon.key("1.2") == t.key("1.2")


def test_the_size_rule_decides_sync_or_job_in_one_place(tmp_path):
    s = Settings(data_dir=tmp_path, sync_speeds_limit=10, sync_simulation_samples=100)
    assert not runs_in_background(s, "root-locus", 10, False)
    assert runs_in_background(s, "root-locus", 11, False)
    assert runs_in_background(s, "root-locus", 1, True)            # ?background=true
    assert not runs_in_background(s, "mode-shapes", 10**9, False)  # always answered at once
    assert runs_in_background(s, "diagnosis", 0, False)            # always a job
    assert runs_in_background(s, "steer-impulse", 101, False) and not runs_in_background(s, "steer-impulse", 100, False)
    for kind, setting in SYNC_LIMITS.items():
        assert setting in (None, "always") or hasattr(s, setting), kind
