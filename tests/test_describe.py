"""Output names its conditions: one line from the stored parameters, on every figure and table.

The stores here are fakes made through the storage API (no trial runs), except one short trial
for the trial figures.
"""

from __future__ import annotations

import io
import json

import matplotlib.pyplot as plt
import numpy as np
import pytest
from rich.console import Console

import peg_search.cli.app as app
import peg_search.experiment.study as study_module
from peg_search.cli import main
from peg_search.cli.flags import study_config, sweep_config, trial_config
from peg_search.experiment.describe import conditions_line
from peg_search.experiment.report import format_mean_std, markdown, method_summary, table_i
from peg_search.experiment.storage import ResultsStore, TrialRow, load_trial, save_trial
from peg_search.experiment.study import study_table
from peg_search.experiment.trial import TrialConfig, run_trial
from peg_search.viz.console import print_study, print_table_i, print_trial
from peg_search.viz.plotting import (
    figure_study,
    figure_sweep_distributions,
    figure_sweep_polar,
    figure_table_i,
    figure_timeline,
    figure_top_view,
    method_offsets,
)


def _stored(params):
    """Parameters as a store or trial.json gives them back (JSON values)."""
    return json.loads(json.dumps(params))


@pytest.mark.parametrize(
    ("make", "line"),
    [
        (lambda: trial_config().to_dict(), "iiwa14, round peg r = 10 mm, preset ideal"),
        (lambda: trial_config(method="spiral", clearance_mm=0.5).to_dict(),
         "iiwa14, round peg r = 10 mm, preset ideal; clearance 0.5 mm, spiral pitch 0.4 mm"),
        (lambda: trial_config(robot="panda", condition_options={"--preset": "realistic", "--joint-friction": 0}).to_dict(),
         "panda, round peg r = 10 mm, preset realistic; joint friction 0x"),
        (lambda: trial_config(method="belief", peg_shape_name="square", peg_size="20", tau_noise=0.5,
                              condition_options={"--hole-yaw": 1.0, "--sensor-delay": 1, "--latency-tuning": "off"}).to_dict(),
         "iiwa14, square peg 20 mm, preset ideal; hole yaw 1 deg, sensor delay 1 ms, latency tuning off, tau noise 0.5 N m"),
        (lambda: sweep_config(methods="spiral", peg_shape_name="rect", peg_size="20x30",
                              condition_options={"--preset": "realistic"}).experiment(),
         "iiwa14, rect peg 20 x 30 mm, preset realistic"),
        (lambda: sweep_config(methods="tilt", time_limit_s=40, condition_options={"--friction": 0.8,
                              "--contact-solimp": "mujoco-default", "--model-error": 5}).experiment(),
         "iiwa14, round peg r = 10 mm, preset ideal; friction 0.8, solimp mujoco-default, model error 5 %, time limit 40 s"),
        (lambda: trial_config(method="spiral", strategy_options={"--spiral-mode": "linear", "--spiral-speed": 20}).to_dict(),
         "iiwa14, round peg r = 10 mm, preset ideal; spiral speed 20 mm/s, spiral mode linear"),
        (lambda: trial_config(method="belief", peg_shape_name="square", peg_size="20",
                              strategy_options={"--belief-yaw-std": 3}).to_dict(),
         "iiwa14, square peg 20 mm, preset ideal; belief yaw std 3 deg"),
    ],
)  # fmt: skip
def test_the_conditions_line_says_robot_peg_preset_and_what_departs(make, line):
    assert conditions_line(_stored(make())) == line


def test_a_studys_line_leaves_out_its_axis_and_keeps_what_every_level_shares():
    levels = [sweep_config(methods="spiral", clearance_mm=c, tau_noise=0.2).experiment() for c in (0.3, 1.0)]
    line = conditions_line([_stored(p) for p in levels], vary=[("scene", "clearance")])
    assert (
        line == "iiwa14, round peg r = 10 mm, preset ideal; tau noise 0.2 N m"
    )  # no level's pitch, no clearance
    realistic = sweep_config(methods="tilt", condition_options={"--preset": "realistic"}).experiment()
    assert conditions_line(_stored(realistic), vary=[()]) == "iiwa14, round peg r = 10 mm"  # a preset study
    assert conditions_line([]) == ""


