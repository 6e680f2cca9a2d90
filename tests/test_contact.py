"""Contact physics that the method depends on (docs/model.md), measured in the simulator."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from peg_search.control.fsm import PRESS_GAINS
from peg_search.sim.config import SceneConfig
from peg_search.sim.robots import ROBOTS

#: The scenes the contact facts must hold in: each robot's round peg, and the 20 mm square peg.
SQUARE = SceneConfig(peg_shape="square", peg_size=0.020)
SCENES = [pytest.param(SceneConfig(robot=r), id=r) for r in sorted(ROBOTS)] + [
    pytest.param(SQUARE, id="square")
]


def _wrench_at_peg(report, position_peg):
    """Total contact wrench on the peg about {P}, in {W}."""
    w = np.zeros(6)
    for pos, force in zip(report.position_in_world, report.force_on_peg_in_world, strict=True):
        w[:3] += force
        w[3:] += np.cross(pos - position_peg, force)
    return w


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_press_gives_the_commanded_force_and_tau_ext_is_jt_f(pressed, robot):
    """5 N down: 5 +- 0.5 N normal force, penetration < 0.2 mm, tau_ext = J^T F within 2 %."""
    driver, centre = pressed(dr=0.010, theta=math.radians(30.0), config=SceneConfig(robot=robot))
    driver.run(driver.press(centre[:2]), 1.0)
    sim = driver.rig.sim
    report = sim.contacts()
    assert len(report.distance) > 0
    assert 4.5 <= report.force_on_peg_in_world[:, 2].sum() <= 5.5
    assert -report.distance.min() < 0.2e-3
    obs = sim.observe()
    p, _ = sim.peg_pose()
    jt_f = driver.rig.dynamics.peg_jacobian(obs.q).T @ _wrench_at_peg(report, p)
    sim.advance(driver.law)  # tau_ext is the constraint force of the solve that ``report`` shows
    tau_ext = sim.observe().tau_ext
    assert np.linalg.norm(tau_ext - jt_f) <= 0.02 * np.linalg.norm(jt_f)


@pytest.mark.parametrize(
    ("dr", "theta", "config"),
    [
        (0.015, 0.0, None),
        (0.012, 0.7, None),
        (0.009, -2.0, None),
        pytest.param(0.015, 0.0, SQUARE, id="square-0.015-0.0"),
        pytest.param(0.014, 0.7, SQUARE, id="square-0.014-0.7"),
    ],
)
def test_no_contact_force_points_into_the_plate(pressed, dr, theta, config):
    """During a 2 s press and a slow slide across the hole's edge, every contact pushes the peg out.

    With MuJoCo 4.0.1's native convex collision, mesh-box contacts here got normals pointing down
    into the plate (up to 5.6 N on these paths, docs/model.md, traps); the scene therefore uses
    libccd (``nativeccd`` disabled). The square peg slides across the square hole's edge, and
    (at 0.7 rad) towards its corner.
    """
    driver, centre = pressed(dr=dr, theta=theta, config=config)
    sim = driver.rig.sim
    worst = [math.inf]

    def watch() -> None:
        report = sim.contacts()
        if len(report.distance):
            normal_force = np.einsum("ij,ij->i", report.force_on_peg_in_world, report.normal_on_peg_in_world)
            worst[0] = min(worst[0], float(normal_force.min()))
            # the plate's normal points up (out of the plate) or sideways (the hole's wall), never down
            assert np.all(report.normal_on_peg_in_world[:, 2] > -1e-6)

    driver.run(driver.press(centre[:2]), 2.0, watch)
    # slide 8 mm towards the hole at 4 mm/s: the peg's edge passes over the hole's edge
    u = np.array([math.cos(theta), math.sin(theta)])
    for k in range(100):
        xy = centre[:2] + 0.008 * (k + 1) / 100 * u
        driver.run(driver.press(xy, twist_d_in_world=[*(0.004 * u), 0, 0, 0, 0]), 0.02, watch)
    assert worst[0] >= -1e-9


def _tilt_after_rim_push(driver, centre, direction):
    sim = driver.rig.sim
    _, r0 = sim.peg_pose()
    gains = dataclasses.replace(
        PRESS_GAINS, stiffness_rotation=(1.0, 1.0, 1000.0), damping_rotation_in_tool=(0.5, 0.5, 4.0)
    )
    rim = 0.010 * np.array([math.cos(direction), math.sin(direction), 0.0])
    for k in range(50):
        force = 15.0 * min(1.0, (k + 1) / 25)
        driver.run(driver.press(centre[:2], force, gains, point_ff_in_peg=r0.T @ rim), 0.02)
    _, r1 = sim.peg_pose()
    return math.degrees(np.linalg.norm(pin.log3(r1 @ r0.T)))


@pytest.mark.parametrize("config", SCENES)
def test_a_rim_push_over_the_hole_tilts_the_peg(pressed, config):
    """The rim point 10 mm from the centre, over the hole (the square's: its edge's midpoint)."""
    driver, centre = pressed(dr=0.010, theta=0.0, config=config)
    assert _tilt_after_rim_push(driver, centre, 0.0) >= 1.0


@pytest.mark.parametrize("config", SCENES)
def test_a_rim_push_over_the_plate_does_not(pressed, config):
    driver, centre = pressed(dr=0.010, theta=0.0, config=config)
    assert _tilt_after_rim_push(driver, centre, math.pi) < 0.1


@pytest.mark.parametrize("config", [pytest.param(None, id="round"), pytest.param(SQUARE, id="square")])
def test_an_aligned_peg_pressed_at_5_n_goes_deep(pressed, config):
    driver, centre = pressed(dr=0.0, theta=0.0, config=config)
    driver.run(driver.press(centre[:2]), 3.0)
    p, _ = driver.rig.sim.peg_pose()
    depth = driver.rig.scene.config.hole_position[2] - p[2]
    assert depth >= 0.025
