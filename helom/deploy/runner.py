"""Deployed Controller: exported TorchScript policy + sidecar driving a plain-MuJoCo robot (no Warp).

Each control step (1 / control_rate_hz s), exactly as in training:
    o_t     = ObservationBuilder(d, a_{t-1}, u_cmd)     (after a reset: every history slot := o_0)
    history = [o_{t-H+1}, ..., o_t]                      (oldest first)
    a_t     = clip(policy(o_t, history), +-action_clip)  (a_{t-1} := a_t, zero after a reset)
    ctrl    = default_joint_pos + action_scale * a_t     (on each joint's actuator)
    then `physics_substeps` mj_steps with ctrl held.
`DeployedController.act` is what a robot's computer runs (state in, joint targets out);
`step` adds the simulated physics; `run_episode` drives a whole rollout and logs it.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import torch

from helom.deploy.observation import ObservationBuilder, projected_gravity, quat_rotate_inv
from helom.deploy.sidecar import Sidecar, SidecarError, joint_actuators, read_sidecar

Policy = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]
"""forward(obs (1, D), history (1, H, D) or (1, H * D)) -> action (1, nj)."""


def load_policy(path: str | Path) -> torch.jit.ScriptModule:
    """Load a TorchScript policy on the CPU in eval mode."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: policy file not found")
    try:
        with warnings.catch_warnings():
            # torch.jit is deprecated for torch.export, but TorchScript is what robot runtimes load
            warnings.simplefilter("ignore", DeprecationWarning)
            module = torch.jit.load(str(path), map_location="cpu")
    except RuntimeError as e:
        raise ValueError(f"{path}: not a TorchScript module ({e})") from e
    return module.eval()


def check_model_matches(
    mjm: mujoco.MjModel, sidecar: Sidecar, actuator_id: np.ndarray, atol: float = 1e-6
) -> None:
    """Raise SidecarError when the model's timestep or nominal PD gains differ from training's."""
    if abs(mjm.opt.timestep - sidecar.physics_dt) > 1e-9:
        raise SidecarError(
            f"model timestep {mjm.opt.timestep} s differs from the sidecar's physics_dt "
            f"{sidecar.physics_dt} s"
        )
    for name, got, want in (
        ("kp", mjm.actuator_gainprm[actuator_id, 0], sidecar.kp),
        ("kp (bias)", -mjm.actuator_biasprm[actuator_id, 1], sidecar.kp),
        ("kd", -mjm.actuator_biasprm[actuator_id, 2], sidecar.kd),
    ):
        want = np.broadcast_to(np.asarray(want, dtype=np.float64), got.shape)
        if not np.allclose(got, want, rtol=0, atol=atol):
            bad = int(np.argmax(np.abs(got - want)))
            raise SidecarError(
                f"model actuator of joint {sidecar.joint_names[bad]!r}: {name} {got[bad]} differs from "
                f"the sidecar's {want[bad]} (pass check_model=False to run anyway)"
            )


