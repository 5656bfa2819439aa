"""The frozen Controller under the Planner: the policy record, its sidecar checks, and the
capture-safe driver that runs it on the locomotion core every Planner step.

A frozen policy has the exported signature forward(obs (N, D), history (N, H, D)) -> actions (N, A)
(`helom.rl.export`). `FrozenController` keeps the (N, H, D) observation history in a Warp array
updated by a kernel (no host-side ring index, so the update can be captured in a graph), and
`act()` is the one torch call of a Planner step: the network reads the core's o_t^c and the history
views and its output is copied into the core's action input (static tensors, as a CUDA graph
replay needs).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import torch
import warp as wp

from helom.envs.locomotion import LocomotionConfig, LocomotionCore
from kernels import rows as row_kernels


@dataclass
class FrozenPolicy:
    """A policy with the exported signature forward(obs (N, D), history (N, H, D)) -> actions (N, A)."""

    module: Any
    """TorchScript or nn.Module on the env's device, in eval mode."""
    obs_dim: int
    num_actions: int
    history_length: int
    info: dict = field(default_factory=dict)
    """The JSON sidecar ({"policy": ..., "env": ...}) when there is one, else {}."""
    source: str = ""
    """Where it was loaded from (for logs and the Planner's sidecar)."""


class FrozenController:
    """Runs `policy` on `core`: `push_history()` (Warp) then `act()` (torch) once per Planner step.

    `fresh` (N,) int marks worlds that started a new episode: their history restarts from the
    next observation (every frame = that observation), as the Controller's own training did.
    """

    def __init__(self, policy: FrozenPolicy, core: LocomotionCore) -> None:
        self.policy = policy
        self.core = core
        n, h, d = core.num_envs, int(policy.history_length), core.obs.nobs
        with wp.ScopedDevice(core.sim.device):
            self.history = wp.zeros((n, h, d), dtype=float)
            self.fresh = wp.ones(n, dtype=int)
        self.history_t = wp.to_torch(self.history)
        self.fresh_t = wp.to_torch(self.fresh)

    def push_history(self) -> None:
        """Append the core's current o_t^c (fresh worlds: fill), then clear `fresh`; Warp launches."""
        core = self.core
        wp.launch(
            row_kernels.history_push,
            dim=(core.num_envs, core.obs.nobs),
            inputs=[core.obs.obs, self.fresh],
            outputs=[self.history],
        )
        self.fresh.zero_()

    def act(self) -> None:
        """Joint actions of the frozen network into the core's action input (torch, static tensors)."""
        with torch.inference_mode():
            actions = self.policy.module(self.core.obs.obs_torch, self.history_t)
            self.core.action_in_t.copy_(actions)

    def warmup(self) -> None:
        """One network call whose result is dropped (lets TorchScript optimize before a graph capture)."""
        with torch.inference_mode():
            self.policy.module(self.core.obs.obs_torch, self.history_t)


def config_from_sidecar(cfg: LocomotionConfig, policy: FrozenPolicy) -> LocomotionConfig:
    """Takes the action mapping the controller was trained with from its sidecar (when it has one)."""
    env = policy.info.get("env", {}) if policy.info else {}
    updates = {k: float(env[k]) for k in ("action_scale", "action_clip") if k in env}
    return dataclasses.replace(cfg, **updates) if updates else cfg


_SIDECAR_KEYS = (
    "joint_names",
    "default_joint_pos",
    "action_scale",
    "action_clip",
    "observation",
    "obs_scale",
    "obs_clip",
    "control_rate_hz",
    "control_dt",
    "physics_substeps",
    "physics_dt",
    "kp",
    "kd",
    "command_layout",
    "command_default",
)
"""Controller sidecar fields that must equal the locomotion core's own `export_info()`."""


def _same(a: Any, b: Any) -> bool:
    """Equal JSON-like values, floats to 1e-6 (lists and tuples alike)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, bool | str) or isinstance(b, bool | str) or a is None or b is None:
        return a == b
    return abs(float(a) - float(b)) <= 1e-6 * max(1.0, abs(float(b)))


def check_controller(policy: FrozenPolicy, core: LocomotionCore) -> None:
    """Raise naming the field when the frozen controller does not fit the locomotion core it drives."""
    where = policy.source or "controller policy"
    if policy.obs_dim != core.obs.nobs or policy.num_actions != core.num_actions:
        raise ValueError(
            f"{where}: takes obs_dim={policy.obs_dim} and gives {policy.num_actions} actions, the Controller "
            f"task has {core.obs.nobs} observations and {core.num_actions} actions"
        )
    env = policy.info.get("env", {}) if policy.info else {}
    if not env:
        return
    ours = core.export_info()
    for key in _SIDECAR_KEYS:
        if key in env and key in ours and not _same(env[key], ours[key]):
            raise ValueError(
                f"{where}: sidecar env.{key} = {env[key]!r} differs from the Planner's Controller task "
                f"({ours[key]!r}): the controller was trained with another set-up"
            )
    h = env.get("history_length")
    if h is not None and int(h) != policy.history_length:
        raise ValueError(
            f"{where}: sidecar env.history_length {h} differs from the policy's history input "
            f"{policy.history_length}"
        )
