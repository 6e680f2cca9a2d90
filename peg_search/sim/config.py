"""The scene's configuration: geometry and contact parameters, in SI units.

Each field declares its unit and bounds next to its default (:func:`peg_search.validation.bounded`);
an invalid value raises :class:`~peg_search.errors.InvalidParameterError` naming the field and the
allowed range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from peg_search.errors import GeometryError, InvalidParameterError
from peg_search.shapes import PEG_SHAPES, Footprint, footprint
from peg_search.sim.robots import DEFAULT_ROBOT, ROBOTS, robot_defaults
from peg_search.validation import Bound, bounded, validate

__all__ = [
    "LATER_DEFAULTS",
    "SOLIMP_MUJOCO_DEFAULT",
    "SOLIMP_SETS",
    "SOLIMP_STIFF",
    "SceneConfig",
    "WorldConditions",
    "without_later_defaults",
]


@dataclass(frozen=True)
class SceneConfig:
    """Geometry and contact parameters of the scene (arm, peg, plate with a blind hole).

    The defaults are the paper's set-up (Sec. VI-A) with the choices of ``docs/choices.md``:
    clearance is diametral, so the default hole radius is 10.5 mm.

    Attributes:
        peg_radius: Radius of the round peg [m] (up to 25 mm: the plate's ring and the flange are
            sized for the paper's 10 mm).
        clearance: Diametral clearance, hole diameter minus peg diameter [m] (up to 10 mm).
        hole_depth: Depth of the blind hole from the plate top to its bottom [m].
        n_segments: Number of boxes in the ring that forms the hole wall [-] (>= 8).
        peg_sides: Number of sides of the convex prism that is the peg's collision mesh [-] (>= 48,
            see docs/model.md, traps, on primitive cylinders).
        peg_length: Length of the peg from the flange to its end face [m].
        peg_mass: Mass of the peg [kg].
        friction: Sliding friction coefficient of every peg-plate contact [-], at most 2 (dry
            steel on steel is about 0.4-0.8; 2 is beyond any dry pair of metals).
        hole_position: Centre of the hole's top {H} in the world frame [m]; None: the robot's
            (:attr:`peg_search.sim.robots.Robot.hole_position_in_world`), filled in at construction.
        ring_width: Radial width of each wall box [m].
        joint_damping: Viscous damping of every arm joint [N m s/rad]; None: the robot's.
        armature: Rotor inertia reflected to every arm joint [kg m^2]; None: the robot's.
        robot: The arm's name in :data:`peg_search.sim.robots.ROBOTS` (``iiwa14``, ``panda``).
        peg_shape: The peg's cross-section, one of :data:`peg_search.shapes.PEG_SHAPES`: ``round``
            (a prism of ``peg_sides`` sides on ``peg_radius``), ``square`` or ``rect`` (a box
            prism of ``peg_size``); the hole matches it, larger by ``clearance`` on each width
            (``docs/shapes.md``). ``peg_radius`` and ``peg_sides`` shape the round peg only.
        peg_size: Full widths (W, L) of a square or rectangular peg along {W} x and y at the
            nominal yaw (the peg held pointing down) [m], each in (0, 50 mm]; a square takes one
            number, or two equal ones. None: for ``square`` a side of 2 ``peg_radius``; ``rect``
            needs it; ``round`` refuses any.

    The robot's fields (hole position, joint damping, armature) left None are filled in from the
    robot when the config is made; one that holds another registered robot's default is taken as
    that default and follows the robot too, so that ``dataclasses.replace(config, robot=...)``
    moves the hole into the new robot's workspace.
    """

    peg_radius: float = bounded(0.010, unit="m", low=0.0, high=0.025, low_open=True)
    clearance: float = bounded(0.001, unit="m", low=0.0, high=0.01, low_open=True, error=GeometryError)
    hole_depth: float = bounded(0.030, unit="m", low=0.0, low_open=True)
    n_segments: int = bounded(32, low=8, integer=True)
    peg_sides: int = bounded(48, low=48, integer=True)
    peg_length: float = bounded(0.060, unit="m", low=0.0, low_open=True)
    peg_mass: float = bounded(0.05, unit="kg", low=0.0, low_open=True)
    friction: float = bounded(0.4, low=0.0, high=2.0, note="2 is beyond any dry pair of metals")
    hole_position: tuple[float, float, float] = bounded(None, unit="m", size=3)
    ring_width: float = bounded(0.040, unit="m", low=0.0, low_open=True)
    joint_damping: float = bounded(None, unit="N m s/rad", low=0.0)
    armature: float = bounded(None, unit="kg m^2", low=0.0)
    robot: str = bounded(DEFAULT_ROBOT, choices=tuple(ROBOTS))
    peg_shape: str = bounded("round", choices=PEG_SHAPES)
    peg_size: tuple[float, float] | None = bounded(
        None, unit="m", size=2, low=0.0, high=0.05, low_open=True, optional=True,
        note="the widths W, L; a square's side once",
    )  # fmt: skip

    def __post_init__(self) -> None:
        for name, value in robot_defaults(self.robot, self).items():
            object.__setattr__(self, name, value)
        size = self.peg_size
        if isinstance(size, int | float) and not isinstance(size, bool) and self.peg_shape == "square":
            object.__setattr__(self, "peg_size", (float(size), float(size)))  # a square's one side
        elif isinstance(size, list | tuple) and all(isinstance(x, int | float) for x in size):
            object.__setattr__(self, "peg_size", tuple(float(x) for x in size))  # e.g. read from JSON
        validate(self)
        self._check_shape()
        if self.hole_depth >= self.peg_length:
            raise GeometryError(
                "hole_depth",
                self.hole_depth,
                f"a depth < peg_length={self.peg_length} [m]",
                bound=Bound(unit="m", low=0.0, high=self.peg_length, low_open=True, high_open=True),
                owner=SceneConfig,
            )

    def _check_shape(self) -> None:
        """A size only for a square or rect peg, a rect's given, a square's widths equal."""
        shape, size = self.peg_shape, self.peg_size
        if shape == "round" and size is not None:
            raise GeometryError(
                "peg_size", size, "None for a round peg (its size is peg_radius)", owner=SceneConfig
            )
        if shape == "rect" and size is None:
            raise GeometryError("peg_size", size, "two widths (W, L) [m] for a rect peg", owner=SceneConfig)
        if shape == "square" and size is not None and size[0] != size[1]:
            raise GeometryError("peg_size", size, "one side, or two equal widths, for a square peg",
                                owner=SceneConfig)  # fmt: skip

    @property
    def hole_radius(self) -> float:
        """Radius of the hole [m]: peg radius plus half the diametral clearance."""
        return self.peg_radius + 0.5 * self.clearance

    @property
    def peg_widths(self) -> tuple[float, float]:
        """The peg's full widths (W, L) along {W} x and y at the nominal yaw [m] (round: 2 r, 2 r)."""
        if self.peg_shape == "round":
            return (2.0 * self.peg_radius, 2.0 * self.peg_radius)
        if self.peg_size is None:  # a square without a size: the round peg's diameter
            return (2.0 * self.peg_radius, 2.0 * self.peg_radius)
        return (float(self.peg_size[0]), float(self.peg_size[1]))

    @property
    def peg_half_width(self) -> float:
        """The peg's least half width at the nominal yaw [m] (round: ``peg_radius``)."""
        return 0.5 * min(self.peg_widths)

    def peg_footprint(self) -> Footprint:
        """The peg's nominal cross-section in {W}'s horizontal axes about {P} (:mod:`peg_search.shapes`)."""
        return footprint(self.peg_shape, self.peg_widths, self.peg_sides)

    def hole_footprint(self) -> Footprint:
        """The hole's nominal cross-section about {H}: the peg's, each width larger by the clearance."""
        return self.peg_footprint().grown(self.clearance, self.peg_sides)

    def overlap_reach(self, direction: float | None = None) -> float:
        """How far the hole may lie from the peg while the two still overlap (seen from above) [m].

        Args:
            direction: The displacement's direction, about {W}'s z from +x [rad]; None: the least
                over every direction. The round peg's is ``peg_radius + hole_radius`` in any.
        """
        if self.peg_shape == "round":
            return self.peg_radius + self.hole_radius
        return self.peg_footprint().reach(self.hole_footprint(), direction)


