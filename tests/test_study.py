"""Studies: one resumable sweep per level of a condition, their table and figure."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from peg_search.cli import main
from peg_search.cli.flags import study_config
from peg_search.experiment.backends import Backend
from peg_search.experiment.storage import DATABASE, TrialRow
from peg_search.experiment.study import STUDY_FILE, level_sweep, run_study, study_table

#: A tiny study: 2 levels x tilt x 1 radius x 3 angles, short trials.
SMALL = ["--levels", "0.6,1.0", "--methods", "tilt", "--radii", "1", "--angles", "3", "--time-limit", "20",
         "--no-logs", "--workers", "2"]  # fmt: skip


def _count(directory):
    total = 0
    for path in directory.glob("*/results.sqlite"):
        try:
            with sqlite3.connect(path, timeout=1) as db:
                total += db.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
        except sqlite3.OperationalError:
            pass
    return total


def test_a_killed_study_resumes_with_every_trial_exactly_once(tmp_path, capsys):
    out = tmp_path / "study"
    command = [sys.executable, "-c", "from peg_search.cli import run; run()", "study", "clearance", *SMALL,
               "--out", str(out)]  # fmt: skip
    process = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.time() + 120
    while _count(out) < 2 and time.time() < deadline and process.poll() is None:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)  # the study and its workers, mid-run
    process.wait()
    assert 1 <= _count(out) < 6
    assert main(["study", "clearance", *SMALL, "--out", str(out)]) == 0
    assert "resuming" in capsys.readouterr().out
    table = study_table(out)
    assert [level["label"] for level in table["levels"]] == ["0.6", "1.0"]
    for level in table["levels"]:
        (tilt,) = level["methods"]
        assert tilt["n"] == 3 and tilt["successes"] == 3  # every trial once, none twice
    with sqlite3.connect(out / "clearance=0.6" / "results.sqlite") as db:
        params = json.loads(db.execute("SELECT value FROM meta WHERE key = 'params'").fetchone()[0])
    assert params["scene"]["clearance"] == pytest.approx(0.0006)


def test_report_and_plot_of_a_study(tmp_path, capsys):
    out = tmp_path / "study"
    assert main(["study", "tau-noise", "--levels", "0,0.05", "--methods", "tilt", "--radii", "1", "--angles",
                 "2", "--time-limit", "20", "--no-logs", "--out", str(out)]) == 0  # fmt: skip
    capsys.readouterr()
    assert main(["report", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert payload["axis"] == "tau-noise" and payload["unit"] == "N m"
    assert [(level["label"], level["number"], level["value"]) for level in payload["levels"]] == [
        ("0", 0.0, 0.0),
        ("0.05", 0.05, 0.05),
    ]
    for level in payload["levels"]:
        summary = level["methods"][0]
        assert summary["method"] == "tilt" and summary["n"] == 2
        low, high = summary["success_rate_ci95"]
        assert low <= summary["success_rate"] <= high
    assert (out / "study.md").is_file() and (out / "study.csv").is_file()
    assert main(["plot", str(out)]) == 0
    assert (out / "figures" / "study.png").stat().st_size > 10_000


def test_each_level_is_the_same_experiment_at_another_value():
    base = {"methods": "tilt,spiral", "radii": 2, "angles": 3}
    study = study_config("clearance", "0.2,1.0", **base)
    tight, paper = (level_sweep(study, level) for level in study.levels)
    assert tight.scene.clearance == pytest.approx(0.0002) and paper.scene.clearance == pytest.approx(0.001)
    assert tight.strategies["spiral"].pitch == pytest.approx(0.8 * 0.0002)  # kept below the clearance
    assert paper.strategies["spiral"].pitch == pytest.approx(0.0008)  # the default, unchanged
    assert tight.strategies["tilt"] == paper.strategies["tilt"]
    pegs = study_config("peg-radius", "5,10", **base)
    small, default = (level_sweep(pegs, level) for level in pegs.levels)
    assert small.dr_max == pytest.approx(default.dr_max / 2) and small.dr_min == pytest.approx(
        default.dr_min / 2
    )
    noise = study_config("q-noise", "1e-5", **base)
    assert level_sweep(noise, noise.levels[0]).noise.q_std == pytest.approx(1e-5)


def test_named_levels_presets_and_choices():
    base = {"methods": "tilt", "radii": 1, "angles": 2}
    presets = study_config("preset", "ideal,realistic", **base)
    ideal, realistic = (level_sweep(presets, level) for level in presets.levels)
    assert ideal.conditions.ideal and ideal.noise == presets.sweep.noise
    assert not realistic.conditions.ideal and realistic.noise.tau_ext_std > 0.0
    # an explicit flag still applies on top of each preset
    override = study_config("preset", "realistic", **base, tau_noise=0.05)
    assert level_sweep(override, override.levels[0]).noise.tau_ext_std == pytest.approx(0.05)
    sources = study_config("tau-ext", "ideal,observer", **base)
    assert [level_sweep(sources, v).conditions.sensing.tau_ext_source for v in sources.levels] == [
        "ideal",
        "observer",
    ]
    friction = study_config("joint-friction", "0,0.3", **base)
    assert [level_sweep(friction, v).conditions.world.joint_friction for v in friction.levels] == [0.0, 0.3]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["sideways", "--levels", "1"], "AXIS"),
        (["clearance", "--levels", "a,b"], "--levels"),
        (["clearance", "--levels", ""], "--levels"),
        (["clearance", "--levels", "-1,0.5"], "--levels"),
        (["clearance", "--levels", "0.5,0.5"], "--levels"),
        (["clearance", "--levels", "0.5,0.50"], "(0.5 and 0.50 are the same level)"),
        (["clearance", "--levels", "1e-3,0.001"], "(1e-3 and 0.001 are the same level)"),
        (["sensor-delay", "--levels", "1,01"], "(1 and 01 are the same level)"),
        (["clearance", "--levels", "0.5,"], "none of them empty"),
        (["clearance", "--levels", "0.5,,1"], "none of them empty"),
        (["preset", "--levels", "ideal,"], "none of them empty"),
        (["preset", "--levels", "ideal,ideal"], "--levels"),
        (["latency-tuning", "--levels", "on,on"], "--levels"),
        (["robot", "--levels", "iiwa14,panda,iiwa14"], "--levels"),
        (["tau-noise", "--levels", "nan"], "--levels"),
        (["retries", "--levels", "0.5"], "--levels"),
        (["clearance", "--levels", "0.5", "--methods", "tilt,tilt"], "--methods"),
        (["preset", "--levels", "ideal,nope"], "--levels"),
        (["tau-ext", "--levels", "ideal,wrong"], "--levels"),
        (["hole-tilt", "--levels", "0,45"], "--levels"),
        (["joint-friction", "--levels", "-1"], "--levels"),
        (["sensor-delay", "--levels", "-2"], "--levels"),
        (["latency-tuning", "--levels", "on,1"], "--levels"),
    ],
)
def test_bad_study_input_is_one_line_and_exit_code_2(args, needle, tmp_path, capsys):
    assert main(["study", *args, "--out", str(tmp_path / "s")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], lines
    assert not (tmp_path / "s").exists()


class _Nothing(Backend):
    """Runs no trial: the study's folders and stores are made, the rows come from the test."""

    def run(self, tasks, store_output):
        pass


