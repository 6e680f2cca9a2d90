"""The simulator: the only module that writes MuJoCo's MjData.

Each 1 ms step is ``mj_step1`` (positions and velocities, kinematics, forces that do not depend on
the control) -> read the :class:`~peg_search.sensing.Observation` -> the caller's control law ->
``ctrl`` -> ``mj_step2`` (actuation, constraint solve, integration). The law thus sees fresh
kinematics at no extra cost, and tau_ext is the joint-space constraint force of the previous solve,
as a joint torque sensor delivers it one sample late.

Divergence (a MuJoCo warning about bad accelerations, positions, velocities or controls, or a
non-finite state) raises :class:`~peg_search.errors.DivergenceError`.

Ground-truth accessors (:meth:`Simulator.contacts`, :meth:`Simulator.hole_position`) exist for
logging, metrics and tests; controllers and strategies never receive the simulator.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import mujoco
import numpy as np

from peg_search.errors import DivergenceError
from peg_search.frames import ARM_JOINTS, HOLE_FRAME, PEG_TIP_FRAME
from peg_search.model import Scene
from peg_search.sensing import Observation, SensorNoise

__all__ = ["ContactReport", "ControlLaw", "Simulator"]

#: A control law: the observation in, joint torques [N m] out.
ControlLaw = Callable[[Observation], np.ndarray]

_DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)


_last_warning: list[str] = [""]


def _keep_warning(message: str) -> None:
    """MuJoCo's warning handler: keep the text for the divergence reason instead of printing it."""
    _last_warning[0] = message.strip()


mujoco.set_mju_user_warning(_keep_warning)


class ContactReport(NamedTuple):
    """Contacts on the peg, from the simulator (ground truth, never seen by the robot).

    Attributes:
        position_in_world: Contact points [m], shape (n, 3).
        force_on_peg_in_world: Contact force the plate exerts on the peg [N], shape (n, 3).
        normal_on_peg_in_world: Unit contact normals pointing from the plate into the peg, (n, 3).
        distance: Signed distances; negative is penetration [m], shape (n,).
    """

    position_in_world: np.ndarray
    force_on_peg_in_world: np.ndarray
    normal_on_peg_in_world: np.ndarray
    distance: np.ndarray


