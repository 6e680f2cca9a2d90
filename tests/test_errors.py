"""Every error is about what the user did: one line, exit code 2, naming the user's own flag.

No trial runs here: a command that passes its checks stops where the trial or the sweep would start.
"""

from __future__ import annotations

import os

import pytest

import peg_search.experiment.study as study_module
import peg_search.experiment.sweep as sweep_module
import peg_search.experiment.trial as trial_module
from peg_search.cli import main
from peg_search.cli.flags import FLAGS, strategy_flags, study_config, sweep_config, trial_config
from peg_search.errors import InvalidParameterError
from peg_search.experiment.sweep import MAX_WORKERS
from peg_search.validation import bound_of


class Ran(BaseException):
    """Raised where the work would start: the command passed every check."""


@pytest.fixture
def started(monkeypatch):
    """The configs that reached the work, which never runs."""
    seen = []

    def stop(config, *args, **kwargs):
        seen.append(config)
        raise Ran

    monkeypatch.setattr(trial_module, "run_trial", stop)
    monkeypatch.setattr(sweep_module, "run_sweep", stop)
    monkeypatch.setattr(study_module, "run_sweep", stop)
    return seen


def _refused(args, capsys, *needles):
    """Run ``args``: exit 2 and one stderr line holding every needle and no ``None``; the line."""
    assert main(args) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("error: ") and "None" not in lines[0] and "internal" not in lines[0], lines[0]
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def test_the_default_pitch_is_fitted_to_a_smaller_clearance_and_a_given_one_refused(
    started, tmp_path, capsys
):
    """--clearance 0.5 with the spiral's default 0.8 mm pitch runs it at 0.4 mm (as a study level does)."""
    with pytest.raises(Ran):
        main(["trial", "--method", "spiral", "--clearance", "0.5", "--out", str(tmp_path / "t")])
    assert started[-1].strategy.pitch == pytest.approx(0.0004)
    assert trial_config(method="spiral").strategy.pitch == 0.0008  # at 1 mm the default stays
    assert sweep_config(methods="spiral", clearance_mm=0.5).strategies["spiral"].pitch == pytest.approx(
        0.0004
    )
    line = _refused(["trial", "--method", "spiral", "--clearance", "0.5", "--spiral-pitch", "0.6"], capsys,
                    "--spiral-pitch=0.6", "(0, 0.5) [mm]")  # fmt: skip
    assert "below the clearance" in line


def test_a_preset_the_robot_cannot_take_names_the_preset(started, tmp_path, capsys):
    _refused(["trial", "--robot", "panda", "--preset", "realistic"], capsys,
             "--preset='realistic'", "--joint-friction must be 0", "robot 'panda'", "sets it to 0.1")  # fmt: skip
    with pytest.raises(Ran):  # the way out the message gives
        main(["trial", "--robot", "panda", "--preset", "realistic", "--joint-friction", "0", "--out",
              str(tmp_path / "t")])  # fmt: skip
    assert started[-1].conditions.world.joint_friction == 0.0
    assert started[-1].conditions.sensing.tau_ext_source == "observer"  # the rest of the preset kept


def test_a_study_level_that_another_flag_does_not_fit_is_named(started, tmp_path, capsys):
    out = tmp_path / "study"
    _refused(["study", "robot", "--levels", "iiwa14,panda", "--preset", "realistic", "--out", str(out)], capsys,
             "--levels='iiwa14,panda'", "at robot=panda", "--preset realistic's --joint-friction 0.1",
             "--joint-friction must be 0")  # fmt: skip
    _refused(["study", "preset", "--levels", "ideal,realistic", "--robot", "panda", "--out", str(out)], capsys,
             "at preset=realistic", "the level's --joint-friction 0.1")  # fmt: skip
    _refused(["study", "robot", "--levels", "iiwa14,nosuch", "--out", str(out)], capsys,
             "--levels='iiwa14,nosuch'", "iiwa14, panda")  # fmt: skip
    assert not out.exists() and not started


