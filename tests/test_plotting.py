"""Figures from saved results, a short video, and the viewer without a display."""

from __future__ import annotations

import math

import imageio.v2 as imageio
import matplotlib.pyplot as plt
import pytest

from peg_search.cli import main
from peg_search.experiment.report import table_i
from peg_search.experiment.storage import ResultsStore, save_trial
from peg_search.experiment.sweep import SweepConfig, run_sweep
from peg_search.experiment.trial import TrialConfig, run_trial
from peg_search.viz.plotting import (
    figure_sweep_distributions,
    figure_sweep_polar,
    figure_table_i,
    figure_timeline,
    figure_top_view,
    figure_trials_compared,
    load_trial,
    plot_folder,
)


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    root = tmp_path_factory.mktemp("saved")
    trials = []
    for name, config in (
        ("tilt", TrialConfig(dr=0.0067, theta=math.radians(-137.3))),
        ("aligned", TrialConfig(dr=0.0002, theta=0.0)),
    ):
        trials.append(save_trial(run_trial(config), config, root / name))
    sweep = root / "sweep"
    run_sweep(SweepConfig(methods=("tilt",), radii=1, angles=3, workers=2), sweep)
    return trials, sweep


def _texts(fig):
    return [ax.get_xlabel() for ax in fig.axes] + [ax.get_ylabel() for ax in fig.axes]


def test_trial_figures(saved):
    (tilt, _), _ = saved
    trial = load_trial(tilt)
    fig = figure_top_view(trial)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x - x_start [mm]" and ax.get_ylabel() == "y - y_start [mm]"
    assert "success" in ax.get_title()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"{P} path", "start", "hole centre"} <= set(labels) and any(
        x.startswith("estimate") for x in labels
    )
    plt.close(fig)
    fig = figure_timeline(trial)
    assert len(fig.axes) == 4
    texts = _texts(fig)
    assert "time [s]" in texts and "|tau_ext| [N m]" in texts and "peg tilt [deg]" in texts
    plt.close(fig)


def test_two_trials_share_the_scale(saved):
    (tilt, aligned), _ = saved
    fig = figure_trials_compared([load_trial(tilt), load_trial(aligned)])
    a, b = fig.axes[:2]
    assert a.get_xlim() == b.get_xlim() and a.get_ylim() == b.get_ylim()
    plt.close(fig)


def test_sweep_figures(saved):
    _, sweep = saved
    store = ResultsStore(sweep, create=False)
    rows = store.rows()
    fig = figure_sweep_polar(rows)
    assert all(ax.name == "polar" for ax in fig.axes if ax.get_label() != "<colorbar>")
    assert any("T_s" in ax.get_title() for ax in fig.axes)
    plt.close(fig)
    fig = figure_sweep_distributions(rows)
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "search time T_s [s]", "search length l_s [cm]", "direction error epsilon [deg]",
    ]  # fmt: skip
    plt.close(fig)
    fig = figure_table_i(table_i(store))
    assert "Table I" in fig.axes[0].get_title()
    plt.close(fig)


def test_plot_command_writes_png_and_pdf(saved, capsys):
    (tilt, aligned), sweep = saved
    assert main(["plot", str(sweep)]) == 0
    for name in ("sweep_polar", "sweep_distributions", "table1"):
        for ext in ("png", "pdf"):
            assert (sweep / "figures" / f"{name}.{ext}").stat().st_size > 1000
    assert main(["plot", str(tilt), str(aligned)]) == 0
    assert (tilt / "figures" / "trials_compared.png").is_file()
    assert (aligned / "figures" / "trial_timeline.pdf").is_file()
    paths = plot_folder([tilt])
    assert {p.name for p in paths} == {"trial_top_view.png", "trial_top_view.pdf", "trial_timeline.png",
                                       "trial_timeline.pdf"}  # fmt: skip


def test_plot_refuses_a_folder_without_results(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    assert "not a trial folder" in capsys.readouterr().err


def test_a_two_second_video_renders(tmp_path):
    from peg_search.viz.video import record_trial

    path, folder = tmp_path / "trial.mp4", tmp_path / "trial"
    result = record_trial(
        TrialConfig(dr=0.01, theta=0.0, time_limit=2.0), folder, path, fps=10, size=(96, 128)
    )
    assert result.outcome == "timeout" and load_trial(folder).result["outcome"] == "timeout"
    reader = imageio.get_reader(path)
    frames = reader.count_frames()
    assert 19 <= frames <= 22  # 2 s at 10 fps, real time
    assert reader.get_data(5).shape == (96, 128, 3)


def test_viewer_says_when_there_is_no_display(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no display" in err[0]