class DeployedController:
    """Policy + sidecar + observation history + previous action for one robot described by `mjm`."""

    def __init__(
        self, mjm: mujoco.MjModel, policy: Policy, sidecar: Sidecar, *, check_model: bool = True
    ) -> None:
        self.mjm = mjm
        self.policy = policy
        self.sidecar = sidecar
        self.builder = ObservationBuilder(mjm, sidecar)
        self.actuator_id = joint_actuators(mjm, sidecar.joint_names)
        if check_model:
            check_model_matches(mjm, sidecar, self.actuator_id)
        self.action_clip = float(sidecar.action_clip)
        self.obs_dim = sidecar.obs_dim
        self.num_actions = sidecar.num_joints
        self.history_length = sidecar.history_length
        self._flat_history = sidecar.history_input == "flat"
        self._hist = np.zeros((self.history_length, self.obs_dim), dtype=np.float32)
        self._head = self.history_length - 1  # slot of the newest frame
        self.reset()

    @classmethod
    def from_files(
        cls,
        mjm: mujoco.MjModel,
        policy_path: str | Path,
        sidecar_path: str | Path | None = None,
        *,
        check_model: bool = True,
    ) -> DeployedController:
        """Load `policy_path` (TorchScript) and its sidecar (default: same name with .json)."""
        policy_path = Path(policy_path)
        sidecar_path = policy_path.with_suffix(".json") if sidecar_path is None else Path(sidecar_path)
        return cls(mjm, load_policy(policy_path), read_sidecar(sidecar_path), check_model=check_model)

    # ---- state ------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Start of an episode: a_{t-1} = 0, and the next observation fills every history slot."""
        self.last_action = np.zeros(self.num_actions, dtype=np.float64)
        self.last_obs: np.ndarray | None = None
        self._fresh = True

    def history(self) -> np.ndarray:
        """(H, D) float32 copy of the history, oldest first (row -1 is the newest observation)."""
        order = (np.arange(self.history_length) + self._head + 1) % self.history_length
        return self._hist[order].copy()

    def observe(self, d: mujoco.MjData, command: np.ndarray) -> np.ndarray:
        """Compute o_t from `d`, a_{t-1} and `command`, and push it into the history; returns o_t."""
        obs = self.builder.build(d, self.last_action, command)
        if self._fresh:
            self._hist[:] = obs
            self._head = self.history_length - 1
            self._fresh = False
        else:
            self._head = (self._head + 1) % self.history_length
            self._hist[self._head] = obs
        self.last_obs = obs
        return obs

    # ---- control ----------------------------------------------------------------------------------
    def policy_action(self, obs: np.ndarray, history: np.ndarray) -> np.ndarray:
        """Raw policy output (nj,) float64 for o_t (D,) and its history (H, D)."""
        obs_t = torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32)).reshape(1, self.obs_dim)
        hist_t = torch.from_numpy(np.ascontiguousarray(history, dtype=np.float32))
        hist_t = hist_t.reshape(1, -1) if self._flat_history else hist_t.reshape(1, *history.shape)
        with torch.inference_mode():
            out = self.policy(obs_t, hist_t)
        if not isinstance(out, torch.Tensor) or out.numel() != self.num_actions:
            shape = tuple(out.shape) if isinstance(out, torch.Tensor) else type(out).__name__
            raise ValueError(f"policy returned {shape}, expected (1, {self.num_actions}) actions")
        action = out.detach().reshape(-1).double().numpy()
        if not np.isfinite(action).all():
            raise FloatingPointError(f"policy returned non-finite actions {action}")
        return action

    def act(self, d: mujoco.MjData, command: np.ndarray) -> np.ndarray:
        """One control decision: observe, run the policy, write the joint targets into `d.ctrl`.

        Returns the clipped action a_t (nj,). Only the joints' actuators are written.
        """
        obs = self.observe(d, command)
        raw = self.policy_action(obs, self.history())
        action = np.clip(raw, -self.action_clip, self.action_clip)
        d.ctrl[self.actuator_id] = self.sidecar.joint_targets(action)
        self.last_action = action
        return action

    def step(self, d: mujoco.MjData, command: np.ndarray) -> np.ndarray:
        """`act`, then `physics_substeps` mj_steps; returns the clipped action."""
        action = self.act(d, command)
        for _ in range(self.sidecar.physics_substeps):
            mujoco.mj_step(self.mjm, d)
        return action


# ---------------------------------------------------------------------------------------------
# Episodes


@dataclass
class EpisodeLog:
    """A rollout at the control rate. States have T + 1 rows (t_0 .. t_T), per-step data T rows."""

    time: np.ndarray
    """(T + 1,) s."""
    qpos: np.ndarray
    """(T + 1, nq) full state, e.g. for `helom.render.render_rollout`."""
    base_pos: np.ndarray
    """(T + 1, 3) world position of the base free joint."""
    base_quat: np.ndarray
    """(T + 1, 4) base orientation (w, x, y, z)."""
    base_lin_vel: np.ndarray
    """(T + 1, 3) base linear velocity in the base frame."""
    base_ang_vel: np.ndarray
    """(T + 1, 3) base angular velocity in the base frame."""
    feet_pos: np.ndarray
    """(T + 1, nfoot, 3) world positions of the sidecar's foot sites."""
    commands: np.ndarray
    """(T, ncmd) command of each control step."""
    actions: np.ndarray
    """(T, nj) clipped action of each control step."""
    obs: np.ndarray
    """(T, D) observation fed to the policy at each control step."""
    fell: bool
    """The base went below `min_base_height` or tilted past `max_gravity_xy` (training's termination)."""
    fall_step: int
    """First state index that met the fall condition, -1 if none."""

    def forward_distance(self) -> float:
        """Displacement of the base along its initial heading (m)."""
        w, x, y, z = self.base_quat[0]
        yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        delta = self.base_pos[-1, :2] - self.base_pos[0, :2]
        return float(delta @ np.array([np.cos(yaw), np.sin(yaw)]))


