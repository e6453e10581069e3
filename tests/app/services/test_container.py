"""app.services.container: the one place that answers a computing request (stored, now, or a job)."""

import pytest

from app.services.parameters import resolve_parameters


@pytest.fixture
def services(client):
    return client.app.state.services


def _task(speeds):
    return resolve_parameters(None, "ttw_ct29", {"steer_damping_Nms_per_rad": 7.5}).task(
        "root-locus", {"speeds_kmh": speeds})


class _Session:
    closed = False

    def close(self):
        self.closed = True


def test_fresh_then_stored(services):
    task = _task([30.0, 60.0])
    session = _Session()
    fresh = services.execute(session, task, size=2)
    assert fresh.result is not None and fresh.result.cached is False and fresh.body is None and fresh.job is None
    assert session.closed   # no connection held while computing
    stored = services.execute(None, task, size=2)
    assert stored.result is None and stored.job is None and '"cached":true' in stored.body
    assert services.peek(task).body == stored.body


def test_above_the_size_rule_or_asked_a_job_after_the_precheck(services):
    checked = []
    big = services.execute(None, _task([31.0]), size=services.settings.sync_speeds_limit + 1,
                           precheck=lambda: checked.append(1), cost_s=0.01)
    assert big.job is not None and big.job.kind == "root-locus" and checked == [1]
    asked = services.execute(None, _task([32.0]), background=True, size=1, cost_s=0.01)
    assert asked.job is not None and asked.job.id != big.job.id


def test_a_precheck_that_fails_submits_nothing(services):
    from app.services.errors import InvalidRequest

    def refuse():
        raise InvalidRequest.at(["body", "speeds_kmh", 0], "no")
    with pytest.raises(InvalidRequest):
        services.execute(None, _task([33.0]), background=True, precheck=refuse)
    with services.db.session() as session:
        _, total = services.jobs.list(session)
    assert total == 0
