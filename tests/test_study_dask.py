"""railhunt study on Dask: a real ``dask scheduler`` and ``dask worker`` processes on localhost, a
worker killed mid-batch, a killed and an interrupted client, then the dataset checked row by row
against a plain loop over the same samples; the refused changed study file; failures as rows and
exit code 1; the report's numbers against a direct recomputation.

Base case: the textbook suspended wheelset (about 0.1 s a critical speed), tiny designs.
"""

import json
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from validation.cli import main
from validation.study.engine import RUN_COLUMNS, StudyFolder, run_plain
from validation.study.spec import read_study

pytestmark = [pytest.mark.filterwarnings("ignore::DeprecationWarning"),
              pytest.mark.filterwarnings("ignore:Port .* is already in use")]

STUDY = '''
[study]
name = "ws"
case = "suspended_wheelset_textbook"
design = "lhs"
samples = {n}
seed = 11
batch_size = {batch}

[parameters]
"wheelset.gamma" = {{ range = ["-30%", "+10%"] }}
"primary.k_x_p" = {{ distribution = "truncnorm", range = ["-20%", "+20%"], mean = "+0%", sd = "10%" }}
'''


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def dask_cli(*args) -> list[str]:
    return [sys.executable, "-m", "distributed.cli.dask_" + args[0], *args[1:]]


