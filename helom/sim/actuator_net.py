"""A trained actuator network in place of PD in the batched simulator (the paper's hybrid, III-C.1).

The chosen joints get the torque of their network (helom/sim2real/actuator_net.py, Hwangbo et al.
2019); every other actuator keeps MuJoCo's native PD position servo. Nothing changes in the MJCF:
the network is a substep hook on a `BatchedSim`, so any task built on it sees it through the same
ctrl (targets) and actuator_force (now the network torque).

    sim = BatchedSim(SimConfig(nworld=4))
    net = attach_actuator_net(sim, ActuatorNetConfig("assets/actuator_nets/standin/actuator_net.npz"))

    env = ControllerEnv(cfg)                       # a task: attach after construction
    net = attach_actuator_net(env.sim, ActuatorNetConfig(path, joints="all"))

The network input is what helom.sim2real.actuator_net.torque_dataset trained it on: H samples
history_dt apart, newest first, of e = q_cmd - q and v = qd, with q_cmd the target held in ctrl.
As that module's replay hook (NetTorqueModel) the network is evaluated at every physics substep on a
ring of per-substep samples, every lag-th of them (lag = history_dt / timestep substeps: 4 for the
committed networks' 0.02 s at Daisy's 0.005 s), rather than holding one torque over a history
interval. A reset world's history restarts as if it had rested at its reset state (kernels say how
resets are detected); the env's Table IV kp / kd randomization no longer acts on the network joints
(their gains are switched to torque mode again after each reset).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import torch
import warp as wp

from helom.sim.actuator_config import JOINT_SETS, PerJoint
from helom.sim.actuator_hooks import (
    ServoActuators,
    daisy_actuators,
    install_substep_hook,
    per_joint,
)
from helom.sim.batched import BatchedSim
from kernels.actuator_net import (
    ActuatorNetWeights,
    actuator_history_kernel,
    actuator_net_latch_kernel,
    actuator_net_sample_kernel,
    actuator_torque_to_qfrc_kernel,
    launch_actuator_net,
)

FRONT_LEG_SOURCE = {"L1": "L3", "L2": "L4"}
"""joints='all': a front-leg joint uses the network of the same joint type of the middle leg on its
side, L1 (left front) that of L3 (left middle), L2 (right front) that of L4 (right middle). All legs
carry the same X-series modules; staying on one side keeps the joints' sign conventions (shoulder and
elbow ranges are mirrored between left and right legs)."""

_WEIGHT_KEYS = ("W1", "b1", "W2", "b2", "W3", "b3", "in_scale", "out_scale")


@dataclass
class ActuatorNetConfig:
    path: str | Path
    """The network weights (.npz written by helom.sim2real.actuator_net.save); its description
    (joint_names, history, history_dt, activation) is the .json beside it."""
    joints: str = "walking"
    """'walking': the joints named in the JSON (the committed networks: the walking legs L3..L6);
    'all': all 18 Daisy joints, the front legs borrowing networks as FRONT_LEG_SOURCE says."""
    torque_limit: PerJoint | None = None
    """Clip of the network torque, Nm, one value or per joint type ('base', 'shoulder', 'elbow');
    None: the actuator's forcerange in the MJCF (20 / 38 / 20 Nm on Daisy); <= 0: no clip."""

    def to_dict(self) -> dict:
        return {"path": str(self.path), "joints": self.joints, "torque_limit": self.torque_limit}


