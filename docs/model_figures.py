"""Measure the figures quoted in ``docs/model.md`` with the project's own code.

Run from the repository root, all sections (about a minute on one core) or some of them::

    python docs/model_figures.py
    python docs/model_figures.py tilt stiffness

Sections: versions, home, pinocchio, press, tilt, stiffness, collision, ring, damping, plunge,
options.
Each prints what it measured and under which conditions. The pushes and presses are the ones of
``tests/test_contact.py`` (the peg pressed at 5 N beside the hole, then 15 N on a rim point); the
trials are :func:`peg_search.experiment.trial.run_trial` with default settings unless the line
says otherwise. Variants (a softer plate, native collision, a cylinder peg) are made on a copy of
the compiled model and never touch ``models/``.
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from peg_search.control.dynamics import Dynamics
from peg_search.control.fsm import FREE_GAINS, INSERT_GAINS, PRESS_GAINS
from peg_search.control.impedance import PEG_DOWN_RPY, Command, ImpedanceController, ImpedanceGains
from peg_search.experiment.rig import Rig
from peg_search.experiment.trial import TrialConfig, run_trial
from peg_search.frames import PEG_DOWN_ROTATION, PEG_TIP_FRAME
from peg_search.sim.config import SceneConfig
from peg_search.sim.model import load_scene
from peg_search.sim.robots import DEFAULT_ROBOT, robot_named
from peg_search.sim.simulator import Simulator
from peg_search.strategies.tilt import fit_tilt_axis

#: The default robot's home posture, the seed of the inverse kinematics [rad].
Q_HOME = np.array(robot_named(DEFAULT_ROBOT).q_home)

Patch = Callable[[mujoco.MjModel], None]
NATIVECCD = int(mujoco.mjtDisableBit.mjDSBL_NATIVECCD)
MULTICCD = int(mujoco.mjtDisableBit.mjDSBL_MULTICCD)


def _angle_deg(r1: np.ndarray, r0: np.ndarray) -> float:
    return math.degrees(float(np.linalg.norm(pin.log3(r1 @ r0.T))))


class Driver:
    """Holds the impedance law under one command at a time (as ``tests/conftest.py`` does)."""

    def __init__(self, rig: Rig) -> None:
        """Drive ``rig``'s simulator with its controller."""
        self.rig = rig

    def law(self, q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
        """The control law the simulator calls every 1 ms step."""
        self.rig.controller.write_torque(q, dq, out)

    def run(self, command: Command, seconds: float, each: Callable[[], None] | None = None) -> None:
        """Hold ``command`` for ``seconds``, calling ``each`` after every step."""
        self.rig.controller.set_command(command)
        for _ in range(round(seconds / self.rig.sim.timestep)):
            self.rig.sim.advance(self.law)
            if each is not None:
                each()
        self.rig.sim.check()

    def press(self, xy: np.ndarray, force: float = 5.0, gains: ImpedanceGains = PRESS_GAINS, **kw) -> Command:
        """Hold {P} over ``xy`` at the plate's height, pressing down with ``force`` [N]."""
        z = self.rig.scene.config.hole_position[2]
        return Command(
            np.array([xy[0], xy[1], z]), PEG_DOWN_RPY, gains, wrench_ff_in_world=[0, 0, -force, 0, 0, 0], **kw
        )


def pressed(
    dr: float,
    theta: float,
    config: SceneConfig | None = None,
    patch: Patch | None = None,
    rig: Rig | None = None,
) -> tuple[Driver, np.ndarray]:
    """The peg pressed at 5 N for 0.8 s, its centre ``dr`` from the hole's centre, hole along ``theta``."""
    rig = rig or Rig.build(config)
    if patch is not None:
        patch(rig.scene.mj_model)
    hole = np.array(rig.scene.config.hole_position)
    centre = hole - dr * np.array([math.cos(theta), math.sin(theta), 0.0])
    rig.start_above(centre, height=0.0005)
    driver = Driver(rig)
    driver.run(driver.press(centre[:2]), 0.8)
    return driver, centre


def force_into_plate(driver: Driver) -> float:
    """Sum of the downward forces on the peg from contacts whose normal points into the plate [N]."""
    report = driver.rig.sim.contacts()
    down = report.normal_on_peg_in_world[:, 2] < -1e-6
    return float(-report.force_on_peg_in_world[down, 2].sum()) if down.any() else 0.0


def rim_push(
    driver: Driver,
    centre: np.ndarray,
    direction: float,
    seconds: float = 1.0,
    each: Callable[[], None] | None = None,
) -> dict[str, float]:
    """The push of ``tests/test_contact.py``: 15 N on the rim point at ``direction``, 0 to 15 N in 0.5 s.

    Roll and pitch stiffness 1 N m/rad, damping 0.5 N m s/rad, 5 N pressing at the centre. Returns
    the tilt at the end [deg] and, where the peg tilted, the line it tilted about compared with the
    chord of the peg's and the hole's circles (a square or rectangular hole: its edge that the push
    faces): the pivot's offset from the chord [mm] (negative: towards the peg's centre) and the
    angle between the two lines [deg].
    """
    sim = driver.rig.sim
    scene = driver.rig.scene.config
    p0, r0 = sim.peg_pose()
    gains = dataclasses.replace(
        PRESS_GAINS, stiffness_rotation=(1.0, 1.0, 1000.0), damping_rotation_in_tool=(0.5, 0.5, 4.0)
    )
    rim = scene.peg_half_width * np.array([math.cos(direction), math.sin(direction), 0.0])
    positions, rotations = [], []
    for k in range(round(seconds / 0.02)):
        force = 15.0 * min(1.0, (k + 1) / 25)
        driver.run(driver.press(centre[:2], force, gains, point_ff_in_peg=r0.T @ rim), 0.02, each)
        p, r = sim.peg_pose()
        positions.append(p)
        rotations.append(r)
    out = {"tilt_deg": _angle_deg(rotations[-1], r0)}
    tilted = [i for i, r in enumerate(rotations) if _angle_deg(r, r0) >= 0.1]
    if tilted:
        axis = fit_tilt_axis(p0, r0, np.array(positions)[tilted], np.array(rotations)[tilted])
        to_hole = np.array(scene.hole_position[:2]) - p0[:2]
        d = float(np.linalg.norm(to_hole))
        u = to_hole / d
        if scene.peg_shape == "round":
            big_r, r = scene.hole_radius, scene.peg_radius
            a = (d * d + r * r - big_r * big_r) / (2 * d)  # peg centre to chord
        else:  # a square or rectangular hole: its edge that the push faces (pushes along x or y)
            a = d - scene.hole_footprint().extent(math.atan2(u[1], u[0]))
        k = axis.direction_in_world[:2] / np.linalg.norm(axis.direction_in_world[:2])
        out["pivot_from_chord_mm"] = 1e3 * (float((axis.point_in_world[:2] - p0[:2]) @ u) - a)
        out["pivot_from_centre_mm"] = 1e3 * float((axis.point_in_world[:2] - p0[:2]) @ u)
        out["axis_to_chord_deg"] = math.degrees(math.acos(min(1.0, abs(float(k @ [-u[1], u[0]])))))
    return out


def _fmt(values: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.3f}" for k, v in values.items())


def solref(timeconst: float) -> Patch:
    """A patch that gives every geom solref (timeconst, 1)."""

    def patch(m: mujoco.MjModel) -> None:
        m.geom_solref[:] = (timeconst, 1.0)

    return patch


def enable(bit: int) -> Patch:
    """A patch that clears one of MuJoCo's disable flags (turns the feature back on)."""

    def patch(m: mujoco.MjModel) -> None:
        m.opt.disableflags &= ~bit

    return patch


# --- sections ---------------------------------------------------------------------------------


def versions() -> None:
    """MuJoCo and Pinocchio versions, and the 4.x API facts the code relies on."""
    print(f"MuJoCo {mujoco.__version__}, Pinocchio {pin.__version__}")
    d = mujoco.MjData(mujoco.MjModel.from_xml_string("<mujoco/>"))
    print(f"  MjData has qM: {hasattr(d, 'qM')}")
    print(f"  CCD disable flags: {[n for n in dir(mujoco.mjtDisableBit) if 'CCD' in n]}")
    print(f"  CCD enable flags: {[n for n in dir(mujoco.mjtEnableBit) if 'CCD' in n]}")


def home() -> None:
    """Q_HOME's pose, and the IK postures over the default hole."""
    scene = load_scene()
    dyn = Dynamics(scene.pin_model)
    p, r = dyn.peg_pose(Q_HOME)
    print(
        f"FK(Q_HOME): {{P}} at {np.round(p, 4)} m, {_angle_deg(r, PEG_DOWN_ROTATION):.1e} deg from peg-down"
    )
    hole = np.array(scene.config.hole_position)
    for height in (0.0, 0.03, 0.04):
        q = dyn.solve_ik(hole + np.array([0.0, 0.0, height]), PEG_DOWN_ROTATION, Q_HOME)
        cond = np.linalg.cond(dyn.peg_jacobian(q))
        print(
            f"  IK {height * 1e3:.0f} mm above the hole top: q = {np.round(np.degrees(q), 1)} deg, cond(J) {cond:.2f}"
        )


def pinocchio_check() -> None:
    """Largest difference Pinocchio - MuJoCo over the 25 random states of tests/test_dynamics.py."""
    scene = load_scene()
    m = scene.mj_model
    d = mujoco.MjData(m)
    dyn = Dynamics(scene.pin_model)
    rng = np.random.default_rng(7)
    site = m.site(PEG_TIP_FRAME).id
    worst = dict.fromkeys(("M", "C dq + g", "g", "J", "pose"), 0.0)
    for _ in range(25):
        q, dq = rng.uniform(m.jnt_range[:, 0], m.jnt_range[:, 1]), rng.uniform(-2.0, 2.0, 7)
        d.qpos[:], d.qvel[:] = q, dq
        mujoco.mj_forward(m, d)
        mass = np.zeros((7, 7))
        mujoco.mj_fullM(m, d, mass)
        jacp, jacr = np.zeros((3, 7)), np.zeros((3, 7))
        mujoco.mj_jacSite(m, d, jacp, jacr, site)
        p, r = dyn.peg_pose(q)
        pose = max(np.abs(p - d.site_xpos[site]).max(), np.abs(r - d.site_xmat[site].reshape(3, 3)).max())
        for key, err in (
            ("M", np.abs(dyn.mass_matrix(q) - mass).max()),
            ("C dq + g", np.abs(dyn.nonlinear_torque(q, dq) - d.qfrc_bias).max()),
            ("J", np.abs(dyn.peg_jacobian(q) - np.vstack([jacp, jacr])).max()),
            ("pose", pose),
        ):
            worst[key] = max(worst[key], float(err))
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        worst["g"] = max(worst["g"], float(np.abs(dyn.gravity_torque(q) - d.qfrc_bias).max()))
    print(
        "Pinocchio vs MuJoCo, largest absolute difference: "
        + ", ".join(f"{k} {v:.1e}" for k, v in worst.items())
    )
    pm = scene.pin_model
    print(
        f"  Pinocchio reads armature {pm.armature[0]:g}, damping {pm.damping[0]:g}; effort limit {pm.effortLimit[0]}"
    )


def press(config: SceneConfig | None = None, label: str = "") -> None:
    """5 N press beside the hole: normal force, penetration, contacts (``label``: the scene's name)."""
    driver, centre = pressed(0.010, math.radians(30.0), config)
    driver.run(driver.press(centre[:2]), 1.0)
    report = driver.rig.sim.contacts()
    print(
        f"{label}5 N press, 1.8 s: normal force {report.force_on_peg_in_world[:, 2].sum():.3f} N, "
        f"penetration {max(0.0, -report.distance.min()) * 1e6:.2f} um, {len(report.distance)} contacts"
    )


def tilt() -> None:
    """15 N rim pushes over the hole at 7, 10, 14 mm, over the plate, and a longer hold."""
    for dr in (0.007, 0.010, 0.014):
        driver, centre = pressed(dr, 0.0)
        print(f"rim over the hole, centre distance {dr * 1e3:.0f} mm: {_fmt(rim_push(driver, centre, 0.0))}")
    driver, centre = pressed(0.010, 0.0)
    print(f"rim over the plate, centre distance 10 mm: {_fmt(rim_push(driver, centre, math.pi))}")
    for seconds in (2.0, 3.0):
        driver, centre = pressed(0.010, 0.0)
        tilt = rim_push(driver, centre, 0.0, seconds)["tilt_deg"]
        print(f"  the same push held {seconds - 0.5:.1f} s at 15 N (10 mm): tilt {tilt:.3f} deg")


GRID = [(dr, theta) for dr in (0.00667, 0.010, 0.014) for theta in (-2.3962, -1.0, 0.0, 1.1, 2.2)]


def stiffness() -> None:
    """The plate's stiffness (solref time constant): rim push at 10 mm and trials on a 3 x 5 grid."""
    for timeconst in (0.002, 0.005, 0.02):
        driver, centre = pressed(0.010, 0.0, patch=solref(timeconst))
        over = rim_push(driver, centre, 0.0)
        driver, centre = pressed(0.010, 0.0, patch=solref(timeconst))
        plate = rim_push(driver, centre, math.pi)["tilt_deg"]
        print(
            f"solref {timeconst} 1: rim over the hole (10 mm): {_fmt(over)}; over the plate: tilt {plate:.3f} deg"
        )
        eps, dist, ok = [], [], 0
        for dr, theta in GRID:
            rig = Rig.build()
            solref(timeconst)(rig.scene.mj_model)
            result = run_trial(TrialConfig(dr=dr, theta=theta), rig=rig)
            ok += result.metrics.success
            if result.e_estimate_mm is not None:
                eps.append(result.metrics.direction_error_deg)
                dist.append(float(np.linalg.norm(result.e_estimate_mm) - np.linalg.norm(result.e_true_mm)))
        print(
            f"  tilt trials dr (6.67, 10, 14) mm x theta (-137.3, -57.3, 0, 63.0, 126.1) deg: {ok}/{len(GRID)} "
            f"succeed; epsilon {np.mean(eps):.2f} +- {np.std(eps):.2f} deg (max {np.max(eps):.2f}); "
            f"|e_hat| - |e| {np.mean(dist):.2f} +- {np.std(dist):.2f} mm (worst {np.min(dist):.2f})"
        )


def _cylinder_rig() -> Rig:
    """The default rig with the peg's collision geom a primitive cylinder of the same size."""
    xml = load_scene().xml
    xml, n = re.subn(
        r'<geom name="peg" type="mesh"([^>]*?)mesh="peg"',
        r'<geom name="peg" type="cylinder" size="0.01 0.03" pos="0 0 0.03"\1',
        xml,
    )
    assert n == 1, "peg geom not found in the scene's XML"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.xml"
        path.write_text(xml)
        scene = load_scene(path=path)
    assert scene.mj_model.geom("peg").type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
    dynamics = Dynamics(scene.pin_model)
    sim = Simulator(scene)
    sim.reset(Q_HOME)
    return Rig(scene, dynamics, sim, ImpedanceController(dynamics, sim.torque_limit, Q_HOME))


def collision() -> None:
    """Collision code: libccd vs native CCD, multi-contact, and a primitive cylinder peg."""
    for label, patch in (("libccd (the scene's)", None), ("native CCD", enable(NATIVECCD))):
        worst, contacts = 0.0, 0
        for dr, theta in ((0.015, 0.0), (0.012, 0.7), (0.009, -2.0)):  # tests/test_contact.py's paths
            driver, centre = pressed(dr, theta, patch=patch)
            seen = [0.0, 0]

            def each(driver: Driver = driver, seen: list = seen) -> None:
                seen[0] = max(seen[0], force_into_plate(driver))
                seen[1] = max(seen[1], driver.rig.sim.n_contacts)

            driver.run(driver.press(centre[:2]), 2.0, each)
            u = np.array([math.cos(theta), math.sin(theta)])
            for k in range(100):
                xy = centre[:2] + 0.008 * (k + 1) / 100 * u
                driver.run(driver.press(xy, twist_d_in_world=[*(0.004 * u), 0, 0, 0, 0]), 0.02, each)
            worst, contacts = max(worst, seen[0]), max(contacts, seen[1])
        print(f"{label}, prism peg, press and 8 mm slide over the hole's edge (3 paths): "
              f"largest force from contacts pointing into the plate {worst:.2f} N, up to {contacts} contacts")  # fmt: skip
    for label, patch in (("multi-contact off (the scene's)", None), ("multi-contact on", enable(MULTICCD))):
        driver, centre = pressed(0.010, 0.0, patch=patch)
        sim = driver.rig.sim
        n = sim.n_contacts
        state, timings = sim.save_state(), []
        for _ in range(5):  # bare mj_step, pressed, the torque held; the fastest of 5 counts
            sim.restore_state(state)
            start = time.perf_counter()
            sim.step_bare(500)
            timings.append((time.perf_counter() - start) / 500 * 1e6)
        sim.restore_state(state)
        us = min(timings)
        over = rim_push(driver, centre, 0.0)
        driver, centre = pressed(0.010, 0.0, patch=patch)
        plate = rim_push(driver, centre, math.pi)["tilt_deg"]
        print(f"{label}: {n} contacts pressed; rim over the hole (10 mm): {_fmt(over)}; "
              f"over the plate: tilt {plate:.3f} deg; bare step pressed {us:.0f} us")  # fmt: skip
    for label, patch in (("native CCD", enable(NATIVECCD)), ("libccd", None)):
        driver, centre = pressed(0.010, 0.0, rig=_cylinder_rig(), patch=patch)
        seen = [0.0]

        def each(driver: Driver = driver, seen: list = seen) -> None:
            seen[0] = max(seen[0], force_into_plate(driver))

        over = rim_push(driver, centre, 0.0, each=each)
        print(f"primitive cylinder peg, {label}: rim over the hole (10 mm): {_fmt(over)}; "
              f"largest force from contacts pointing into the plate {seen[0]:.2f} N")  # fmt: skip


def ring() -> None:
    """32 vs 64 wall boxes: the same push (step time: ``peg-search bench --segments N``)."""
    for n in (32, 64):
        config = SceneConfig(n_segments=n)
        driver, centre = pressed(0.010, 0.0, config=config)
        over = rim_push(driver, centre, 0.0)
        driver, centre = pressed(0.010, 0.0, config=config)
        plate = rim_push(driver, centre, math.pi)["tilt_deg"]
        result = run_trial(TrialConfig(dr=0.010, theta=2.2, scene=config))
        print(f"{n} boxes: rim over the hole (10 mm): {_fmt(over)}; over the plate {plate:.3f} deg; "
              f"trial dr 10 mm theta 126 deg: {result.outcome}, epsilon {result.metrics.direction_error_deg:.2f} deg")  # fmt: skip


def damping() -> None:
    """Rotational damping about the peg axis against armature: 1 s holding a pose in the air."""
    cases = [
        ((30.0, 30.0, 4.0), 0.01), ((30.0, 30.0, 4.0), 0.002), ((30.0, 30.0, 4.0), 0.001), ((30.0, 30.0, 4.0), 0.0),
        ((30.0, 30.0, 30.0), 0.01), ((30.0, 30.0, 30.0), 0.03), ((4.0, 4.0, 4.0), 0.0),
    ]  # fmt: skip
    for damp, armature in cases:
        rig = Rig.build(SceneConfig(armature=armature))
        target = np.array(rig.scene.config.hole_position) + np.array([-0.010, 0.0, 0.03])
        rig.start_above(target, height=0.0)
        driver = Driver(rig)
        gains = dataclasses.replace(FREE_GAINS, damping_rotation_in_tool=damp)
        speeds = []
        driver.run(
            Command(target, PEG_DOWN_RPY, gains), 1.0, lambda r=rig, s=speeds: s.append(r.sim.observe().dq[6])
        )
        last = np.array(speeds[-100:])
        flips = int(np.sum(np.sign(last[1:]) != np.sign(last[:-1])))
        print(f"K_d rotation in {{P}} {damp}, armature {armature}: |dq7| over the last 0.1 s up to "
              f"{np.abs(last).max():.1e} rad/s, {flips} sign changes in 100 steps")  # fmt: skip


def plunge() -> None:
    """Going down fast into an aligned hole: how far {P} moves sideways."""
    for speed in (0.024, 0.005):
        rig = Rig.build()
        hole = np.array(rig.scene.config.hole_position)
        rig.start_above(hole, height=0.005)
        driver = Driver(rig)
        worst = [0.0]

        def each(rig: Rig = rig, hole: np.ndarray = hole, worst: list = worst) -> None:
            p, _ = rig.sim.peg_pose()
            worst[0] = max(worst[0], float(np.linalg.norm(p[:2] - hole[:2])))

        for k in range(round(0.033 / speed / 0.02)):
            z = hole[2] + 0.005 - speed * 0.02 * (k + 1)
            command = Command(
                [*hole[:2], z], PEG_DOWN_RPY, FREE_GAINS, twist_d_in_world=[0, 0, -speed, 0, 0, 0]
            )
            driver.run(command, 0.02, each)
        depth = hole[2] - rig.sim.peg_pose()[0][2]
        print(f"x_d down the hole axis at {speed * 1e3:.0f} mm/s, stiff gains (2000 N/m): {{P}} up to "
              f"{worst[0] * 1e3:.3f} mm off the axis, depth {depth * 1e3:.1f} mm")  # fmt: skip
    rig = Rig.build()
    hole = np.array(rig.scene.config.hole_position)
    rig.start_above(hole, height=0.005)
    driver = Driver(rig)
    driver.run(Command(hole, PEG_DOWN_RPY, INSERT_GAINS, wrench_ff_in_world=[0, 0, -10.0, 0, 0, 0]), 1.5)
    p, _ = rig.sim.peg_pose()
    print(f"Insert's gains (300 N/m lateral) and 10 N down from 5 mm above the aligned hole: {{P}} ends "
          f"{np.linalg.norm(p[:2] - hole[:2]) * 1e3:.2f} mm off the axis, depth {(hole[2] - p[2]) * 1e3:.1f} mm")  # fmt: skip


def _option(name: str, value: object) -> Patch:
    def patch(m: mujoco.MjModel) -> None:
        if name == "condim":
            m.geom_condim[:] = value
        else:
            setattr(m.opt, name, value)

    return patch


def options() -> None:
    """The scene's solver options against a few alternatives: the 10 mm rim push and a 5 N press."""
    variants = [
        ("the scene's (implicitfast, elliptic, Newton, condim 3)", None),
        ("integrator Euler", _option("integrator", mujoco.mjtIntegrator.mjINT_EULER)),
        ("integrator RK4", _option("integrator", mujoco.mjtIntegrator.mjINT_RK4)),
        ("cone pyramidal", _option("cone", mujoco.mjtCone.mjCONE_PYRAMIDAL)),
        ("solver CG", _option("solver", mujoco.mjtSolver.mjSOL_CG)),
        ("noslip 10 iterations", _option("noslip_iterations", 10)),
        ("condim 4", _option("condim", 4)),
        ("condim 6", _option("condim", 6)),
    ]
    for label, patch in variants:
        try:
            driver, centre = pressed(0.010, 0.0, patch=patch)
            penetration = max(0.0, -driver.rig.sim.contacts().distance.min())
            start = time.perf_counter()
            over = rim_push(driver, centre, 0.0)
            us = (time.perf_counter() - start) * 1e3
            driver, centre = pressed(0.010, 0.0, patch=patch)
            plate = rim_push(driver, centre, math.pi)["tilt_deg"]
        except Exception as exc:  # a variant that diverges says so
            print(f"{label}: {type(exc).__name__}: {exc}")
            continue
        print(f"{label}: penetration {penetration * 1e6:.2f} um; rim over the hole (10 mm): {_fmt(over)}; "
              f"over the plate {plate:.3f} deg; {us:.0f} us per step")  # fmt: skip


SECTIONS = {
    "versions": versions, "home": home, "pinocchio": pinocchio_check, "press": press, "tilt": tilt,
    "stiffness": stiffness, "collision": collision, "ring": ring, "damping": damping, "plunge": plunge, "options": options,
}  # fmt: skip


def run_sections(sections: dict[str, Callable[[], None]], names: list[str]) -> None:
    """Run the named sections (all of them if none is named), each with its wall time."""
    for name in names or list(sections):
        start = time.perf_counter()
        print(f"== {name}")
        sections[name]()
        print(f"   ({time.perf_counter() - start:.1f} s)", flush=True)


if __name__ == "__main__":
    run_sections(SECTIONS, sys.argv[1:])