def start_worker(address: str, name: str) -> subprocess.Popen:
    # no nanny: the process is the worker, so that killing it kills the worker mid-batch
    return subprocess.Popen(dask_cli("worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                     "--name", name), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def wait_for_workers(address: str, n: int, timeout: float = 60.0) -> None:
    from distributed import Client

    with Client(address, timeout="30s") as c:
        c.wait_for_workers(n, timeout=timeout)


@pytest.fixture
def scheduler():
    """tcp address of a `dask scheduler` process; the worker processes in a list (tests add and kill)."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    proc = subprocess.Popen(dask_cli("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers = [start_worker(address, "wA"), start_worker(address, "wB")]
    try:
        wait_for_workers(address, 2)
        yield address, workers
    finally:
        for p in [*workers, proc]:
            if p.poll() is None:
                p.kill()
                p.wait(10)


def client(study, folder, address, *extra) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "validation.cli", "study", str(study), "--scheduler", address,
                             "--folder", str(folder), *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def n_parts(folder) -> int:
    return len(StudyFolder(folder).part_files())


def wait_parts(folder, n: int, proc, timeout: float = 90.0) -> None:
    t0 = time.monotonic()
    while n_parts(folder) < n:
        assert proc.poll() is None, f"client ended early: {proc.communicate()}"
        assert time.monotonic() - t0 < timeout, "no progress"
        time.sleep(0.05)


def assert_rows_equal_reference(frame, reference):
    """One row per design sample, and each row equal to the plain loop's (results bit for bit:
    the same code on the same inputs in one thread)."""
    assert frame["sample"].tolist() == list(range(len(reference)))
    cols = [c for c in reference.columns if c not in RUN_COLUMNS]
    for c in cols:
        a, b = frame[c].tolist(), reference[c].tolist()
        if c.startswith("crossing_"):
            a, b = [list(x) for x in a], [list(x) for x in b]
        assert len(a) == len(b) and all(map(_same, a, b)) or (
            c in ("mode_class", "error") and all(x is None or x != x for x in a + b)), c


def _missing(x) -> bool:
    return x is None or (isinstance(x, float) and x != x)


def _same(x, y) -> bool:
    """Equal values, missing equal to missing (None or NaN, as Parquet and pandas give a column
    that is not computed, e.g. the nonlinear columns of a linear study)."""
    if _missing(x) or _missing(y):
        return _missing(x) and _missing(y)
    if hasattr(x, "__len__") and hasattr(y, "__len__") and not isinstance(x, str):
        return len(x) == len(y) and all(map(_same, list(x), list(y)))
    return x == y


def test_study_on_dask_killed_worker_killed_and_interrupted_client_resume_refusal(scheduler, tmp_path, capsys):
    """One cluster for the whole story (a module fixture would be started once per xdist process)."""
    address, workers = scheduler
    path = tmp_path / "ws.toml"
    # 20 batches of 2: enough left after each interruption that it lands mid-study however fast
    # a batch runs (with 5 a quick client finished its last batches before the Ctrl-C arrived)
    n, batch = 40, 2
    n_batches = n // batch
    path.write_text(STUDY.format(n=n, batch=batch))
    study = read_study(path)
    folder = tmp_path / "ws.study"

    # 1. a worker killed mid-batch (both are busy from the first batch on): the scheduler runs its
    # batch again on the other worker
    run = client(path, folder, address)
    wait_parts(folder, 1, run)
    workers[0].kill()
    workers[0].wait(10)
    # 2. the client killed (SIGKILL: no chance to clean up or release its lock) while batches run
    wait_parts(folder, 2, run)
    run.kill()
    run.wait(10)
    killed_at = n_parts(folder)
    frame = StudyFolder(folder).read_results(study.paths)
    assert 2 <= killed_at < n_batches and frame.attrs["duplicates"] == 0
    assert len(frame) == batch * killed_at  # whole batches only
    # 3. the client interrupted by Ctrl-C (the one worker left): exit 130, what is kept said
    run = client(path, folder, address)
    wait_parts(folder, killed_at + 1, run)
    run.send_signal(signal.SIGINT)
    out, err = run.communicate(timeout=60)
    assert run.returncode == 130, err
    assert "interrupted" in err and "kept in" in err and "run the same command to resume" in err
    assert n_parts(folder) < n_batches, "nothing left to resume: the test would not test resuming"
    # 4. the same command, here on the default LocalCluster (the folder does not care where its
    # batches ran): only what is missing, to the end
    capsys.readouterr()
    assert main(["study", str(path), "--workers", "1", "--folder", str(folder)]) == 0
    out = capsys.readouterr().out
    assert f"{n} of {n} samples" in out
    frame = StudyFolder(folder).read_results(study.paths)
    assert frame.attrs["duplicates"] == 0 and len(frame) == n
    assert frame["run"].nunique() >= 3  # three runs contributed rows
    assert_rows_equal_reference(frame, run_plain(study))
    np.testing.assert_array_equal(frame[study.paths].to_numpy(), StudyFolder(folder).design()[study.paths].to_numpy())
    assert not list(folder.rglob(".tmp-*")) and not (folder / "lock").exists()
    # 5. once more: nothing to run, nothing changed
    assert main(["study", str(path), "--scheduler", address, "--folder", str(folder)]) == 0
    assert "0 run now" in capsys.readouterr().out
    assert StudyFolder(folder).read_results(study.paths).equals(frame)
    meta = json.loads((folder / "study.json").read_text())
    assert meta["digest"] == study.digest and meta["provenance"]["railhunt"] and len(meta["runs"]) == 3
    assert (folder / "study.toml").read_text() == path.read_text()
    # 6. a changed study file is refused for the folder; with --new it starts again. Its normal
    # distribution is wide enough to leave the case's range: those samples are failed rows, named,
    # and the exit code is 1
    path.write_text(STUDY.format(n=4, batch=2).replace(
        '"wheelset.gamma" = { range = ["-30%", "+10%"] }',
        '"wheelset.gamma" = { distribution = "normal", mean = 0.05, sd = 0.2 }'))
    assert main(["study", str(path), "--scheduler", address, "--folder", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "holds the results of a different study" in err and "--new" in err and "Traceback" not in err
    assert main(["study", str(path), "--scheduler", address, "--folder", str(folder), "--new"]) == 1
    err = capsys.readouterr().err
    frame = StudyFolder(folder).read_results(read_study(path).paths)
    assert len(frame) == 4 and frame["run"].tolist() == [1] * 4  # the old results are gone
    failed = frame[frame["status"] == "failed"]
    assert len(failed) >= 1 and "samples failed" in err
    for _, row in failed.iterrows():  # each says which key and what the case allows
        assert "wheelset.gamma" in row["error"] and "0 < value < 0.5" in row["error"]
        assert not 0 < row["wheelset.gamma"] < 0.5
    assert (frame["status"] != "failed").sum() == 4 - len(failed)


REPORT_STUDY = '''
[study]
name = "{name}"
case = "suspended_wheelset_textbook"
design = "{design}"
{size}
seed = 4
design_speed = 92.0

[parameters]
"wheelset.gamma" = {{ range = ["-30%", "+10%"] }}
"primary.k_x_p" = {{ range = ["-20%", "+20%"] }}
'''


def test_reports_against_direct_recomputation(tmp_path):
    """Sobol (distribution, probability, indices), OAT (tornado) and Morris reports of the rows of
    the plain loop; their numbers against critical speeds computed here, outside the study."""
    from railcore.case_file import load_case, with_parameters
    from validation.api import native_critical_speed
    from validation.study.designs import sobol_indices
    from validation.study.report import write_report

    base = load_case("suspended_wheelset_textbook")

    def v_cr(changes):
        return native_critical_speed(with_parameters(base, changes)).critical_speed.speed

    path = tmp_path / "sob.toml"
    path.write_text(REPORT_STUDY.format(name="sob", design="sobol", size="samples = 2"))
    study = read_study(path)
    frame = run_plain(study)
    report = tmp_path / "r_sob"
    summary = write_report(study, frame, report)
    assert json.loads((report / "summary.json").read_text()) == summary
    for f in ("sob_sobol.png", "sob_vcr_vs_parameters.png", "sob_vcr_distribution.png"):
        assert f in summary["figures"] and (report / f).stat().st_size > 10_000
    assert (report / "SUMMARY.md").read_text().startswith("# Study sob")
    assert summary["base"]["V_cr_m_s"] == v_cr({})
    v = frame["V_cr_m_s"].to_numpy()
    lowest = summary["lowest"]
    assert lowest["sample"] == int(np.argmin(v)) and lowest["V_cr_m_s"] == v_cr(lowest["parameters"])
    p = summary["probability_below_design_speed"]  # over Saltelli's A and B rows only
    ab = v[[0, 3, 4, 7]]
    assert p["n"] == 4 and p["below"] == int((ab < 92.0).sum()) and p["p"] == p["below"] / 4
    np.testing.assert_array_equal(summary["sobol"]["ST"], sobol_indices(study, v)["ST"])

    oat = tmp_path / "oat.toml"
    oat.write_text(REPORT_STUDY.format(name="oat", design="oat", size="levels = 2"))
    study = read_study(oat)
    s = write_report(study, run_plain(study), tmp_path / "r_oat")
    assert "oat_tornado.png" in s["figures"]
    e, p = s["oat"][0], study.parameters[0]  # a range end recomputed here
    assert e["V_high_end"] == v_cr({p.path: p.upper})
    assert s["components"][0] == {"component": "wheelset", "drop_m_s": s["base"]["V_cr_m_s"] - e["V_high_end"],
                                  "by": "wheelset.gamma"}  # +10 % conicity lowers V_cr most
    morris = tmp_path / "m.toml"
    morris.write_text(REPORT_STUDY.format(name="m", design="morris", size="samples = 2\nlevels = 4"))
    s = write_report(read_study(morris), run_plain(read_study(morris)), tmp_path / "r_m")
    assert "m_morris.png" in s["figures"] and len(s["morris"]["mu_star"]) == 2