@dataclass
class ActuatorNetFile:
    """A trained network set as loaded and checked: one network per entry of joint_names."""

    path: Path
    joint_names: list[str]
    history: int
    history_dt: float
    weights: dict[str, np.ndarray]
    sha256: str

    @staticmethod
    def load(path: str | Path) -> ActuatorNetFile:
        path = Path(path)
        meta_path = path.with_suffix(".json")
        if not path.is_file():
            raise ValueError(f"ActuatorNetConfig.path: no network weights file {path}")
        if not meta_path.is_file():
            raise ValueError(
                f"ActuatorNetConfig.path: no {meta_path.name} beside {path} (joint_names, history)"
            )
        try:
            meta = json.loads(meta_path.read_text())
        except json.JSONDecodeError as e:
            raise ValueError(f"{meta_path}: not JSON ({e})") from e
        for key in ("joint_names", "history", "history_dt"):
            if key not in meta:
                raise ValueError(f"{meta_path}: no field {key!r}")
        if meta.get("activation", "softsign") != "softsign":
            raise ValueError(f"{meta_path}: activation {meta['activation']!r}; the kernels evaluate softsign")
        try:
            names, H, hdt = (
                [str(n) for n in meta["joint_names"]],
                int(meta["history"]),
                float(meta["history_dt"]),
            )
        except (TypeError, ValueError) as e:
            raise ValueError(
                f"{meta_path}: joint_names, history or history_dt of the wrong type ({e})"
            ) from e
        if not names or H < 1 or hdt <= 0:
            raise ValueError(f"{meta_path}: needs joint_names, history >= 1 and history_dt > 0")
        try:
            with np.load(path) as z:
                w = {k: np.asarray(z[k], np.float64) for k in z.files}
        except (OSError, ValueError) as e:
            raise ValueError(f"ActuatorNetConfig.path: {path} is not an .npz of weights ({e})") from e
        missing = [k for k in _WEIGHT_KEYS if k not in w]
        if missing:
            raise ValueError(f"{path}: no weight array(s) {missing}")
        J, n_in = len(names), 2 * H
        h1 = w["W1"].shape[1] if w["W1"].ndim == 3 else -1  # hidden widths are free; the rest must agree
        h2 = w["W2"].shape[1] if w["W2"].ndim == 3 else -1
        expected = {
            "W1": (J, h1, n_in),
            "b1": (J, h1),
            "W2": (J, h2, h1),
            "b2": (J, h2),
            "W3": (J, h2),
            "b3": (J,),
            "in_scale": (J, n_in),
            "out_scale": (J,),
        }
        for k, shape in expected.items():
            if w[k].shape != shape:
                raise ValueError(
                    f"{path}: {k} has shape {w[k].shape}, expected {shape} "
                    f"({J} joint_names and history {H} in {meta_path.name})"
                )
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        return ActuatorNetFile(path, names, H, hdt, {k: w[k] for k in _WEIGHT_KEYS}, digest)

    def record(self) -> dict:
        """What a run records about the network it used."""
        return {
            "joint_names": self.joint_names,
            "history": self.history,
            "history_dt": self.history_dt,
            "npz_sha256": self.sha256,
        }


def _servo_on_joint(mjm: mujoco.MjModel, joint: str, where: str) -> str:
    j = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_JOINT, joint)
    if j < 0:
        raise ValueError(f"{where}: joint {joint!r} is not in the model")
    for a in range(mjm.nu):
        if (
            mjm.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
            and mjm.actuator_trnid[a, 0] == j
            and mjm.actuator_biasprm[a, 1] != 0
        ):
            return mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
    raise ValueError(f"{where}: joint {joint!r} has no position servo actuator")


def _network_joints(mjm: mujoco.MjModel, net: ActuatorNetFile, joints: str) -> tuple[list[str], list[int]]:
    """(joint names driven by a network, index of each one's network in net.joint_names)."""
    meta = net.path.with_suffix(".json").name
    if joints == "walking":
        return list(net.joint_names), list(range(len(net.joint_names)))
    if joints != "all":
        raise ValueError(f"ActuatorNetConfig.joints: {joints!r}, expected one of {JOINT_SETS}")
    names, src = [], []
    for act in daisy_actuators(mjm):
        joint = mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_JOINT, mjm.actuator_trnid[_act_id(mjm, act), 0])
        leg, rest = joint.split("_", 1)
        source = joint if joint in net.joint_names else f"{FRONT_LEG_SOURCE.get(leg, leg)}_{rest}"
        if source not in net.joint_names:
            raise ValueError(
                f"ActuatorNetConfig.joints='all': {meta} has no network for {joint!r} (nor {source!r})"
            )
        names.append(joint)
        src.append(net.joint_names.index(source))
    return names, src


def _act_id(mjm: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_ACTUATOR, name)