def _rows(method, n, successes):
    return [{"method": method, "success": i < successes, "outcome": "success" if i < successes else "timeout",
             "search_time_s": 100.0 + i, "search_length_cm": 40.0 + i, "cycle_time_s": 104.0 + i,
             "direction_error_deg": None if method == "spiral" else 0.25 + i} for i in range(n)]  # fmt: skip


def _lines(render):
    console = Console(width=80, record=True, file=io.StringIO())
    render(console)
    text = console.export_text()
    assert max(len(line) for line in text.splitlines()) <= 80, text
    return text


def test_terminal_tables_fit_80_columns_with_units_and_conditions():
    summaries = [method_summary(_rows("tilt", 600, 600)), method_summary(_rows("lissajous", 600, 559)),
                 method_summary(_rows("belief", 1, 1))]  # fmt: skip
    conditions = "iiwa14, round peg r = 10 mm, preset realistic; joint friction 0.3x, clearance 0.5 mm, spiral pitch 0.4 mm"
    text = _lines(lambda c: print_table_i(c, summaries, conditions))
    for unit in ("[95% CI]", "T_s", "[s]", "l_s", "[cm]", "T_c", "epsilon", "[deg]"):
        assert unit in text
    assert "paper" in text and "596/600" in text and "lissajous" in text and "559/600" in text
    assert "n=1" in text and "+- 0.00" not in text  # one sample: no spread shown
    assert "conditions: iiwa14" in text and "spiral pitch 0.4" in " ".join(text.split())
    table = {"axis": "contact-solimp", "unit": "", "conditions": "panda, round peg r = 10 mm, preset ideal",
             "levels": [{"label": "mujoco-default", "missing": None, "methods": summaries[:2]},
                        {"label": "stiff", "missing": "no results.sqlite", "methods": []}]}  # fmt: skip
    text = _lines(lambda c: print_study(c, table))
    assert "mujoco-default" in text and "[s]" in text and "[cm]" in text and "[deg]" in text
    assert "contact-solimp=stiff: missing (no results.sqlite)" in text
    assert "conditions: panda, round peg r = 10 mm, preset ideal" in text


def test_one_sample_prints_n_1_not_a_zero_spread():
    one = method_summary(_rows("tilt", 1, 1))
    assert one["search_time_s_n"] == 1 and format_mean_std(100.0, 0.0, n=1) == "100.00 (n=1)"
    assert "(n=1)" in markdown([one]) and "+- 0.00" not in markdown([one])
    assert format_mean_std(1.0, 0.5, n=2) == "1.00 +- 0.50" and format_mean_std(None, None) == "-"


def _fake_store(directory, config):
    """A sweep store of ``config`` holding made-up rows for its every method and displacement."""
    store = ResultsStore(directory)
    digest = config.experiment_hash()
    store.claim(config.experiment(), digest)
    rng = np.random.default_rng(0)
    for method in config.methods:
        for i in range(config.radii):
            for j in range(config.angles):
                ok = bool(rng.random() < 0.8)
                store.add(TrialRow(method=method, i_r=i, i_theta=j, dr_mm=7.0 + i, theta_deg=-180.0 + 90.0 * j,
                                   outcome="success" if ok else "timeout", reason="made up", success=ok,
                                   search_time_s=10.0 + rng.random() if ok else None, search_length_cm=1.3 if ok else None,
                                   cycle_time_s=14.0, direction_error_deg=0.3, params_hash=digest))  # fmt: skip
    return store


