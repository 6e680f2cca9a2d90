"""Measure the figures quoted in ``docs/shapes.md`` (square and rectangular pegs).

Run from the repository root, all sections (well under a minute on one core) or some of them::

    python docs/shapes_figures.py
    python docs/shapes_figures.py tilt yaw

Sections: geometry, press, tilt, slide, insert, yaw, trials. The pushes and presses are those of
``docs/model_figures.py`` and ``tests/test_contact.py`` (the peg pressed at 5 N beside the hole,
then 15 N on a rim point, roll and pitch stiffness 1 N m/rad), on the 20 mm square peg in its
21 mm square hole (1 mm clearance) unless a line says otherwise.
"""

from __future__ import annotations

import math
import sys

import model_figures
import numpy as np
from model_figures import _fmt, force_into_plate, pressed, rim_push

from peg_search.cli.flags import trial_config
from peg_search.experiment.conditions import Conditions
from peg_search.experiment.rig import Rig
from peg_search.experiment.trial import run_trial
from peg_search.sim.config import SceneConfig, WorldConditions
from peg_search.sim.geometry import peg_vertices, plate_boxes

#: The 20 mm square peg and the 20 x 30 mm rectangle (1 mm clearance: 21 mm and 21 x 31 mm holes).
SQUARE = SceneConfig(peg_shape="square", peg_size=0.020)
RECT = SceneConfig(peg_shape="rect", peg_size=(0.020, 0.030))


def geometry() -> None:
    """The footprints, the peg's prism and the hole's boxes."""
    for name, config in (("square", SQUARE), ("rect", RECT)):
        peg, hole = config.peg_footprint(), config.hole_footprint()
        boxes = plate_boxes(config)
        print(
            f"{name}: peg half widths {np.round(np.array(peg.half_size_xy) * 1e3, 3)} mm, hole "
            f"{np.round(np.array(hole.half_size_xy) * 1e3, 3)} mm; peg prism {len(peg_vertices(config))} vertices; "
            f"{len(boxes)} boxes: {', '.join(b.name for b in boxes)}; overlap reach along x "
            f"{config.overlap_reach(0.0) * 1e3:.2f} mm, along the diagonal {config.overlap_reach(math.pi / 4) * 1e3:.2f} mm"
        )


def press() -> None:
    """5 N press beside the square hole: normal force, penetration, contacts."""
    model_figures.press(SQUARE, "square, ")


def tilt() -> None:
    """15 N rim pushes over the square hole's edge at 7, 10, 14 mm, over the plate, over a corner."""
    for dr in (0.007, 0.010, 0.014):
        driver, centre = pressed(dr, 0.0, SQUARE)
        print(
            f"square, rim over the hole, centre {dr * 1e3:.0f} mm along x: {_fmt(rim_push(driver, centre, 0.0))}"
        )
    driver, centre = pressed(0.010, 0.0, SQUARE)
    print(f"square, rim over the plate, centre 10 mm along x: {_fmt(rim_push(driver, centre, math.pi))}")
    diagonal, dr = math.pi / 4, 0.014
    driver, centre = pressed(dr, diagonal, SQUARE)
    push = rim_push(driver, centre, diagonal)
    # the support region is an L (the peg less the hole's corner); the peg tilts about its convex
    # hull's edge that faces the push: the line through the points where the hole's edges leave
    # the peg, (h - H, w) and (w, h - H), h the hole's centre on each axis, H its half width, w the peg's
    h, big_h, w = dr / math.sqrt(2.0), SQUARE.hole_footprint().half_size_xy[0], SQUARE.peg_half_width
    hull_edge = (h - big_h + w) / math.sqrt(2.0)
    print(
        f"square, centre 14 mm along the diagonal, rim there over the hole's corner: tilt {push['tilt_deg']:.3f} deg, "
        f"pivot {push['pivot_from_centre_mm']:.3f} mm from the peg's centre along the diagonal (the support "
        f"region's hull edge: {hull_edge * 1e3:.3f} mm), axis to the diagonal's normal "
        f"{push['axis_to_chord_deg']:.3f} deg"
    )
    driver, centre = pressed(0.010, 0.0, RECT)
    print(f"rect 20 x 30, rim over the hole, centre 10 mm along x: {_fmt(rim_push(driver, centre, 0.0))}")


