"""Backends behind one interface: an in-process one through run_sweep, the registry, the worker."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from peg_search.cli import main
from peg_search.errors import UnknownNameError
from peg_search.experiment import worker
from peg_search.experiment.backends import Backend, LocalBackend, RayBackend, make_backend
from peg_search.experiment.storage import ResultsStore, TrialRow, log_folder
from peg_search.experiment.sweep import SweepConfig, grid, run_sweep
from peg_search.experiment.worker import SweepTask, TaskOutput, error_row, run_task

CONFIG = SweepConfig(methods=("tilt", "spiral"), radii=1, angles=2, workers=1)


def _made_up_meta(task: SweepTask) -> bytes:
    """A trial.json that names its task (a real one's shape: the config first)."""
    return json.dumps({"config": {"task": list(task.key)}}).encode()


class InProcess(Backend):
    """Runs nothing: answers each task at once with a made-up row and files, as a worker that
    shares no filesystem would; stops (as on Ctrl-C) after ``stop_after`` outputs."""

    def __init__(self, stop_after: int | None = None) -> None:
        self.stop_after = stop_after
        self.given: list[SweepTask] = []

    def run(self, tasks, store_output):
        for task in tasks:
            if len(self.given) == self.stop_after:
                raise KeyboardInterrupt
            self.given.append(task)
            row = dataclasses.replace(error_row(task, "made up"), outcome="success", success=True)
            files = None
            if task.log_dir is not None:
                row = dataclasses.replace(row, log_dir=task.log_dir)
                files = {"trial.json": _made_up_meta(task), "log.npz": b"npz"}
            store_output(TaskOutput(row, files))


def test_a_backend_gets_what_is_not_stored_and_the_sweep_stores_what_it_hands_back(tmp_path):
    out = tmp_path / "s"
    first = InProcess(stop_after=2)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(CONFIG, out, backend=first)
    assert len(ResultsStore(out, create=False).rows()) == 2
    started, reported = [], []
    second = InProcess()
    store = run_sweep(
        CONFIG, out, on_result=reported.append, on_start=lambda *n: started.append(n), backend=second
    )
    keys = [t.key for t in grid(CONFIG)]
    assert [t.key for t in first.given + second.given] == keys  # each trial once, in the grid's order
    assert started == [(2, 2)]
    assert [r.key for r in reported] == keys[2:]
    assert all(isinstance(r, TrialRow) and r.params_hash == CONFIG.experiment_hash() for r in reported)
    for task in second.given:
        folder = log_folder(out, *task.key)
        assert task.log_dir == str(folder)
        assert (folder / "trial.json").read_bytes() == _made_up_meta(task)  # written by the driver
    assert sorted(store.done()) == sorted(keys)
    assert all(r["success"] == 1 for r in store.rows())


def test_without_logs_no_task_names_a_folder(tmp_path):
    backend = InProcess()
    run_sweep(dataclasses.replace(CONFIG, logs=False), tmp_path, backend=backend)
    assert len(backend.given) == 4 and all(t.log_dir is None for t in backend.given)
    assert not (tmp_path / "logs").exists()
    assert all(r["log_dir"] is None for r in ResultsStore(tmp_path).rows())


def test_backends_by_name():
    assert make_backend("local", workers=3) == LocalBackend(3)
    assert make_backend("ray", workers=3, address="auto") == RayBackend("auto")
    with pytest.raises(UnknownNameError, match=r"unknown --backend 'dask': known are local, ray"):
        make_backend("dask")


def test_an_unknown_backend_is_refused_before_the_folder_is_made(tmp_path, capsys):
    out = tmp_path / "never"
    with pytest.raises(UnknownNameError):
        run_sweep(CONFIG, out, backend="dask")
    assert main(["sweep", "--backend", "dask", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "local, ray" in err[0]
    assert not out.exists()


class _NoRig:
    @staticmethod
    def build(*args):
        return None


def test_the_worker_writes_the_folder_or_returns_it(tmp_path, monkeypatch, fake_result):
    monkeypatch.setattr(worker, "Rig", _NoRig)
    monkeypatch.setattr(worker, "_RIGS", {})
    monkeypatch.setattr(worker, "run_trial", lambda config, rig: fake_result())
    task = next(grid(CONFIG))._replace(log_dir=str(tmp_path / "here"))
    written = run_task(task)
    assert written.files is None and (tmp_path / "here" / "log.npz").is_file()
    assert written.row.log_dir == task.log_dir and written.row.outcome == "success"
    assert (written.row.i_r, written.row.i_theta, written.row.params_hash) == (0, 0, CONFIG.experiment_hash())
    assert written.row.e_estimate_x_mm == -4.7 and written.row.versions is not None
    returned = run_task(task._replace(log_dir=str(tmp_path / "there")), return_files=True)
    assert sorted(returned.files or {}) == ["log.npz", "trial.json"] and not (tmp_path / "there").exists()
    assert returned.row == dataclasses.replace(written.row, log_dir=str(tmp_path / "there"))


def test_a_trial_that_raises_in_the_worker_is_a_row_with_the_reason(monkeypatch):
    def broken(config, rig):
        raise RuntimeError("the model is gone")

    monkeypatch.setattr(worker, "Rig", _NoRig)
    monkeypatch.setattr(worker, "_RIGS", {})
    monkeypatch.setattr(worker, "run_trial", broken)
    task = next(grid(CONFIG))._replace(log_dir="unused")
    output = run_task(task, return_files=True)
    assert output.files is None and output.row.log_dir is None
    assert output.row.outcome == "error" and not output.row.success
    assert output.row.reason.startswith("RuntimeError: the model is gone (at test_backends.py:")
    assert output.row.versions is not None and output.row.search_time_s is None
    assert Path(__file__).name in output.row.reason


def test_the_backends_do_not_import_the_sweep_and_reading_results_needs_no_simulator():
    probe = "import sys, peg_search.experiment.backends; print('peg_search.experiment.sweep' in sys.modules)"
    backends = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert backends.stdout.strip() == "False"  # nothing imports sweep from the backends
    reader = (
        "import sys; import peg_search.experiment.storage, peg_search.experiment.report; "
        "print(sorted(m for m in ('mujoco', 'pinocchio', 'peg_search.experiment.trial') if m in sys.modules))"
    )
    light = subprocess.run([sys.executable, "-c", reader], capture_output=True, text=True, check=True)
    assert light.stdout.strip() == "[]"


def _children(pid: int) -> set[int]:
    """The processes whose parent is ``pid`` (Linux: /proc)."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.add(int(stat.parent.name))
    return found


def _running(pids: set[int]) -> list[int]:
    """Those of ``pids`` that still run (neither gone nor a zombie)."""
    alive = []
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            alive.append(pid)
    return alive


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_end_when_their_sweep_is_killed(tmp_path):
    """A sweep killed outright (SIGKILL: no pool shutdown) leaves no worker running on, orphaned."""
    command = [sys.executable, "-m", "peg_search.cli.app", "sweep", "--methods", "spiral", "--radii", "1",
               "--angles", "4", "--workers", "2", "--no-logs", "--out", str(tmp_path / "sweep")]  # fmt: skip
    sweep = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60.0
        workers: set[int] = set()
        while len(workers) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
            workers = _children(sweep.pid)
        assert len(workers) >= 2, "the sweep's workers never started"
        time.sleep(1.0)  # the workers are running trials
        assert sweep.poll() is None, "the sweep ended before it could be killed: the test proves nothing"
    finally:
        sweep.kill()
        sweep.wait()
    deadline = time.monotonic() + 10.0
    while _running(workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    alive = _running(workers)
    for pid in alive:  # leave none behind, whatever the outcome
        os.kill(pid, signal.SIGKILL)
    assert not alive, f"workers {alive} ran on after their sweep was killed"
