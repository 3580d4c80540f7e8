"""The MuJoCo simulator of one execution: reset, step one sampling interval, read, render.

A node steps it in real time (one ``step`` per 1/60 s tick, ``render`` at the camera rate);
the dataset generator steps it as fast as it can. The hidden parameters of the execution
(mechanics variation, tension disturbance) live inside and never leave through ``SimState``
except as ``applied_tension_n``, which a recorder of nominal data must not publish.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco picks its GL backend: offscreen rendering

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from spirob_description import NominalMechanics, RobotDescription, default_robot
from spirob_description.camera import CameraCalibration

from .mjcf import CAMERA_NAME, MjcfOptions, build_mjcf
from .scenarios import NOMINAL, HiddenParameters, ScenarioConfig


@dataclass(frozen=True)
class SimState:
    """What the simulator measures at time ``t_s`` (after the last step).

    Shapes: n joints, M markers; positions in the base frame (m), angles rad.
    """

    t_s: float
    q: np.ndarray  # (n,)
    qdot: np.ndarray  # (n,)
    tendon_length_m: np.ndarray  # (2,)
    tendon_velocity_mps: np.ndarray  # (2,)
    command_tension_n: np.ndarray  # (2,) nominal command in force over the last interval
    applied_tension_n: np.ndarray  # (2,) what the cables really pulled (command + hidden disturbance)
    marker_xy_m: np.ndarray  # (M, 2), order of robot.marker_links
    link_centers_m: np.ndarray  # (n, 2)


_SETTLED: dict[tuple, np.ndarray] = {}


class Simulator:
    """One simulated SpiRob with the hidden parameters of one execution.

    Args:
        scenario: what varies (default: nominal mechanics, no disturbance).
        seed: draws the hidden parameters and the disturbance sequence; the same seed gives
            the same execution, bit for bit.
        robot, mechanics, camera: the description (defaults: the packaged ones).
        options: MJCF numerics; the timestep follows ``scenario.substeps``.
    """

    def __init__(self, scenario: ScenarioConfig | None = None, seed: int = 0, *,
                 robot: RobotDescription | None = None, mechanics: NominalMechanics | None = None,
                 camera: CameraCalibration | None = None, options: MjcfOptions | None = None) -> None:
        self.scenario = scenario or NOMINAL
        self.robot = robot or default_robot()
        self.mechanics = mechanics or NominalMechanics.load()
        self.camera = camera or CameraCalibration.load()
        self.dt = self.scenario.dt_s
        self.substeps = int(self.scenario.substeps)
        base = options or MjcfOptions()
        self.options = MjcfOptions(**{**base.__dict__, "timestep_s": self.dt / self.substeps})
        self.model = mujoco.MjModel.from_xml_string(
            build_mjcf(self.robot, self.mechanics, self.camera, self.options))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._hinge_q = np.array([m.joint(nm).qposadr[0] for nm in self.robot.joint_names])
        self._hinge_v = np.array([m.joint(nm).dofadr[0] for nm in self.robot.joint_names])
        self._link_body = np.array([m.body(f"link_{i + 1}").id for i in range(self.robot.n_joints)])
        self._marker_site = np.array([m.site(f"marker_{i}").id for i in self.robot.marker_links])
        self._tendon = np.array([m.tendon(f"tendon_{k + 1}").id for k in range(2)])
        self._actuator = np.array([m.actuator(f"tension_{k + 1}").id for k in range(2)])
        seq = np.random.SeedSequence(int(seed))
        hidden_seq, disturbance_seq = seq.spawn(2)
        self.seed = int(seed)
        self.hidden: HiddenParameters = self.scenario.sample_hidden(
            np.random.default_rng(hidden_seq), self.robot, self.mechanics)
        self._apply_hidden()
        self._disturbance_rng = np.random.default_rng(disturbance_seq)
        self._disturbance = np.zeros(2)
        self._command = np.full(2, self.mechanics.pretension_n)
        self._renderer: mujoco.Renderer | None = None
        self.reset()

    # --- set-up -----------------------------------------------------------------------
    def _apply_hidden(self) -> None:
        h, m = self.hidden, self.model
        m.dof_frictionloss[self._hinge_v] = h.joint_frictionloss_nm
        m.dof_damping[self._hinge_v] = h.joint_damping_nms_per_rad
        m.tendon_frictionloss[self._tendon] = h.tendon_frictionloss_n

    def _settle_key(self, q0: np.ndarray, tensions: np.ndarray, settle_s: float) -> tuple:
        h = self.hidden
        return (self.model.nq, q0.tobytes(), tensions.tobytes(), float(settle_s), self.dt, self.substeps,
                h.joint_frictionloss_nm.tobytes(), h.joint_damping_nms_per_rad.tobytes(),
                h.tendon_frictionloss_n.tobytes(), self.mechanics, self.options)

    def reset(self, q0=None, settle_tensions=None, settle_s: float | None = None) -> SimState:
        """Start an execution at t = 0: joints at ``q0`` (default scenario.q0_rad), then settle
        for ``settle_s`` (default scenario.settle_s) under ``settle_tensions`` (default
        pretension) without disturbance, so the links rest on the floor (and, with a long
        settle under a curling tension, the robot starts curled). Settled states are cached
        per process: repeats with the same mechanics share them exactly."""
        n = self.robot.n_joints
        q0 = np.full(n, self.scenario.q0_rad) if q0 is None else self._check_vector(q0, n, "q0")
        if np.any(q0 < self.robot.lower) or np.any(q0 > self.robot.upper):
            raise ValueError(f"q0 outside the joint limits: {np.round(q0, 4).tolist()}")
        tensions = (np.full(2, self.mechanics.pretension_n) if settle_tensions is None
                    else self.check_tensions(settle_tensions))
        settle_s = self.scenario.settle_s if settle_s is None else float(settle_s)
        if not settle_s >= 0:
            raise ValueError(f"settle_s must be >= 0, got {settle_s}")
        key = self._settle_key(q0, tensions, settle_s)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        spec = mujoco.mjtState.mjSTATE_PHYSICS
        if key not in _SETTLED:
            d.qpos[self._hinge_q] = q0
            d.ctrl[self._actuator] = tensions
            n_steps = int(round(settle_s / self.options.timestep_s))
            if n_steps:
                mujoco.mj_step(m, d, nstep=n_steps)
            d.qvel[:] = 0.0  # start each recording at rest
            state = np.empty(mujoco.mj_stateSize(m, spec))
            mujoco.mj_getState(m, d, state, spec)
            _SETTLED[key] = state
            mujoco.mj_resetData(m, d)  # so a fresh and a cached start are bit-identical (warm start)
        mujoco.mj_setState(m, d, _SETTLED[key], spec)
        d.time = 0.0
        d.ctrl[self._actuator] = tensions
        mujoco.mj_forward(m, d)
        self._command = tensions.copy()
        dist = self.scenario.disturbance
        sigma = dist.sigma_n if dist is not None else 0.0
        self._disturbance = sigma * self._disturbance_rng.standard_normal(2)  # stationary start
        self._check_finite()
        return self.state

    def set_joint_state(self, q, qdot, limit_tolerance_rad: float = 0.01) -> SimState:
        """Place the robot mid-execution at joint angles ``q`` with rates ``qdot`` (23 each): the
        hinges jump there, every other coordinate (the links' lift off the floor), the time, the
        command and the disturbance stay. What the robot then does from a state no recording
        holds (a forecaster's own rollout state) is the simulator's answer. ``q`` may lie past a
        joint limit by ``limit_tolerance_rad`` (the simulated limits are soft), not farther."""
        n = self.robot.n_joints
        q, qdot = self._check_vector(q, n, "q"), self._check_vector(qdot, n, "qdot")
        outside = (q < self.robot.lower - limit_tolerance_rad) | (q > self.robot.upper + limit_tolerance_rad)
        if outside.any():
            raise ValueError(f"q lies past the joint limits by more than {limit_tolerance_rad} rad at joints "
                             f"{np.flatnonzero(outside).tolist()}: {np.round(q[outside], 4).tolist()}")
        self.data.qpos[self._hinge_q] = q
        self.data.qvel[self._hinge_v] = qdot
        mujoco.mj_forward(self.model, self.data)
        self._check_finite()
        return self.state

    # --- stepping ---------------------------------------------------------------------
    @staticmethod
    def _check_vector(values, size: int, what: str) -> np.ndarray:
        arr = np.asarray(values, dtype=float)
        if arr.shape != (size,):
            raise ValueError(f"{what} must have shape ({size},), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{what} must be finite, got {arr.tolist()}")
        return arr

    def check_tensions(self, tensions) -> np.ndarray:
        """Two finite tensions in [0, tension_max_n] (N), or a ValueError that shows them."""
        arr = self._check_vector(tensions, 2, "tensions")
        if np.any(arr < 0) or np.any(arr > self.mechanics.tension_max_n):
            raise ValueError(f"tensions must lie in [0, {self.mechanics.tension_max_n}] N (cables only pull), "
                             f"got {arr.tolist()}")
        return arr

    def step(self, tensions) -> SimState:
        """Hold the nominal ``tensions`` (N) for one sampling interval and return the state at
        its end. The hidden disturbance (if any) is added to what the cables pull; a pull-only
        cable and a saturating motor keep the result in [0, tension_max_n]."""
        command = self.check_tensions(tensions)
        applied = np.clip(command + self._disturbance, 0.0, self.mechanics.tension_max_n)
        self.data.ctrl[self._actuator] = applied
        mujoco.mj_step(self.model, self.data, nstep=self.substeps)
        self._command = command
        self._advance_disturbance()
        self._check_finite()
        return self.state

    def _advance_disturbance(self) -> None:
        dist = self.scenario.disturbance
        if dist is None or dist.sigma_n == 0.0:
            return
        a = math.exp(-self.dt / dist.correlation_time_s)
        noise = self._disturbance_rng.standard_normal(2)
        self._disturbance = a * self._disturbance + dist.sigma_n * math.sqrt(1.0 - a * a) * noise

    def _check_finite(self) -> None:
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            raise FloatingPointError(f"simulation diverged at t = {self.data.time:.4f} s (seed {self.seed})")

    # --- reading ----------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def state(self) -> SimState:
        d = self.data
        return SimState(
            t_s=float(d.time),
            q=d.qpos[self._hinge_q].copy(),
            qdot=d.qvel[self._hinge_v].copy(),
            tendon_length_m=d.ten_length[self._tendon].copy(),
            tendon_velocity_mps=d.ten_velocity[self._tendon].copy(),
            command_tension_n=self._command.copy(),
            applied_tension_n=d.actuator_force[self._actuator].copy(),
            marker_xy_m=d.site_xpos[self._marker_site, :2].copy(),
            link_centers_m=d.xipos[self._link_body, :2].copy(),
        )

    def render(self) -> np.ndarray:
        """The top-down camera image (H, W, 3) uint8 with exactly the CameraCalibration
        (needs an OpenGL context: MUJOCO_GL=egl offscreen)."""
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.camera.height_px, self.camera.width_px)
        self._renderer.update_scene(self.data, camera=CAMERA_NAME)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> "Simulator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