#: The slides of ``tests/test_contact.py`` for the square, and three more.
SLIDES = [(0.015, 0.0), (0.014, 0.7), (0.012, math.pi / 4), (0.009, -2.0), (0.016, 1.5)]


def slide() -> None:
    """2 s pressed, then 8 mm towards the hole at 4 mm/s: force from contacts pointing into the plate."""
    for dr, theta in SLIDES:
        driver, centre = pressed(dr, theta, SQUARE)
        worst = [0.0]

        def watch(driver=driver, worst=worst) -> None:
            worst[0] = max(worst[0], force_into_plate(driver))

        driver.run(driver.press(centre[:2]), 2.0, watch)
        u = np.array([math.cos(theta), math.sin(theta)])
        for k in range(100):
            xy = centre[:2] + 0.008 * (k + 1) / 100 * u
            driver.run(driver.press(xy, twist_d_in_world=[*(0.004 * u), 0, 0, 0, 0]), 0.02, watch)
        print(
            f"square, slide from {dr * 1e3:.0f} mm at {theta:.2f} rad: force into the plate {worst[0]:.3f} N (max)"
        )


def _depth_after_press(
    config: SceneConfig, world: WorldConditions | None = None, seconds: float = 3.0
) -> float:
    rig = Rig.build(config, conditions=Conditions(world=world or WorldConditions()))
    driver, centre = pressed(0.0, 0.0, rig=rig)
    driver.run(driver.press(centre[:2]), seconds)
    p, _ = rig.sim.peg_pose()
    return config.hole_position[2] - p[2]


def insert() -> None:
    """The aligned peg pressed at 5 N for 3 s: how deep it goes (the hole is 30 mm deep)."""
    for name, config in (("round", SceneConfig()), ("square", SQUARE), ("rect 20 x 30", RECT)):
        print(f"{name}, aligned, 5 N for 3 s: {_depth_after_press(config) * 1e3:.2f} mm deep")


def yaw() -> None:
    """The aligned square peg over a hole turned about its axis: how deep 5 N takes it in 3 s."""
    for degrees in (0.0, 1.0, 2.0, 2.5, 3.0, 4.0, 6.0):
        rig = Rig.build(SQUARE, conditions=Conditions(world=WorldConditions(hole_yaw=math.radians(degrees))))
        driver, centre = pressed(0.0, 0.0, rig=rig)
        driver.run(driver.press(centre[:2]), 3.0)
        p, r = rig.sim.peg_pose()
        off = np.linalg.norm(p[:2] - np.array(SQUARE.hole_position[:2]))
        peg_yaw = math.degrees(math.atan2(r[1, 0], r[0, 0])) - 180.0  # PEG_DOWN_ROTATION's x is -{W} x
        print(
            f"square, hole yaw {degrees:g} deg, aligned, 5 N for 3 s: {(SQUARE.hole_position[2] - p[2]) * 1e3:.2f} mm "
            f"deep, centre {off * 1e3:.3f} mm off the hole's axis, peg yaw {(peg_yaw + 180) % 360 - 180:.3f} deg"
        )


def trials() -> None:
    """Spiral and Lissajous trials on the square and the rect (default settings, 150 s limit)."""
    for method in ("spiral", "lissajous"):
        for shape, size in (("square", "20"), ("rect", "20x30")):
            for dr, theta in ((6.67, -137.0), (10.0, 30.0), (15.0, 90.0)):
                config = trial_config(
                    method=method, dr_mm=dr, theta_deg=theta, peg_shape_name=shape, peg_size=size
                )
                result = run_trial(config)
                t_s = result.metrics.search_time_s
                print(
                    f"{method} on {shape} {size} mm, dr {dr:g} mm, theta {theta:g} deg: {result.outcome}"
                    + ("" if t_s is None else f", T_s {t_s:.2f} s")
                )


SECTIONS = {"geometry": geometry, "press": press, "tilt": tilt, "slide": slide, "insert": insert, "yaw": yaw,
            "trials": trials}  # fmt: skip

if __name__ == "__main__":
    model_figures.run_sections(SECTIONS, sys.argv[1:])
