"""Native against Exudyn ride figures (validation/ride_comparison.py, docs/ride_quality.md "Native
against Exudyn").

- The comparison's logic on synthetic responses: floor accelerations 2 % larger in one of them
  give N_MV 2 % larger (N_MV is linear in the accelerations) and pass the 3 % tolerance, 5 %
  larger fail it; mismatched speeds or floor points are refused.
"""

from __future__ import annotations

import copy

import pytest
from test_ride_assessment import FakeResponse, _response
from vehicle_cases import CONE_CAR

from railcore.case_file import case_from_mapping
from validation.ride import RideSettings, assess_run
from validation.ride_comparison import NMV_RTOL, compare_assessments


@pytest.fixture(scope="module")
def vehicle():
    return case_from_mapping(copy.deepcopy(CONE_CAR), "cone car").vehicle


def _scaled(resp, k):
    return FakeResponse(resp.t, {n: (k * v if n.startswith("floor.") else v) for n, v in resp._series.items()},
                        resp.floor)


def test_comparison_judges_n_mv_at_3_percent(vehicle):
    resp = _response(vehicle)[0]
    base = assess_run(resp, 50.0, vehicle, RideSettings(t_skip=2.0))
    for k, ok in ((1.02, True), (1.05, False)):
        c = compare_assessments(base, assess_run(_scaled(resp, k), 50.0, vehicle, RideSettings(t_skip=2.0)))
        assert c.worst_nmv == pytest.approx(k - 1.0, rel=1e-6)
        assert c.passed is ok and c.rtol == NMV_RTOL
        d = c.to_json()
        assert d["passed"] is ok and any(q["name"] == "N_MV mid" for q in d["quantities"])
        # the stability figures are reported, not judged: equal here
        assert all(abs(q.relative) < 1e-12 for q in c.quantities if q.name.startswith("EN 14363"))
    with pytest.raises(ValueError, match="speeds"):
        compare_assessments(base, assess_run(resp, 51.0, vehicle, RideSettings(t_skip=2.0)))
