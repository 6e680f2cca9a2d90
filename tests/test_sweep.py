"""The sweep: parallel, resumable after kill -9, failures recorded, Table I from what was stored."""

from __future__ import annotations

import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from faults import CrashOn, DivergeOn

from peg_search.cli import main
from peg_search.experiment.backends import local as local_backend
from peg_search.experiment.backends import ray as ray_backend
from peg_search.experiment.metrics import compute_metrics
from peg_search.experiment.report import table_i, wilson_interval
from peg_search.experiment.storage import ResultsStore
from peg_search.experiment.sweep import SweepConfig, run_sweep

SMALL = ["--methods", "tilt", "--radii", "2", "--angles", "3", "--workers", "2"]


def _count(directory: Path) -> int:
    path = directory / "results.sqlite"
    if not path.exists():
        return 0
    try:
        with sqlite3.connect(path, timeout=1) as db:
            return db.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def test_a_killed_sweep_resumes_with_every_trial_exactly_once(tmp_path, capsys):
    out = tmp_path / "sweep"
    command = [
        sys.executable,
        "-c",
        "from peg_search.cli import run; run()",
        "sweep",
        *SMALL,
        "--out",
        str(out),
    ]
    process = subprocess.Popen(
        command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    deadline = time.time() + 120
    while _count(out) < 2 and time.time() < deadline and process.poll() is None:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)  # the sweep and its workers, mid-run
    process.wait()
    killed_at = _count(out)
    assert 1 <= killed_at < 6
    assert main(["sweep", *SMALL, "--out", str(out)]) == 0
    assert "resuming" in capsys.readouterr().out
    store = ResultsStore(out, create=False)
    rows = store.rows()
    assert sorted((r["i_r"], r["i_theta"]) for r in rows) == [(i, j) for i in range(2) for j in range(3)]
    assert all(r["success"] for r in rows), [r["reason"] for r in rows]
    # report figures are the metrics recomputed from the saved logs
    for row in rows:
        folder = Path(row["log_dir"])
        meta = json.loads((folder / "trial.json").read_text())["result"]
        with np.load(folder / "log.npz") as log:
            e_hat = None if meta["e_estimate_mm"] is None else np.array(meta["e_estimate_mm"]) * 1e-3
            m = compute_metrics(
                log["t"], log["position_peg_in_world"], [tuple(x) for x in meta["timeline"]],
                meta["sim_time_s"], np.array(meta["e_true_mm"]) * 1e-3, e_hat,
            )  # fmt: skip
        assert m.search_time_s == pytest.approx(row["search_time_s"], abs=1e-9)
        assert m.search_length_cm == pytest.approx(row["search_length_cm"], abs=1e-9)
        assert m.cycle_time_s == pytest.approx(row["cycle_time_s"], abs=1e-9)
        assert m.direction_error_deg == pytest.approx(row["direction_error_deg"], abs=1e-9)
    assert not list(out.glob("logs/*/*.partial"))
    summary = table_i(store)[0]
    assert summary["n"] == 6 and summary["successes"] == 6
    assert summary["search_time_s_mean"] == pytest.approx(np.mean([r["search_time_s"] for r in rows]))
    # a rerun runs nothing
    assert main(["report", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert payload["methods"][0]["method"] == "tilt" and payload["methods"][0]["n"] == 6
    for key in (
        "successes",
        "search_time_s_mean",
        "search_time_s_std",
        "search_length_cm_mean",
        "cycle_time_s_mean",
    ):
        assert key in payload["methods"][0]
    assert (out / "table1.md").read_text().count("tilt") == 2
    assert (out / "table1.csv").is_file()


def test_a_diverging_trial_is_recorded_and_the_sweep_goes_on(tmp_path, monkeypatch):
    monkeypatch.setattr(local_backend, "run_task", DivergeOn(("tilt", 0, 1)))
    config = SweepConfig(methods=("tilt",), radii=1, angles=3, workers=2, logs=False)
    rows = {(r["i_r"], r["i_theta"]): r for r in run_sweep(config, tmp_path / "s").rows()}
    assert len(rows) == 3
    assert rows[(0, 1)]["outcome"] == "diverged" and "mjWARN_BADCTRL" in rows[(0, 1)]["reason"]
    assert rows[(0, 0)]["success"] and rows[(0, 2)]["success"]


def test_other_parameters_into_the_same_folder_are_refused(tmp_path, capsys):
    out = tmp_path / "s"
    assert (
        main(["sweep", "--methods", "tilt", "--radii", "1", "--angles", "1", "--out", str(out), "--no-logs"])
        == 0
    )
    capsys.readouterr()
    code = main(["sweep", "--methods", "tilt", "--radii", "1", "--angles", "1", "--time-limit", "60",
                 "--out", str(out), "--no-logs"])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "other parameters" in err[0] and "time_limit" in err[0]


def test_wilson_interval():
    lo, hi = wilson_interval(596, 600)
    assert lo == pytest.approx(0.98299, abs=1e-4) and hi == pytest.approx(0.99740, abs=1e-4)
    assert wilson_interval(0, 10)[0] == 0.0


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["sweep", "--workers", "0"], "--workers"),
        (["sweep", "--radii", "-3"], "--radii"),
        (["sweep", "--angles", "0"], "--angles"),
        (["sweep", "--methods", "tilt,zigzag"], "zigzag"),
        (["sweep", "--dr-min", "9", "--dr-max", "7"], "--dr-max"),
        (["report", "/nonexistent/folder"], "no sweep results"),
    ],
)
def test_bad_sweep_input(args, needle, capsys, tmp_path):
    assert main([*args, "--out", str(tmp_path / "x")] if args[0] == "sweep" else args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


def test_report_on_an_unreadable_folder(tmp_path, capsys):
    folder = tmp_path / "locked"
    folder.mkdir()
    (folder / "results.sqlite").write_text("not a database")
    assert main(["report", str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")


def test_a_worker_that_dies_is_replaced_and_its_trial_recorded(tmp_path, monkeypatch):
    monkeypatch.setattr(local_backend, "run_task", CrashOn(("tilt", 0, 0)))
    config = SweepConfig(methods=("tilt",), radii=1, angles=2, workers=2, logs=False)
    rows = {(r["i_r"], r["i_theta"]): r for r in run_sweep(config, tmp_path / "s").rows()}
    assert len(rows) == 2
    assert rows[(0, 0)]["outcome"] == "error" and "died twice" in rows[(0, 0)]["reason"]
    assert rows[(0, 1)]["success"]


def _ray_sweep(out: Path, angles: int) -> list[str]:
    return [
        "sweep",
        "--backend",
        "ray",
        "--methods",
        "tilt",
        "--radii",
        "1",
        "--angles",
        str(angles),
        "--out",
        str(out),
    ]


def test_ray_backend_runs_resumes_and_reports(tmp_path, capsys, monkeypatch):
    """A local Ray instance (2 CPUs here) runs a 1 x 2 sweep; a trial whose worker dies on every
    try is retried by Ray, then stored as failed with Ray's reason; a rerun runs nothing."""
    pytest.importorskip("ray")
    cloudpickle = pytest.importorskip("ray.cloudpickle")
    import faults

    cloudpickle.register_pickle_by_value(faults)  # the Ray workers cannot import the tests
    monkeypatch.setattr(ray_backend, "_run_remote", faults.remote_crash_on(("tilt", 0, 0)))
    out = tmp_path / "ray"
    args = _ray_sweep(out, angles=2)
    assert main(args) == 0
    capsys.readouterr()
    assert main(["report", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert payload["methods"][0]["n"] == 2 and payload["methods"][0]["successes"] == 1
    rows = {(r["i_r"], r["i_theta"]): r for r in ResultsStore(out, create=False).rows()}
    assert rows[(0, 0)]["outcome"] == "error" and "lost on Ray after 2 retries" in rows[(0, 0)]["reason"]
    assert rows[(0, 1)]["success"]
    assert Path(rows[(0, 1)]["log_dir"]).joinpath("log.npz").is_file()  # written by the driver
    assert main(args) == 0
    assert "0 to run" in capsys.readouterr().out
    assert len(ResultsStore(out, create=False).rows()) == 2


def test_ray_backend_without_ray_says_how_to_install(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    args = _ray_sweep(tmp_path, angles=1)
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install" in err[0] and "[ray]" in err[0]


def test_strategy_options_reach_the_sweeps_trials_and_its_parameters(tmp_path, capsys):
    out = tmp_path / "equal"
    base = [
        "sweep",
        "--methods",
        "tilt,spiral",
        "--radii",
        "1",
        "--angles",
        "1",
        "--out",
        str(out),
        "--no-logs",
    ]
    assert main([*base, "--geometry", "equal", "--spiral-pitch", "0.6", "--time-limit", "20"]) == 0
    params = ResultsStore(out, create=False).params()
    assert params["strategies"]["tilt"]["geometry"] == "equal"
    assert params["strategies"]["spiral"]["pitch"] == pytest.approx(0.0006)
    tilt = next(r for r in ResultsStore(out, create=False).rows() if r["method"] == "tilt")
    estimate = math.hypot(tilt["e_estimate_x_mm"], tilt["e_estimate_y_mm"])
    assert estimate < tilt["dr_mm"] - 0.8  # the paper's equal-radius formula falls short at 6.67 mm
    capsys.readouterr()
    assert main([*base, "--geometry", "exact", "--spiral-pitch", "0.6", "--time-limit", "20"]) == 2
    assert "strategies" in capsys.readouterr().err