#: MuJoCo's default solimp (d0, d_width, width [m], midpoint, power).
SOLIMP_MUJOCO_DEFAULT = (0.9, 0.95, 0.001, 0.5, 2.0)
#: This project's stiff contact solimp (the models' default).
SOLIMP_STIFF = (0.95, 0.99, 0.0005, 0.5, 2.0)
#: Named solimp sets, for the CLI.
SOLIMP_SETS = {"mujoco-default": SOLIMP_MUJOCO_DEFAULT, "stiff": SOLIMP_STIFF}

#: The solimp entries' bounds: impedances in (0, 1), a width > 0 [m], a midpoint in (0, 1) and a
#: power >= 1 (MuJoCo's own constraints on solimp).
_SOLIMP_BOUNDS = (
    Bound(low=0.0, high=1.0, low_open=True, high_open=True),
    Bound(low=0.0, high=1.0, low_open=True, high_open=True),
    Bound(unit="m", low=0.0, low_open=True),
    Bound(low=0.0, high=1.0, low_open=True, high_open=True),
    Bound(low=1.0),
)


@dataclass(frozen=True)
class WorldConditions:
    """How the simulated world departs from the ideal one; the defaults are the ideal world.

    The robot is never told any of these: it still assumes frictionless joints and a level hole
    whose top lies exactly at the estimate's height (``docs/conditions.md``).

    Attributes:
        joint_friction: S, scale of the robot's identified joint friction [-]: each arm joint gets
            MuJoCo ``frictionloss`` S times the robot's
            :attr:`~peg_search.sim.robots.Robot.coulomb_friction` [N m] and, on top of
            :attr:`SceneConfig.joint_damping`, S times its
            :attr:`~peg_search.sim.robots.Robot.viscous_friction` as damping [N m s/rad] (a robot
            without identified friction refuses S > 0). 0: today's model unchanged. The controller does not compensate it.
        hole_tilt: Angle between the plate's normal and {W}'s z [rad], 0 <= tilt < 30 deg. The
            plate and hole rotate rigidly about a horizontal axis through {H}.
        hole_tilt_direction: Azimuth of the downhill direction of the tilted plate, from {W}'s +x
            about +z [rad]: the plate's normal leans towards it, and the rotation axis is
            z x (cos, sin, 0).
        hole_height_error: How much lower the true top of the hole lies than the robot's estimate
            [m] (positive: the true surface is lower; negative: higher).
        contact_timeconst: Time constant of the peg-plate contacts' ``solref`` [s] (>= 2 ms, two
            timesteps, below which MuJoCo clamps it).
        contact_solimp: The peg-plate contacts' ``solimp`` (d0 [-], d_width [-], width [m],
            midpoint [-], power [-]).
        hole_yaw: The true hole's rotation about {H}'s z, counter-clockwise seen from above [rad],
            within +-45 deg: the plate and the hole turn together, the robot still holds the peg
            at the nominal yaw (a yaw error between a square or rectangular peg and its hole;
            a round hole's walls turn with it, to no effect but the ring's phase).
    """

    joint_friction: float = bounded(0.0, low=0.0, high=10.0)
    hole_tilt: float = bounded(0.0, unit="rad", low=0.0, high=math.radians(30.0), high_open=True)
    hole_tilt_direction: float = bounded(0.0, unit="rad", low=-math.tau, high=math.tau)
    hole_height_error: float = bounded(0.0, unit="m", low=-0.01, high=0.01)
    contact_timeconst: float = bounded(0.002, unit="s", low=0.002, high=1.0)
    contact_solimp: tuple[float, float, float, float, float] = bounded(
        SOLIMP_STIFF, size=5, low=0.0, low_open=True, note="d0, d_width, width [m], midpoint, power"
    )
    hole_yaw: float = bounded(0.0, unit="rad", low=-math.pi / 4.0, high=math.pi / 4.0)

    def __post_init__(self) -> None:
        validate(self)
        solimp = self.contact_solimp
        for i, (value, bound) in enumerate(zip(solimp, _SOLIMP_BOUNDS, strict=True)):
            if not bound.admits(value):
                raise InvalidParameterError(
                    "contact_solimp", solimp, f"entry {i + 1} {bound.allowed()} (of d0, d_width, width, "
                    "midpoint, power)", owner=WorldConditions,
                )  # fmt: skip

    @property
    def ideal(self) -> bool:
        """Whether these are the ideal world's (the defaults)."""
        return self == WorldConditions()

    @property
    def hole_normal_in_world(self) -> tuple[float, float, float]:
        """Unit normal of the plate's top (the hole's axis, pointing out of the plate), in {W}."""
        t, phi = self.hole_tilt, self.hole_tilt_direction
        return (math.sin(t) * math.cos(phi), math.sin(t) * math.sin(phi), math.cos(t))

    @property
    def hole_quat(self) -> tuple[float, float, float, float]:
        """Orientation of the plate (and {H}) in {W}, a unit quaternion (w, x, y, z).

        .. math::

            q_{WH} = q_{tilt} \\otimes q_z(\\psi), \\quad
            q_{tilt} = (\\cos\\tfrac{t}{2}, -\\sin\\tfrac{t}{2}\\sin\\phi,
            \\sin\\tfrac{t}{2}\\cos\\phi, 0), \\quad
            q_z(\\psi) = (\\cos\\tfrac{\\psi}{2}, 0, 0, \\sin\\tfrac{\\psi}{2})

        with t the tilt, phi its direction and psi the yaw: the hole turns about its own axis, then
        the plate tilts.
        """
        half, phi = 0.5 * self.hole_tilt, self.hole_tilt_direction
        s = math.sin(half)
        w, x, y = math.cos(half), -s * math.sin(phi), s * math.cos(phi)
        if self.hole_yaw == 0.0:
            return (w, x, y, 0.0)
        c, z = math.cos(0.5 * self.hole_yaw), math.sin(0.5 * self.hole_yaw)
        return (w * c, x * c + y * z, y * c - x * z, w * z)