CommandFn = Callable[[float], np.ndarray]
"""t (s since the start) -> command (ncmd,)."""


def _as_command_fn(command_fn: CommandFn | np.ndarray | None, sidecar: Sidecar) -> CommandFn:
    if command_fn is None:
        fixed = np.asarray(sidecar.command_default, dtype=np.float64)
        return lambda t: fixed
    if callable(command_fn):
        return command_fn
    fixed = np.asarray(command_fn, dtype=np.float64)
    return lambda t: fixed


def run_episode(
    mjm: mujoco.MjModel,
    policy: Policy | str | Path,
    sidecar: Sidecar | str | Path,
    command_fn: CommandFn | np.ndarray | None,
    seconds: float,
    *,
    data: mujoco.MjData | None = None,
    keyframe: str = "home",
    check_model: bool = True,
    stop_on_fall: bool = False,
    min_base_height: float = 0.1,
    max_gravity_xy: float = 0.8,
) -> EpisodeLog:
    """Run the deployed policy for `seconds` from `data` (default: a fresh MjData at `keyframe`).

    command_fn(t) gives the command at each control step (an array: constant; None: the sidecar's
    neutral command_default). Returns the `EpisodeLog`.
    """
    if not isinstance(sidecar, Sidecar):
        sidecar = read_sidecar(sidecar)
    if isinstance(policy, str | Path):
        policy = load_policy(policy)
    ctrl = DeployedController(mjm, policy, sidecar, check_model=check_model)
    command_fn = _as_command_fn(command_fn, sidecar)
    d = data
    if d is None:
        d = mujoco.MjData(mjm)
        kid = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_KEY, keyframe)
        if kid >= 0:
            mujoco.mj_resetDataKeyframe(mjm, d, kid)
    mujoco.mj_forward(mjm, d)

    b = ctrl.builder
    qa, va = b.base_qposadr, b.base_dofadr
    sites = [mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_SITE, s) for s in sidecar.foot_sites]
    if min(sites) < 0:
        raise SidecarError(f"sidecar foot_sites {sidecar.foot_sites}: not all are sites of the model")
    nsteps = int(round(seconds * sidecar.control_rate_hz))
    states: dict[str, list] = {k: [] for k in ("time", "qpos", "pos", "quat", "v", "w", "feet")}
    commands, actions, observations = [], [], []
    fall_step = -1
    t0 = float(d.time)

    def record() -> bool:
        mujoco.mj_kinematics(mjm, d)  # site_xpos of the current qpos (mj_step leaves them one step old)
        q = d.qpos[qa + 3 : qa + 7] / np.linalg.norm(d.qpos[qa + 3 : qa + 7])
        states["time"].append(d.time - t0)
        states["qpos"].append(d.qpos.copy())
        states["pos"].append(d.qpos[qa : qa + 3].copy())
        states["quat"].append(q)
        states["v"].append(quat_rotate_inv(q, d.qvel[va : va + 3]))
        states["w"].append(d.qvel[va + 3 : va + 6].copy())
        states["feet"].append(d.site_xpos[sites].copy())
        g = projected_gravity(q)
        return bool(d.qpos[qa + 2] < min_base_height or np.hypot(g[0], g[1]) > max_gravity_xy)

    fallen = record()
    fall_step = 0 if fallen else -1
    for k in range(nsteps):
        if fallen and stop_on_fall:
            break
        command = np.asarray(command_fn(k * sidecar.control_dt), dtype=np.float64)
        actions.append(ctrl.step(d, command))
        commands.append(command.copy())
        observations.append(ctrl.last_obs.copy())
        if record() and fall_step < 0:
            fallen, fall_step = True, k + 1

    return EpisodeLog(
        time=np.asarray(states["time"]),
        qpos=np.asarray(states["qpos"]),
        base_pos=np.asarray(states["pos"]),
        base_quat=np.asarray(states["quat"]),
        base_lin_vel=np.asarray(states["v"]),
        base_ang_vel=np.asarray(states["w"]),
        feet_pos=np.asarray(states["feet"]),
        commands=np.asarray(commands).reshape(-1, len(sidecar.command_layout)),
        actions=np.asarray(actions).reshape(-1, sidecar.num_joints),
        obs=np.asarray(observations, dtype=np.float32).reshape(-1, sidecar.obs_dim),
        fell=fall_step >= 0,
        fall_step=fall_step,
    )
