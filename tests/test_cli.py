"""The command line: a real trial, its JSON line, and bad input as one line with exit code 2."""

from __future__ import annotations

import json

import pytest

from peg_search.cli import main


def test_the_papers_fig8_trial_succeeds(tmp_path, capsys):
    code = main(["trial", "--dr", "6.6", "--theta", "-137", "--out", str(tmp_path / "fig8"), "--json"])
    assert code == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("method", "dr_mm", "theta_deg", "success", "outcome", "search_time_s", "search_length_cm",
                "cycle_time_s", "direction_error_deg"):  # fmt: skip
        assert key in payload
    assert payload["success"] and payload["method"] == "tilt"
    assert payload["direction_error_deg"] < 3.0
    assert (tmp_path / "fig8" / "log.npz").is_file() and (tmp_path / "fig8" / "trial.json").is_file()


def test_human_summary_names_the_outcome(tmp_path, capsys):
    assert main(["trial", "--dr", "0.2", "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    assert "aligned" in out and "success" in out and "T_s" in out


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--dr", "abc"], "--dr"),
        (["--dr", "nan"], "--dr"),
        (["--dr", "inf"], "--dr"),
        (["--dr", "-1"], "--dr"),
        (["--dr", "20.5"], "--dr"),
        (["--theta", "nan"], "--theta"),
        (["--clearance", "0"], "--clearance"),
        (["--clearance", "-1"], "--clearance"),
        (["--method", "zigzag"], "tilt"),
        (["--peg-radius", "0"], "--peg-radius"),
        (["--bogus"], "--bogus"),
        (["--method", "spiral", "--spiral-pitch", "1.0"], "--spiral-pitch"),
        (["--method", "spiral", "--spiral-speed", "0"], "--spiral-speed"),
        (["--method", "spiral", "--spiral-mode", "wobbly"], "angular"),
        (["--method", "lissajous", "--lissajous-speed", "-2"], "--lissajous-speed"),
        (["--q-noise", "-1e-4"], "--q-noise"),
        (["--tau-noise", "nan"], "--tau-noise"),
        (["--theta", "400"], "--theta"),
        (["--seed", "-1"], "--seed"),
        (["--peg-radius", "1000"], "--peg-radius"),
        (["--retries", "-1"], "--retries"),
        (["--out", "/proc/no-such-folder/trial"], "--out"),
        (["--video", "/proc/no-such-folder/trial.mp4"], "--video"),
        (["--video", "trial.avi"], "--video"),
        (["--video-speed", "0"], "--video-speed"),
        (["--geometry", "wobbly"], "exact"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(args, needle, capsys):
    assert main(["trial", *args]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("error: ") and needle in lines[0]
    assert "Traceback" not in captured.err + captured.out


def test_bench_prints_its_figures_as_json(capsys):
    """The benchmark runs and reports its figures (their values are measured, not asserted)."""
    assert main(["bench", "--steps", "100", "--repeats", "1", "--profile", "--no-throughput", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("bare_step_us", "control_step_us", "ratio", "rtf", "contacts_control", "contacts_bare"):
        assert figures[key] > 0
    assert figures["contacts_control"] == figures["contacts_bare"]  # the same trajectory
    parts = ("loop_without_law", "law_alone", "pinocchio", "kernel", "fsm_tick")
    for part in parts:
        assert figures[f"profile_{part}_us"] > 0
    assert figures["profile_pinocchio_us"] < figures["profile_law_alone_us"]  # a part of it


def test_bench_times_under_a_preset_and_its_flags_override_it(monkeypatch):
    """``bench --preset realistic`` times the preset's conditions and noise; a flag given wins."""
    import peg_search.experiment.bench as bench_module

    seen = []
    monkeypatch.setattr(bench_module, "run_benchmark", lambda **kw: seen.append(kw) or {"ratio": 1.0})
    monkeypatch.setattr("peg_search.cli.app.print_benchmark", lambda *a: None, raising=False)
    assert main(["bench", "--preset", "realistic", "--no-throughput", "--json"]) == 0
    assert main(["bench", "--preset", "realistic", "--tau-ext", "ideal", "--no-throughput", "--json"]) == 0
    assert main(["bench", "--no-throughput", "--json"]) == 0
    realistic, overridden, ideal = seen
    assert realistic["conditions"].sensing.tau_ext_source == "observer"
    assert realistic["conditions"].world.joint_friction > 0 and realistic["noise"].tau_ext_std > 0
    assert overridden["conditions"].sensing.tau_ext_source == "ideal"
    assert overridden["conditions"].world.joint_friction == realistic["conditions"].world.joint_friction
    assert ideal["conditions"].ideal and ideal["noise"].tau_ext_std == 0


def test_bench_refuses_an_unknown_preset(capsys):
    assert main(["bench", "--preset", "lab", "--no-throughput"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--preset" in err[0] and "realistic" in err[0]


def test_throughput_runs_real_sweeps_for_each_method_and_worker_count():
    """Trials per minute from real sweeps (short trials here: a 3 s time limit)."""
    from peg_search.experiment.bench import run_throughput

    figures = run_throughput(trials=2, worker_counts=(1, 2), time_limit=3.0)
    for method in ("tilt", "spiral"):
        assert figures[f"{method}_trials_per_min_1w"] > 0 and figures[f"{method}_trials_per_min_2w"] > 0
        ratio = figures[f"{method}_trials_per_min_2w"] / figures[f"{method}_trials_per_min_1w"]
        assert figures[f"{method}_scaling_2w"] == ratio


def test_bad_output_paths_are_refused_before_any_trial_runs(monkeypatch, tmp_path, capsys):
    import peg_search.experiment.trial as trial_module

    def no_trial(*args, **kwargs):
        raise AssertionError("a trial ran before its flags were checked")

    monkeypatch.setattr(trial_module, "run_trial", no_trial)
    monkeypatch.setattr(trial_module.TrialRunner, "__init__", no_trial)
    for args in (["--out", "/proc/no-such-folder/x"], ["--video", "/proc/no-such-folder/x.mp4"],
                 ["--out", str(tmp_path / "ok"), "--video", str(tmp_path / "x.avi")]):  # fmt: skip
        assert main(["trial", *args]) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--methods", "tilt,tilt"], "--methods"),
        (["--methods", "tilt,nosuch"], "--methods"),
        (["--methods", ","], "--methods"),
        (["--radii", "0"], "--radii"),
        (["--dr-max", "30"], "--dr-max"),
        (["--dr-min", "10", "--dr-max", "8"], "--dr-max"),
        (["--workers", "0"], "--workers"),
        (["--methods", "spiral", "--spiral-pitch", "2"], "--spiral-pitch"),
    ],
)
def test_bad_sweep_input_is_one_line_and_exit_code_2(args, needle, tmp_path, capsys):
    assert main(["sweep", *args, "--out", str(tmp_path / "s")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], lines
    assert not (tmp_path / "s").exists()  # refused before the store was made


def test_a_preset_sets_the_sensor_noise_and_a_flag_overrides_it(tmp_path):
    """--preset realistic brings its noise with it on the command line, not only from Python."""
    args = ["trial", "--preset", "realistic", "--time-limit", "1", "--json"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    noise = json.loads((tmp_path / "a" / "trial.json").read_text())["config"]["noise"]
    assert noise == {"q_std": 2e-05, "dq_std": 0.0, "tau_ext_std": 0.2}
    assert main([*args, "--tau-noise", "0.05", "--out", str(tmp_path / "b")]) == 0
    noise = json.loads((tmp_path / "b" / "trial.json").read_text())["config"]["noise"]
    assert noise["tau_ext_std"] == 0.05 and noise["q_std"] == 2e-05


def _contents(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_trial_out_refuses_a_folder_it_did_not_write_before_any_trial_runs(monkeypatch, tmp_path, capsys):
    import peg_search.experiment.trial as trial_module
    from peg_search.experiment.storage import ResultsStore

    def no_trial(*args, **kwargs):
        raise AssertionError("a trial ran before its --out was checked")

    monkeypatch.setattr(trial_module, "run_trial", no_trial)
    monkeypatch.setattr(trial_module.TrialRunner, "__init__", no_trial)
    sweep, study, mine = tmp_path / "sweep", tmp_path / "study", tmp_path / "mine"
    ResultsStore(sweep).close()
    (sweep / "table1.md").write_text("Table I")
    study.mkdir()
    (study / "study.json").write_text("{}")
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    for folder, needle in ((sweep, "a sweep's store"), (study, "study.json"), (mine, "notes.txt")):
        before = _contents(folder)
        assert main(["trial", "--out", str(folder)]) == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and str(folder) in lines[0] and needle in lines[0] and "--out" in lines[0]
        assert _contents(folder) == before  # the sweep, the study and the file intact


def test_a_rerun_keeps_its_pictures_and_other_parameters_get_their_own_folder(monkeypatch, tmp_path, capsys):
    monkeypatch.chdir(tmp_path)
    args = ["trial", "--time-limit", "1", "--json"]
    assert main(args) == 0
    (folder,) = (tmp_path / "runs").iterdir()
    (folder / "figures").mkdir()
    (folder / "figures" / "trial_top_view.png").write_bytes(b"figure")
    (folder / "trial.mp4").write_bytes(b"video")
    assert main(args) == 0  # the same trial into its own folder again
    assert (folder / "figures" / "trial_top_view.png").read_bytes() == b"figure"
    assert (folder / "trial.mp4").read_bytes() == b"video" and (folder / "trial.json").is_file()
    assert main([*args, "--clearance", "0.8"]) == 0  # another configuration: another default folder
    assert len(list((tmp_path / "runs").iterdir())) == 2
    capsys.readouterr()
    assert main([*args, "--time-limit", "2", "--out", str(folder)]) == 2
    assert "other parameters (differing: time_limit)" in capsys.readouterr().err
    assert json.loads((folder / "trial.json").read_text())["config"]["time_limit"] == 1.0