class ActuatorNetHook:
    """State and network buffers on one BatchedSim; `hook()` is its substep hook (Warp launches only:
    it is captured into the CUDA graph with the physics substeps)."""

    def __init__(self, sim: BatchedSim, cfg: ActuatorNetConfig):
        self.sim, self.cfg = sim, cfg
        self.net = net = ActuatorNetFile.load(cfg.path)
        mjm, nw = sim.mjm, sim.nworld
        h = float(mjm.opt.timestep)
        lag = net.history_dt / h
        if abs(lag - round(lag)) > 1e-6 or round(lag) < 1:
            raise ValueError(
                f"{net.path.with_suffix('.json')}: history_dt {net.history_dt} s is not a whole number of "
                f"physics substeps ({h} s)"
            )
        self.lag = int(round(lag))
        where = f"{net.path.with_suffix('.json').name} joint_names"
        self.joint_names, self.net_index = _network_joints(mjm, net, cfg.joints)
        self.names = [_servo_on_joint(mjm, j, where) for j in self.joint_names]
        self.actuators = ServoActuators.resolve(sim, self.names, "actuator net")
        act = self.actuators.act_id
        n, H = len(self.names), net.history

        if cfg.torque_limit is None:
            lim = np.where(
                mjm.actuator_forcelimited[act] > 0, np.abs(mjm.actuator_forcerange[act]).max(axis=1), 0.0
            ).astype(np.float32)
        else:
            lim = per_joint(cfg.torque_limit, self.joint_names, "ActuatorNetConfig.torque_limit")
        self.torque_limit = lim
        # targets clipped as the position servo clips its ctrl, so an action means the same under both
        limited = mjm.actuator_ctrllimited[act] > 0
        nominal = mjm.actuator_ctrlrange[act].astype(np.float32)
        target_range = np.where(limited[:, None], nominal, np.array([1.0, -1.0], np.float32))
        ring = self.lag * (H - 1) + 1
        with wp.ScopedDevice(sim.device):
            self.weights = ActuatorNetWeights.from_numpy([net.weights])
            self.w_net_id = wp.array(np.asarray(self.net_index, np.int32), dtype=int)
            self.w_act_id = wp.array(act, dtype=int)
            self.w_qposadr = wp.array(self.actuators.qposadr, dtype=int)
            self.w_dofadr = wp.array(self.actuators.dofadr, dtype=int)
            self.w_target_range = wp.array(target_range, dtype=float)
            self.w_torque_limit = wp.array(lim[None], dtype=float)
            self.w_unused_gain = wp.zeros((1, n), dtype=float)  # the PD branch of the kernel (net id -1)
            self.target = wp.zeros((nw, n), dtype=float)
            self.torque = wp.zeros((nw, n), dtype=float)
            self.ring = wp.zeros((nw, n, 2 * ring), dtype=float)
            self.history = wp.zeros((nw, n, 2 * H), dtype=float)
            self.hidden = wp.zeros((nw, n, self.weights.hidden), dtype=float)
        self.ctrlrange_nominal = self.actuators.widen_ctrlrange(sim)
        self.t = {k: wp.to_torch(getattr(self, k)) for k in ("target", "torque", "ring", "history")}
        self._start_from_current_state(target_range)

    def _start_from_current_state(self, target_range: np.ndarray) -> None:
        """Fill the history as if the worlds had rested in their current state (once, at attach)."""
        dev = self.sim.torch_device
        act = torch.as_tensor(self.actuators.act_id, device=dev)
        lo, hi = (torch.as_tensor(target_range[:, k], device=dev) for k in (0, 1))
        tgt = self.sim.t.ctrl[:, act]
        tgt = torch.where(lo <= hi, torch.maximum(torch.minimum(tgt, hi), lo), tgt)
        q = self.sim.t.qpos[:, torch.as_tensor(self.actuators.qposadr, device=dev)]
        v = self.sim.t.qvel[:, torch.as_tensor(self.actuators.dofadr, device=dev)]
        L = self.t["ring"].shape[2] // 2
        self.t["target"].copy_(tgt)
        self.t["ring"][:, :, :L] = (tgt - q)[:, :, None]
        self.t["ring"][:, :, L:] = v[:, :, None]

    def hook(self) -> None:
        sim = self.sim
        d, m = sim.d, sim.m
        dim = (sim.nworld, len(self.names))
        wp.launch(
            actuator_net_latch_kernel,
            dim=dim,
            inputs=[
                self.w_act_id,
                self.w_qposadr,
                self.w_dofadr,
                self.w_target_range,
                d.qpos,
                d.qvel,
                d.qacc_warmstart,
                d.ctrl,
                self.torque,
                m.actuator_biasprm,
            ],
            outputs=[self.target, self.ring, m.actuator_gainprm, m.actuator_biasprm],
            device=sim.device,
        )
        wp.launch(
            actuator_history_kernel,
            dim=dim,
            inputs=[self.w_qposadr, self.w_dofadr, d.qpos, d.qvel, self.target, self.ring],
            outputs=[self.ring],
            device=sim.device,
        )
        wp.launch(
            actuator_net_sample_kernel,
            dim=dim,
            inputs=[self.lag, self.ring],
            outputs=[self.history],
            device=sim.device,
        )
        launch_actuator_net(
            self.weights,
            self.w_net_id,
            self.w_unused_gain,
            self.w_unused_gain,
            self.w_torque_limit,
            self.history,
            self.hidden,
            self.torque,
        )
        # a scatter by index: the torques go to their actuators' ctrl (torque mode)
        wp.launch(
            actuator_torque_to_qfrc_kernel,
            dim=dim,
            inputs=[self.w_act_id, self.torque],
            outputs=[d.ctrl],
            device=sim.device,
        )

    def record(self) -> dict:
        """The config and the network facts, for a run's saved env config."""
        return {**self.cfg.to_dict(), **self.net.record(), "network_joints": self.joint_names}


def attach_actuator_net(sim: BatchedSim, cfg: ActuatorNetConfig) -> ActuatorNetHook:
    """Give the configured joints of `sim` their network torque; returns the hook's state.

    Installs the substep hook (first in the list) and invalidates the captured graph. The actuators
    switch to torque mode at the first substep. A task that captures its own graph around
    sim._substeps (ControllerEnv on a GPU) must be attached before its first step."""
    hook = ActuatorNetHook(sim, cfg)
    install_substep_hook(sim, hook.hook, hook.actuators)
    return hook
