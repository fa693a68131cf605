"""``railhunt ride`` (validation/ride_cli.py): options, errors, the sweep's store and resume, failures
and exit codes, and the speed at which a criterion fails.

The sweep's plumbing is tested on the cone car with its runs replaced by synthetic responses of
known answers (tests/test_ride_assessment.py's): the guiding-force r.m.s. is V / 50 m/s times its
limit, so the normal method fails from 50 m/s on and the interpolated limit crossing is 50 m/s
exactly; the run at 70 m/s fails as a flange climb and is counted in the exit code.
"""

from __future__ import annotations

import copy
import json

import pytest
from test_ride_assessment import _response
from test_study import write_toml
from vehicle_cases import CONE_CAR

import validation.ride_cli as rc
from validation.cli import main


@pytest.fixture()
def cone_car_file(tmp_path):
    p = tmp_path / "cone_car.toml"
    write_toml(p, copy.deepcopy(CONE_CAR))
    return p


def test_speed_options_take_m_s_and_km_h():
    assert rc.speed_value("55.5") == 55.5
    assert rc.speed_value("200km/h") == pytest.approx(200 / 3.6)
    assert rc.speed_value("200 kmh") == pytest.approx(200 / 3.6)
    import argparse

    with pytest.raises(argparse.ArgumentTypeError, match="km/h"):
        rc.speed_value("fast")
    with pytest.raises(argparse.ArgumentTypeError, match="> 0"):
        rc.speed_value("-3")


@pytest.mark.parametrize("argv, message", [
    (["--track", "german_medium", "--speed", "50"], "neither a spectrum"),
    (["--track", "german_high"], "at least one speed"),
    (["--track", "german_high", "--speed", "50", "--length", "-5"], "--length"),
    (["--track", "german_high", "--speed", "50", "--band", "3", "200", "--length", "100"], "shorter than the longest"),
    (["--track", "german_high", "--speed", "50", "--f0", "1"], "--f0"),
])
def test_bad_options_are_named_and_exit_2(cone_car_file, capsys, argv, message):
    assert main(["ride", str(cone_car_file), *argv]) == 2
    assert message in capsys.readouterr().err


def test_a_measured_file_refuses_seed_and_a_suspended_wheelset_is_refused(tmp_path, cone_car_file, capsys):
    f = tmp_path / "track.csv"
    f.write_text("distance_m,alignment_mm\n" + "\n".join(f"{0.25 * k},{0.0}" for k in range(400)) + "\n")
    assert main(["ride", str(cone_car_file), "--track", str(f), "--seed", "3", "--speed", "40"]) == 2
    assert "--seed: applies to a spectrum" in capsys.readouterr().err
    assert main(["ride", str(cone_car_file), "--track", str(f), "--length", "500", "--speed", "40"]) == 2
    assert "beyond the measured irregularities" in capsys.readouterr().err
    assert main(["ride", "suspended_wheelset_exact", "--track", "german_low", "--speed", "40"]) == 2
    assert "runs bogies and cars" in capsys.readouterr().err


def _fake_runs(monkeypatch, calls):
    def run(self, V, progress=None):
        calls.append(V)
        if V > 65.0:
            raise rc._Failed(rc.RunFailure("flange_climb", V, 3.2, "w1 left its contact table on its flange"))
        return _response(self.case.vehicle, F_scale=V / 50.0, a_scale=0.5, T=12.0)[0]  # 2 blocks, >= 480 m

    monkeypatch.setattr(rc.RideRunner, "run", run)


def test_sweep_store_resume_failures_and_exit_code(cone_car_file, tmp_path, monkeypatch, capsys):
    calls = []
    _fake_runs(monkeypatch, calls)
    out = tmp_path / "rep"
    argv = ["ride", str(cone_car_file), "--track", "german_high", "--length", "600", "--speed", "40",
            "--speeds", "60", "70", "--report", str(out), "--no-critical-speeds", "--json"]
    assert main(argv) == 1  # the flange climb at 70 m/s
    doc = json.loads(capsys.readouterr().out)
    assert calls == [40.0, 60.0, 70.0] and doc["n_failed"] == 1
    failed = doc["speeds"][2]["failure"]
    assert failed["kind"] == "flange_climb" and failed["time"] == 3.2
    assert doc["speeds"][0]["assessment"]["verdicts"]["stability_normal"] == "pass"
    assert doc["speeds"][1]["assessment"]["verdicts"]["stability_normal"] == "fail"
    # V / 50 times the limit: the crossing between the passing 40 and the failing 60 m/s is 50 m/s
    assert doc["criteria"]["stability_normal"]["first_failing_m_s"] == 60.0
    assert doc["criteria"]["stability_normal"]["limit_crossing_m_s"] == pytest.approx(50.0, rel=2e-2)
    assert doc["unverified"] and doc["track"]["source"].startswith("german_high")
    for name in ("comfort", "criteria", "psd", "sliding"):
        assert (out / f"cone_car_ride_native_{name}.png").exists(), name
    # the same sweep again on the report's store (--store: without the plots): every speed from
    # the store, no run
    calls.clear()
    store = out / "cone_car_ride_native_store.json"
    again = [*argv[:argv.index("--report")], "--store", str(store)]
    assert main(again) == 1
    text = capsys.readouterr()
    assert calls == [] and text.err.count("[stored]") == 3
    assert "flange climb at V = 70.000 m/s" in text.out
    # another seed is another track: runs again
    one = again[:again.index("--speed")] + ["--speed", "40"] + again[again.index("--store"):]
    assert main([*one, "--seed", "5"]) == 0 and calls == [40.0]


def test_a_flange_climb_fails_the_stability_criteria_and_a_numerical_failure_nothing():
    def failed(V, kind):
        return rc.SpeedResult(V, None, rc.RunFailure(kind, V, None, "x"), False, 0.0, 0.0)

    assert rc.failing_speed([failed(50.0, "numerical")], "stability_normal") == (None, None)
    assert rc.failing_speed([failed(50.0, "flange_climb")], "stability_normal") == (50.0, None)
    assert rc.failing_speed([failed(50.0, "flange_climb")], "comfort_N_MV") == (None, None)
