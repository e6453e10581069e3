"""app.services.studies: a shipped study loads as a new vehicle, under a free name."""

import pytest

from app.schemas.validation import StudyLoadRequest
from app.services.errors import Conflict, NotFound
from app.services.studies import list_studies, load_study


def test_each_load_is_a_new_vehicle_with_the_first_free_name(client):
    db = client.app.state.services.db
    names = []
    for _ in range(3):
        with db.session() as session:
            out = load_study(session, "control", StudyLoadRequest())
        names.append(out.vehicle_name)
        assert len(out.log_ids) == next(s.n_logs for s in list_studies() if s.name == "control")
    assert names == ["study control", "study control (2)", "study control (3)"]
    with db.session() as session, pytest.raises(Conflict, match="vehicle_name"):
        load_study(session, "control", StudyLoadRequest(vehicle_name="study control (2)"))
    with db.session() as session, pytest.raises(NotFound):
        load_study(session, "no_such_study", StudyLoadRequest())