#: Fields added after results were stored, with the default at which each is left out of stored
#: parameters and experiment hashes (so that every stored trial and sweep keeps reading the same),
#: by the dictionary they belong to: a scene's, a world's conditions, or the FSM's.
LATER_DEFAULTS: dict[str, dict[str, Any]] = {
    "scene": {"peg_shape": "round", "peg_size": None},
    "world": {"hole_yaw": 0.0},
    "fsm": {"surface_range": 0.015, "insert_stall_time": 1.0, "insert_backout_time": 0.3},
}


def without_later_defaults(parameters: dict[str, Any]) -> dict[str, Any]:
    """``parameters`` (a trial's or a sweep's, as JSON values) without :data:`LATER_DEFAULTS` at default.

    Reads ``parameters["scene"]``, ``parameters["fsm"]`` and ``parameters["conditions"]["world"]``
    where present, in place. The sensors' ``tau_bias_path`` is left out where there is no offset,
    which gives it nothing to do.
    The controller's ``latency_tuned`` and ``delay_prediction`` are left out where the readings
    have no delay, which gives them nothing to do (with a delay they change what a trial does, so
    they stay in).
    """
    scene, fsm = parameters.get("scene"), parameters.get("fsm")
    conditions = parameters.get("conditions")
    world = conditions.get("world") if isinstance(conditions, dict) else None
    for part, fields in (("scene", scene), ("world", world), ("fsm", fsm)):
        if isinstance(fields, dict):
            for name, default in LATER_DEFAULTS[part].items():
                if name in fields and fields[name] == default:
                    del fields[name]
    if isinstance(conditions, dict) and conditions.get("sensing", {}).get("delay") == 0.0:
        for name in ("latency_tuned", "delay_prediction"):
            conditions.get("model", {}).pop(name, None)
    if isinstance(conditions, dict) and conditions.get("sensing", {}).get("tau_bias") == 0.0:
        conditions["sensing"].pop("tau_bias_path", None)
    return parameters