def _fake_study(out):
    """A study of clearance 0.6 and 1.0 mm made through the study's own code, two stored rows a level."""
    study = study_config("clearance", "0.6,1.0", methods="tilt", radii=1, angles=2, workers=1)
    for _, store in run_study(study, out, backend=_Nothing()):
        for i_theta in range(2):
            store.add(TrialRow(method="tilt", i_r=0, i_theta=i_theta, dr_mm=7.0, theta_deg=0.0, outcome="success",
                               reason="inserted", success=True, search_time_s=5.0, search_length_cm=1.0,
                               cycle_time_s=9.0, direction_error_deg=0.5, params_hash="h"))  # fmt: skip
        store.close()
    return out


@pytest.mark.parametrize(
    ("damage", "reason"), [("deleted", "no results.sqlite"), ("garbled", "results.sqlite unreadable")]
)
def test_a_level_without_results_fails_the_report_unless_allowed_then_is_marked(
    tmp_path, capsys, damage, reason
):
    out = _fake_study(tmp_path / "study")
    level = out / "clearance=0.6"
    if damage == "deleted":
        shutil.rmtree(level)
    else:
        (level / DATABASE).write_bytes(b"not a database" * 100)
    assert main(["report", str(out)]) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and f"clearance=0.6 ({reason})" in lines[0] and "--allow-missing" in lines[0], (
        lines
    )
    assert not (out / "study.md").exists() and not (out / "study.csv").exists()  # nothing written
    assert main(["report", str(out), "--allow-missing", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert [(v["label"], v["missing"], [s["n"] for s in v["methods"]]) for v in payload["levels"]] == [
        ("0.6", reason, []),
        ("1.0", None, [2]),
    ]
    assert f"| 0.6 | missing: {reason} |" in (out / "study.md").read_text()
    rows = list(csv.DictReader((out / "study.csv").open()))
    assert [(r["clearance"], r["method"], r["n"], r["missing"]) for r in rows] == [
        ("0.6", "", "", reason),
        ("1.0", "tilt", "2", ""),
    ]


def test_a_damaged_study_file_or_a_misplaced_flag_is_one_line_and_exit_code_2(tmp_path, capsys):
    out = _fake_study(tmp_path / "study")
    (out / STUDY_FILE).write_text("{not json")
    for args, needle in (([str(out)], f"{out / STUDY_FILE} is unreadable (JSONDecodeError"),
                         ([str(out / "clearance=0.6"), "--allow-missing"], "--allow-missing")):  # fmt: skip
        assert main(["report", *args]) == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], lines


def test_a_level_stored_under_another_spelling_is_refused_not_run_twice(tmp_path, capsys):
    out = _fake_study(tmp_path / "study")
    args = ["study", "clearance", "--levels", "0.60", "--methods", "tilt", "--radii", "1", "--angles", "2"]
    assert main([*args, "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "as clearance=0.6" in lines[0] and "--levels" in lines[0], lines
    assert not (out / "clearance=0.60").exists()
    assert json.loads((out / STUDY_FILE).read_text())["labels"] == ["0.6", "1.0"]