def test_output_folders_are_checked_before_any_work(started, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("mine")
    _refused(["trial", "--out", "."], capsys, "notes.txt", "--out")
    (tmp_path / "a-file").write_text("mine")
    for command in (["sweep"], ["study", "clearance", "--levels", "1"]):
        _refused([*command, "--out", "a-file"], capsys, "--out='a-file'", "not the file a-file")
        _refused([*command, "--out", "a-file/below"], capsys, "--out='a-file/below'")
    (tmp_path / "s" / "x").mkdir(parents=True)
    (tmp_path / "s" / "study.json").write_text("{}")
    _refused(["sweep", "--out", "s"], capsys, "--out='s'", "holds a study: study.json")
    (tmp_path / "w").mkdir()
    (tmp_path / "w" / "results.sqlite").write_bytes(b"")
    _refused(["study", "clearance", "--levels", "1", "--out", "w"], capsys, "holds a sweep: results.sqlite")
    assert (tmp_path / "notes.txt").read_text() == "mine" and not started


def test_hole_yaw_on_a_round_peg_is_refused(started, tmp_path, capsys):
    """A round hole turned about its axis is the same hole: --hole-yaw would do nothing."""
    _refused(["trial", "--hole-yaw", "10"], capsys, "--hole-yaw=10.0", "--peg-shape square or rect")
    _refused(["sweep", "--hole-yaw", "10", "--out", str(tmp_path / "s")], capsys, "--hole-yaw")
    _refused(["study", "hole-yaw", "--levels", "0,5", "--out", str(tmp_path / "y")], capsys,
             "--levels='0,5'", "--peg-shape square or rect")  # fmt: skip
    assert trial_config(method="spiral", peg_shape_name="square",
                        condition_options={"--hole-yaw": 10.0}).conditions.world.hole_yaw > 0  # fmt: skip
    assert trial_config(condition_options={"--hole-yaw": 0.0}).conditions.ideal  # the default is no change
    mixed = study_config("peg-shape", "round,square", methods="spiral", condition_options={"--hole-yaw": 5.0})
    assert mixed.labels == ("round", "square")  # the yaw turns the square level's hole
    assert not started


def test_flags_that_would_do_nothing_are_refused(started, tmp_path, capsys):
    _refused(["trial", "--hole-tilt-dir", "30"], capsys, "--hole-tilt-dir=30.0", "--hole-tilt > 0")
    assert trial_config(condition_options={"--hole-tilt-dir": 30.0, "--preset": "realistic"})  # tilted there
    _refused(["trial", "--spiral-pitch", "0.5"], capsys, "--spiral-pitch=0.5", "only with --method spiral")
    _refused(["sweep", "--methods", "tilt", "--belief-force", "30", "--out", str(tmp_path / "s")], capsys,
             "--belief-force=30.0", "belief among --methods")  # fmt: skip
    _refused(["sweep", "--backend", "ray", "--workers", "2", "--out", str(tmp_path / "s")], capsys,
             "--workers=2", "only with --backend local")  # fmt: skip
    _refused(
        ["sweep", "--address", "auto", "--out", str(tmp_path / "s")],
        capsys,
        "--address='auto'",
        "--backend ray",
    )
    assert not (tmp_path / "s").exists() and not started


def test_workers_beyond_four_per_core_are_refused(started, tmp_path, capsys):
    cores = os.cpu_count() or 1
    assert 4 * cores == MAX_WORKERS
    _refused(["sweep", "--workers", str(4 * cores + 1), "--out", str(tmp_path / "s")], capsys,
             f"--workers={4 * cores + 1}", f"[1, {4 * cores}]", f"4 per core of this machine's {cores}")  # fmt: skip
    assert sweep_config(workers=4 * cores).workers == 4 * cores


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (
            ["--method", "spiral", "--spiral-speed", "5"],
            ("--spiral-speed=5.0", "(0, 4.87805] [rad/s]", "100 mm/s"),
        ),
        (["--method", "spiral", "--spiral-mode", "linear", "--spiral-speed", "101"], ("(0, 100] [mm/s]",)),
        (["--method", "lissajous", "--lissajous-speed", "101"], ("--lissajous-speed", "(0, 100] [mm/s]")),
        (["--method", "belief", "--belief-move-speed", "101"], ("--belief-move-speed", "(0, 100] [mm/s]")),
        (["--method", "belief", "--belief-force", "201"], ("--belief-force", "200] [N]")),
        (["--method", "belief", "--belief-ramp", "11"], ("--belief-ramp", "10] [s]")),
        (["--method", "belief", "--belief-hold", "11"], ("--belief-hold", "10] [s]")),
        (["--method", "belief", "--belief-max-probes", "1001"], ("--belief-max-probes", "[1, 1000]")),
        (["--time-limit", "3601"], ("--time-limit", "(0, 3600] [s]")),
        (["--seed", str(2**32)], ("--seed", f"[0, {2**32 - 1}]")),
        (["--retries", "101"], ("--retries", "[0, 100]")),
        (["--q-noise", "0.02"], ("--q-noise", "[0, 0.01] [rad]")),
        (["--dq-noise", "2"], ("--dq-noise", "[0, 1] [rad/s]")),
        (["--tau-noise", "11"], ("--tau-noise", "[0, 10] [N m]")),
        (["--tau-bias", "11"], ("--tau-bias", "[0, 10] [N m]")),
        (["--friction", "3"], ("--friction", "[0, 2]")),
    ],
)
def test_numeric_flags_have_upper_bounds(args, needles, started, capsys):
    _refused(["trial", *args], capsys, *needles)
    assert not started


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--radii", "1001"], "[1, 1000]"),
        (["--angles", "3601"], "[1, 3600]"),
        (["--grid", "random", "--n", "1000001"], "[1, 1000000]"),
        (["--grid", "random", "--n", "4", "--grid-seed", str(2**32)], f"[0, {2**32 - 1}]"),
    ],
)
def test_sweep_grids_have_upper_bounds(args, needle, started, tmp_path, capsys):
    _refused(["sweep", *args, "--out", str(tmp_path / "s")], capsys, args[-2], needle)
    assert not started


#: Numeric flags without an upper bound of their own, and what bounds them instead.
UNBOUNDED_ABOVE = {
    "--dr": "the peg and the hole must overlap (TrialConfig)",
    "--dr-min": "the overlap of the peg and the hole (SweepConfig)",
    "--dr-max": "the overlap of the peg and the hole (SweepConfig)",
    "--spiral-pitch": "below the clearance (SpiralConfig.validate_for)",
    "--spiral-speed": "the path speed at the spiral's end (SpiralConfig)",
    "--video-every": "any N renders at least the first trial",
    "--contact-solimp": "each entry within MuJoCo's own constraints (WorldConditions); width and power as it takes them",
}


def test_every_numeric_flag_has_an_upper_bound():
    """A new numeric flag must say how large it may be, or why something else bounds it."""
    unbounded = []
    for flag in (*FLAGS, *strategy_flags()):
        bound = bound_of(flag.owner, flag.field)
        if bound is None or bound.choices is not None or flag.owner.__module__.startswith("raster_strategy"):
            continue  # names, and the example plugin's own options (examples/raster_strategy)
        if bound.high is None and flag.flag not in UNBOUNDED_ABOVE:
            unbounded.append(flag.flag)
    assert not unbounded
    with pytest.raises(InvalidParameterError, match=r"4\.87805"):
        trial_config(method="spiral", strategy_options={"--spiral-speed": 4.9})
