"""Square and rectangular pegs (docs/shapes.md): the geometry, the contact facts, the CLI's refusals."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from peg_search.cli.app import main
from peg_search.cli.flags import study_config, sweep_config, trial_config
from peg_search.experiment.conditions import Conditions
from peg_search.experiment.study import level_sweep
from peg_search.experiment.trial import run_trial
from peg_search.sim.config import SceneConfig, WorldConditions
from peg_search.sim.geometry import BOTTOM_THICKNESS, PLATE_HALF_SIDE, plate_visual_mesh
from peg_search.sim.model import load_scene

RECT = SceneConfig(peg_shape="rect", peg_size=(0.020, 0.030))


def _forward(model: mujoco.MjModel, q: np.ndarray | None = None) -> mujoco.MjData:
    """Positions of every geom at joint positions q (a scratch MjData, not the simulator's)."""
    data = mujoco.MjData(model)
    if q is not None:
        data.qpos[: len(q)] = q
    mujoco.mj_forward(model, data)
    return data


def _in_a_collision_box(model: mujoco.MjModel, data: mujoco.MjData, point: np.ndarray) -> bool:
    for i in range(model.ngeom):
        if model.geom_type[i] != mujoco.mjtGeom.mjGEOM_BOX or model.geom_contype[i] == 0:
            continue
        local = data.geom_xmat[i].reshape(3, 3).T @ (point - data.geom_xpos[i])
        if np.all(np.abs(local) <= model.geom_size[i]):
            return True
    return False


def test_the_compiled_hole_is_the_footprint_turned_by_the_yaw():
    """Points 0.1 mm inside the rect hole's edges (turned 10 deg) are free, 0.1 mm outside are wall."""
    yaw = math.radians(10.0)
    scene = load_scene(RECT, world=WorldConditions(hole_yaw=yaw))
    data = _forward(scene.mj_model)
    hx, hy = RECT.hole_footprint().half_size_xy
    assert (hx, hy) == pytest.approx((0.0105, 0.0155))
    turn = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    top = np.array(RECT.hole_position)
    for depth in (0.002, 0.015, 0.028):
        for u in np.linspace(-0.95, 0.95, 7):
            for edge in ((hx, u * hy), (-hx, u * hy), (u * hx, hy), (u * hx, -hy)):
                normal = np.sign(edge) * (np.abs(edge) == (hx, hy))
                for offset, walled in ((-1e-4, False), (1e-4, True)):
                    xy = turn @ (np.array(edge) + offset * normal)
                    point = top + np.array([xy[0], xy[1], -depth])
                    assert _in_a_collision_box(scene.mj_model, data, point) is walled, (edge, depth, offset)
    below = top + np.array([0.0, 0.0, -RECT.hole_depth - 1e-4])
    assert _in_a_collision_box(scene.mj_model, data, below)  # the blind bottom
    v, f = plate_visual_mesh(RECT)  # what one sees: the plate less exactly the hole's box
    volume = np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6.0
    plate = (2 * PLATE_HALF_SIDE) ** 2 * (RECT.hole_depth + BOTTOM_THICKNESS)
    assert volume == pytest.approx(plate - 4 * hx * hy * RECT.hole_depth, rel=1e-9)


def test_the_peg_seen_from_above_is_its_footprint(pressed):
    """Held pointing down, the rect peg's corners in {W} about {P} are the footprint's: W along x."""
    driver, _ = pressed(dr=0.0, theta=0.0, config=RECT)
    sim = driver.rig.sim
    model = driver.rig.scene.mj_model
    data = _forward(model, sim.observe().q)
    geom = model.geom("peg").id
    mesh = int(model.geom_dataid[geom])
    start = model.mesh_vertadr[mesh]
    local = model.mesh_vert[start : start + model.mesh_vertnum[mesh]]
    world = data.geom_xpos[geom] + local @ data.geom_xmat[geom].reshape(3, 3).T
    p, _ = sim.peg_pose()
    end_face = world[np.abs(world[:, 2] - world[:, 2].min()) < 1e-4, :2] - p[:2]
    expected = RECT.peg_footprint().vertices_xy
    assert len(end_face) == 4
    for corner in expected:  # each corner within 0.1 mm (the pressed peg's pose error)
        assert np.min(np.linalg.norm(end_face - corner, axis=1)) < 1e-4


@pytest.mark.parametrize(
    ("method", "shape", "size"),
    [("spiral", "square", "20"), ("lissajous", "square", "20"), ("spiral", "rect", "20x30")],
)
def test_the_blind_searches_insert_a_square_and_a_rect_peg(method, shape, size):
    """Off by 1.2 mm at 30 deg: outside the 0.5 mm clearance on x, so the peg must search."""
    config = trial_config(method=method, dr_mm=1.2, theta_deg=30.0, time_limit_s=60.0, peg_shape_name=shape,
                          peg_size=size)  # fmt: skip
    seen = []
    result = run_trial(config, on_tick=lambda runner: seen.append(getattr(runner.strategy, "context", None)))
    assert result.outcome == "success", result.reason
    context = next(c for c in seen if c is not None)  # what the FSM handed the strategy
    np.testing.assert_array_equal(context.peg_footprint.vertices_xy, config.scene.peg_footprint().vertices_xy)
    assert context.hole_footprint.half_size_xy == config.scene.hole_footprint().half_size_xy


def test_a_square_sweep_scales_the_paper_grid_and_keeps_the_round_hash():
    round_sweep, square = (
        sweep_config(),
        sweep_config(peg_shape_name="square", peg_size="20", methods="spiral"),
    )
    assert "peg_shape" not in round_sweep.experiment()["scene"]
    assert square.experiment()["scene"]["peg_shape"] == "square"
    assert (square.dr_min, square.dr_max) == (round_sweep.dr_min, round_sweep.dr_max)  # half width 10 mm
    wide = sweep_config(peg_shape_name="rect", peg_size="30x40", methods="spiral")
    assert (wide.dr_min, wide.dr_max) == pytest.approx((0.010005, 0.0225))  # x 1.5
    yawed = dataclasses.replace(round_sweep, conditions=Conditions(world=WorldConditions(hole_yaw=0.01)))
    assert yawed.experiment()["conditions"]["world"]["hole_yaw"] == 0.01
    tilted = dataclasses.replace(round_sweep, conditions=Conditions(world=WorldConditions(hole_tilt=0.01)))
    assert "hole_yaw" not in tilted.experiment()["conditions"]["world"]


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--peg-shape", "hex"], "--peg-shape"),
        (["--peg-shape", "square", "--peg-size", "0"], "--peg-size"),
        (["--peg-shape", "square", "--peg-size", "-2"], "--peg-size"),
        (["--peg-shape", "rect", "--peg-size", "20"], "--peg-size"),
        (["--peg-shape", "rect", "--peg-size", "20x30x5"], "--peg-size"),
        (["--peg-size", "20"], "--peg-size"),
        (["--peg-shape", "square", "--method", "tilt"], "--peg-shape"),
        (["--hole-yaw", "50"], "--hole-yaw"),
    ],
)
def test_bad_shape_input_exits_2_with_one_line_naming_the_flag(capsys, argv, flag):
    assert main(["trial", *argv, "--out", "/tmp/never-written"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {flag}=")


def test_study_takes_hole_yaw_as_an_axis_and_tilt_refuses_a_square_sweep(capsys):
    study = study_config("hole-yaw", "0,1", methods="spiral", peg_shape_name="square")
    yaws = [level_sweep(study, level).conditions.world.hole_yaw for level in study.levels]
    assert yaws == [0.0, pytest.approx(math.radians(1.0))]
    assert (
        main(["sweep", "--peg-shape", "square", "--methods", "spiral,tilt", "--out", "/tmp/never-written"])
        == 2
    )
    assert capsys.readouterr().err.startswith("error: --peg-shape=")