def test_sweep_figures_and_report_name_the_sweeps_conditions(tmp_path, capsys, monkeypatch):
    config = sweep_config(methods="tilt,spiral", radii=2, angles=4, workers=1, clearance_mm=0.5,
                          condition_options={"--preset": "realistic"})  # fmt: skip
    store = _fake_store(tmp_path / "sweep", config)
    line = conditions_line(store.params())
    assert line == "iiwa14, round peg r = 10 mm, preset realistic; clearance 0.5 mm, spiral pitch 0.4 mm"
    rows = store.rows()
    for fig in (figure_sweep_polar(rows, line), figure_sweep_distributions(rows, line),
                figure_table_i(table_i(store), line)):  # fmt: skip
        footer = " ".join(" ".join(t.get_text().split()) for t in fig.texts)
        assert f"conditions: {line}" in footer
        plt.close(fig)
    store.close()
    recorded = Console(width=80, record=True, file=io.StringIO())
    monkeypatch.setattr(app, "console", recorded)
    assert main(["report", str(tmp_path / "sweep")]) == 0
    text = recorded.export_text()
    assert "conditions: iiwa14, round peg r = 10 mm, preset realistic" in text
    assert max(len(line) for line in text.splitlines()) <= 80
    assert main(["report", str(tmp_path / "sweep"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["conditions"] == line


def test_a_study_names_what_its_levels_share_and_offsets_its_methods(tmp_path, monkeypatch):
    study = study_config(
        "clearance", "0.3,0.5,1", methods="tilt,spiral", radii=1, angles=4, workers=1, robot="panda"
    )

    def fake_run_sweep(config, directory, **kwargs):
        return _fake_store(directory, config)

    monkeypatch.setattr(study_module, "run_sweep", fake_run_sweep)
    study_module.run_study(study, tmp_path / "study")
    table = study_table(tmp_path / "study")
    assert table["conditions"] == "panda, round peg r = 10 mm, preset ideal"  # no clearance, no pitch
    fig = figure_study(table)
    assert any("conditions: panda" in t.get_text() for t in fig.texts)
    ax = fig.axes[0]
    xs = [
        np.array(x)
        for x in sorted({tuple(np.asarray(line.get_xdata(), dtype=float)) for line in ax.get_lines()})
    ]
    assert len(xs) == 2 and np.all(
        xs[0] < xs[1]
    )  # two methods (their bars, caps), beside each other at each level
    assert np.allclose((xs[0] + xs[1]) / 2, [0.3, 0.5, 1.0])  # about the level
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0.3", "0.5", "1"]
    plt.close(fig)
    offsets = method_offsets([0.3, 0.5, 1.0], 3)
    assert offsets[1] == 0.0 and offsets[2] - offsets[0] <= 0.3 * 0.2 + 1e-12  # within 30 % of the least gap
    assert method_offsets([0], 1).tolist() == [0.0] and method_offsets([2.0], 2)[1] > 0  # one level


def test_a_trials_summary_and_figures_name_its_conditions(tmp_path):
    config = TrialConfig(dr=0.0002, theta=0.0, time_limit=0.3)
    folder = save_trial(run_trial(config), config, tmp_path / "t")
    saved = load_trial(folder)
    line = conditions_line(saved.config)
    assert line == "iiwa14, round peg r = 10 mm, preset ideal; time limit 0.3 s"
    for fig in (figure_top_view(saved), figure_timeline(saved)):
        assert any(" ".join(t.get_text().split()) == f"conditions: {line}" for t in fig.texts)
        plt.close(fig)
    result = run_trial(config)
    text = _lines(lambda c: print_trial(c, result, str(folder)))
    assert f"conditions: {line}" in text
    for header in ("enter [s]", "search time T_s [s]", "search length l_s [cm]", "direction error epsilon [deg]",
                   "true e [mm]"):  # fmt: skip
        assert header in text
    assert f"conditions: {line}" in _lines(lambda c: print_trial(c, result, config=config))