class Simulator:
    """Owns the MuJoCo model and data of one scene.

    Args:
        scene: Compiled scene from :func:`peg_search.model.load_scene`.
        noise: Sensor noise on the observation.
        seed: Seed of the noise generator.
    """

    def __init__(self, scene: Scene, noise: SensorNoise | None = None, seed: int = 0) -> None:
        self.scene = scene
        self.model = scene.mj_model
        self._data = mujoco.MjData(self.model)
        self.noise = noise or SensorNoise()
        self._noisy = self.noise.active
        self._rng = np.random.default_rng(seed)
        model = self.model
        self._qpos_adr = np.array([model.jnt_qposadr[model.joint(n).id] for n in ARM_JOINTS])
        self._dof_adr = np.array([model.jnt_dofadr[model.joint(n).id] for n in ARM_JOINTS])
        if not (np.array_equal(self._qpos_adr, np.arange(7)) and np.array_equal(self._dof_adr, np.arange(7))):
            raise DivergenceError("the arm joints must be the model's first seven", 0.0)
        self.torque_limit = np.abs(model.actuator_ctrlrange[:, 1]).copy()
        self._peg_geom = model.geom("peg").id
        self._peg_site = model.site(PEG_TIP_FRAME).id
        self._hole_site = model.site(HOLE_FRAME).id
        self._force6 = np.zeros(6)
        # Read-only views of the sensed quantities, for the 1 kHz law (no copies per step).
        d = self._data
        self._views = (d.qpos[:7], d.qvel[:7], d.qfrc_constraint[:7])
        for view in self._views:
            view.flags.writeable = False
        self.last_observation: Observation | None = None

    @property
    def time(self) -> float:
        """Simulated time since the last reset [s]."""
        return float(self._data.time)

    @property
    def timestep(self) -> float:
        """Physics timestep [s]."""
        return float(self.model.opt.timestep)

    def reset(self, q: np.ndarray, seed: int | None = None) -> None:
        """Put the arm at rest at joint positions ``q`` [rad], time 0, no contact history.

        Args:
            q: Joint positions [rad].
            seed: Reseed the sensor noise (so a reused simulator repeats a trial exactly).
        """
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        mujoco.mj_resetData(self.model, self._data)
        self._data.qpos[:7] = q
        mujoco.mj_forward(self.model, self._data)

    def observe(self) -> Observation:
        """The proprioceptive observation of the current state (with noise if configured)."""
        d = self._data
        q, dq, tau_ext = d.qpos[:7].copy(), d.qvel[:7].copy(), d.qfrc_constraint[:7].copy()
        if self.noise.active:
            q, dq, tau_ext = self.noise.corrupt(q, dq, tau_ext, self._rng)
        for a in (q, dq, tau_ext):
            a.setflags(write=False)
        return Observation(float(d.time), q, dq, tau_ext)

    def step(self, law: ControlLaw) -> np.ndarray:
        """Advance one timestep under ``law``; returns the applied torque [N m].

        Without sensor noise the law gets live read-only views of q, dq and tau_ext, valid during
        the call (the observation is kept as :attr:`last_observation` until the next step).
        """
        m, d = self.model, self._data
        mujoco.mj_step1(m, d)
        if self._noisy:
            obs = self.observe()
        else:
            q, dq, tau_ext = self._views
            obs = Observation(d.time, q, dq, tau_ext)
        self.last_observation = obs
        tau = law(obs)
        d.ctrl[:] = tau
        mujoco.mj_step2(m, d)
        return tau

    def run(self, law: ControlLaw, n_steps: int) -> None:
        """Advance ``n_steps`` timesteps under ``law``, then check for divergence."""
        for _ in range(n_steps):
            self.step(law)
        self.check()

    def save_state(self) -> np.ndarray:
        """The full physics state (``mjSTATE_INTEGRATION``), to restore later."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self._data, state, spec)
        return state

    def restore_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`save_state` and recompute the derived quantities."""
        mujoco.mj_setState(self.model, self._data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(self.model, self._data)

    @property
    def n_contacts(self) -> int:
        """Number of active contacts."""
        return int(self._data.ncon)

    def step_bare(self, n_steps: int, controls: np.ndarray | None = None) -> None:
        """Advance with plain ``mj_step`` (for benchmarks): the controls held, or replayed.

        Args:
            n_steps: Number of steps.
            controls: Torques to apply at each step [N m], shape (n_steps, 7); None holds ``ctrl``.
        """
        m, d = self.model, self._data
        if controls is None:
            for _ in range(n_steps):
                mujoco.mj_step(m, d)
            return
        for i in range(n_steps):
            d.ctrl[:] = controls[i]
            mujoco.mj_step(m, d)

    def check(self) -> None:
        """Raise :class:`DivergenceError` if MuJoCo warned of divergence or the state is not finite."""
        d = self._data
        for warning in _DIVERGENCE_WARNINGS:
            if d.warning[warning].number > 0:
                detail = f" ({_last_warning[0]})" if _last_warning[0] else ""
                raise DivergenceError(f"MuJoCo warning {warning.name}{detail}", float(d.time))
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise DivergenceError("non-finite joint state", float(d.time))

    def render(self, renderer: mujoco.Renderer, camera: str) -> np.ndarray:
        """An RGB image of the current state from a named camera (reads MjData, writes nothing)."""
        renderer.update_scene(self._data, camera=camera)
        return renderer.render()

    def launch_viewer(self):
        """MuJoCo's passive interactive viewer on this simulation (needs a display)."""
        import mujoco.viewer

        return mujoco.viewer.launch_passive(self.model, self._data)

    # --- ground truth, for logging, metrics and tests only ------------------------------------

    def peg_pose(self, fresh: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """True pose of {P}: (position in {W} [m], rotation {P} to {W}).

        Args:
            fresh: Recompute the kinematics of the current state first (``mj_kinematics``); without
                it the pose is the one the last step started from (one step old, as logged).
        """
        d = self._data
        if fresh:
            mujoco.mj_kinematics(self.model, d)
        return d.site_xpos[self._peg_site].copy(), d.site_xmat[self._peg_site].reshape(3, 3).copy()

    def hole_position(self) -> np.ndarray:
        """True origin of {H} in {W} [m]."""
        return self._data.site_xpos[self._hole_site].copy()

    def contacts(self) -> ContactReport:
        """All contacts that involve the peg, with forces on the peg in {W}."""
        m, d = self.model, self._data
        rows = []
        for i in range(d.ncon):
            c = d.contact[i]
            if self._peg_geom not in (c.geom1, c.geom2):
                continue
            mujoco.mj_contactForce(m, d, i, self._force6)
            frame = c.frame.reshape(3, 3)  # rows: normal (from geom1 to geom2), tangents
            force = frame.T @ self._force6[:3]  # force on geom2 in world
            normal = frame[0].copy()
            if c.geom1 == self._peg_geom:  # normal points from the peg: flip to the plate's side
                force, normal = -force, -normal
            rows.append((c.pos.copy(), force, normal, c.dist))
        if not rows:
            empty = np.zeros((0, 3))
            return ContactReport(empty, empty.copy(), empty.copy(), np.zeros(0))
        pos, force, normal, dist = zip(*rows, strict=True)
        return ContactReport(np.array(pos), np.array(force), np.array(normal), np.array(dist))
