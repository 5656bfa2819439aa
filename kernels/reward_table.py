"""Reward terms as one table per task, and the one weighted sum.

A task lists each reward term once, as a `RewardTerm` entry: its logged name, its kernel, its weight,
the inputs the kernel reads and the group (critic) it counts in. `RewardTable` derives everything
else from that list: the column order of the `terms` and `episode_sum` buffers, the weight and dt
vectors, the launches, the group columns and the logged names. Adding a term is one kernel and one
entry (tests/kernels/test_reward_table.py adds one that way).

Term kernel contract: launch (nworld,); parameters, in order, are the entry's `inputs` (grouped as
mujoco_warp does: `# Model:`, `# Data in:`, `# In:`), `term_col: int`, the entry's `outputs` and
`terms_out: wp.array2d[float]`; the kernel writes its *unweighted* value to terms_out[w, term_col].
Each input / output is named as the kernel parameter it fills (without its `_in` / `_out` suffix),
which `RewardTable` checks, so an entry cannot feed qvel where the kernel reads qpos.

CUDA graphs: every buffer is allocated once in `RewardTable.__init__` and never rebound, and
`compute` is a fixed sequence of launches (one per active term, then `reward_sum`), so a task can
capture it. The sum: reward = sum_k weight_k * dt_k * term_k (clipped at 0 with `only_positive`),
group_reward[:, g] = the same sum over the terms of group g, episode_sum += weight_k * dt_k * term_k.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch
import warp as wp

wp.set_module_options({"enable_backward": False})


@dataclasses.dataclass(frozen=True)
class RewardTerm:
    """One reward term: everything the sum, the launches and the logs need (module doc)."""

    name: str
    """Logged name and column label (training logs, the figures and the ledger read it)."""
    kernel: Any
    """The `@wp.kernel` writing the unweighted term (module doc for its parameters)."""
    weight: float | str
    """The weight (without dt), or the name of the reward config's field that holds it."""
    inputs: tuple[str, ...]
    """What the kernel reads, in parameter order: names bound by the task's step data, the task's
    constants or its reward config's fields (bools passed as 0/1)."""
    group: str = "total"
    """The reward column (one critic each) the term counts in; columns follow first appearance."""
    outputs: tuple[str, ...] = ()
    """Task buffers the kernel writes besides its column (e.g. the previous joint velocity)."""
    times_dt: bool | str = True
    """Multiply the weight by the config's `dt` (or the name of the config's bool field saying so)."""
    active: bool | str = True
    """Whether the term is computed (or the name of a config bool field); inactive: column and
    weight stay 0, no launch (an ablation switch)."""


def _flag(cfg: Any, value: bool | str, owner: str, term: str, what: str) -> bool:
    if isinstance(value, str):
        if not hasattr(cfg, value):
            raise ValueError(
                f"{owner} {term}: {what} names {type(cfg).__name__}.{value}, which does not exist"
            )
        return bool(getattr(cfg, value))
    return bool(value)


def term_weights(table: Sequence[RewardTerm], cfg: Any, owner: str = "reward table") -> np.ndarray:
    """The weights (without dt) in table order, float32; 0 for inactive terms."""
    out = np.zeros(len(table), np.float32)
    for k, t in enumerate(table):
        if not _flag(cfg, t.active, owner, t.name, "active"):
            continue
        if isinstance(t.weight, str):
            if not hasattr(cfg, t.weight):
                raise ValueError(
                    f"{owner} {t.name}: weight names {type(cfg).__name__}.{t.weight}, which does not exist"
                )
            out[k] = getattr(cfg, t.weight)
        else:
            out[k] = t.weight
    return out


def term_dt(table: Sequence[RewardTerm], cfg: Any, owner: str = "reward table") -> np.ndarray:
    """The dt factor of each term in table order, float32: cfg.dt, or 1 where times_dt is off."""
    out = np.ones(len(table), np.float32)
    for k, t in enumerate(table):
        if _flag(cfg, t.times_dt, owner, t.name, "times_dt"):
            out[k] = cfg.dt
    return out


def reward_groups(table: Sequence[RewardTerm]) -> tuple[tuple[str, tuple[str, ...]], ...]:
    """(group, term names) per reward column, groups in order of first appearance in the table."""
    groups: dict[str, list[str]] = {}
    for t in table:
        groups.setdefault(t.group, []).append(t.name)
    return tuple((g, tuple(names)) for g, names in groups.items())


@wp.kernel
def reward_sum(
    # In:
    weight: wp.array[float],
    term_dt: wp.array[float],
    term_group: wp.array[int],
    only_positive: int,
    terms_in: wp.array2d[float],
    # Out:
    reward_out: wp.array[float],
    group_reward_out: wp.array2d[float],
    episode_sum_out: wp.array2d[float],
):
    """The weighted sum, launch (nworld,): with r_k = weight_k * dt_k * term_k, reward = sum_k r_k
    (clipped at 0 if only_positive), group_reward[:, g] = sum of the r_k of group g, episode_sum += r_k.

    The group sums and episode sums hold the unclipped contributions."""
    worldid = wp.tid()
    for g in range(group_reward_out.shape[1]):
        group_reward_out[worldid, g] = 0.0
    total = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for k in range(terms_in.shape[1]):
        r = weight[k] * term_dt[k] * terms_in[worldid, k]
        episode_sum_out[worldid, k] = episode_sum_out[worldid, k] + r
        total += r
        g = term_group[k]
        group_reward_out[worldid, g] = group_reward_out[worldid, g] + r
    if only_positive != 0:
        total = wp.max(total, 0.0)
    reward_out[worldid] = total


def index_array(owner: str, name: str, values: Sequence[int] | np.ndarray, device) -> wp.array:
    """A non-empty 1-D int32 Warp array of non-negative indices; raises naming `owner` and `name`."""
    arr = np.asarray(values)
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer) or (arr < 0).any():
        raise ValueError(f"{owner}: {name} must be a non-empty 1-D array of non-negative ints, got {arr!r}")
    return wp.array(arr.astype(np.int32), dtype=int, device=device)


class _Data:
    """Marks a launch argument filled from the step data at each `compute`."""

    def __init__(self, key: str):
        self.key = key


class RewardTable:
    """The buffers, launches and sum of one task's reward table.

    Owns `terms` (nworld, nterm) unweighted, `reward` (nworld,), `group_reward` (nworld, ngroup) and
    `episode_sum` (nworld, nterm) weighted, each with a `*_torch` view, plus the `weight`, `term_dt`
    and `term_group` vectors. `names` are the logged names (column order), `groups` the group names
    (column order of group_reward).

    `data`: the names `compute` receives each step; `constants`: what the task binds once (indices,
    its own buffers); anything else an entry reads comes from the config `cfg` by field name.
    `owner` prefixes every error (e.g. "kernels/rewards.py ControllerReward").
    """

    def __init__(
        self,
        nworld: int,
        table: Sequence[RewardTerm],
        cfg: Any,
        *,
        data: Sequence[str],
        constants: Mapping[str, Any],
        only_positive: bool = False,
        owner: str = "RewardTable",
        device: wp.DeviceLike = None,
    ) -> None:
        self.device = wp.get_device(device)
        self.nworld = int(nworld)
        self.entries = tuple(table)
        self.owner = owner
        self.names: tuple[str, ...] = tuple(t.name for t in self.entries)
        if not self.names or len(set(self.names)) != len(self.names):
            raise ValueError(f"{owner}: the table needs at least one term and unique names, got {self.names}")
        self.groups: tuple[str, ...] = tuple(g for g, _ in reward_groups(self.entries))
        self.data_names = frozenset(data)
        both = self.data_names & set(constants)
        if both:
            raise ValueError(f"{owner}: {sorted(both)} bound both as step data and as constants")

        self.weight_np = term_weights(self.entries, cfg, owner)
        self.term_dt_np = term_dt(self.entries, cfg, owner)
        self.term_group_np = np.array([self.groups.index(t.group) for t in self.entries], np.int32)
        nterm, ngroup, dev = len(self.entries), len(self.groups), self.device
        self.weight = wp.array(self.weight_np, dtype=float, device=dev)
        self.term_dt = wp.array(self.term_dt_np, dtype=float, device=dev)
        self.term_group = wp.array(self.term_group_np, dtype=int, device=dev)
        self.only_positive = int(bool(only_positive))

        self.terms = wp.zeros((nworld, nterm), dtype=float, device=dev)
        self.reward = wp.zeros(nworld, dtype=float, device=dev)
        self.group_reward = wp.zeros((nworld, ngroup), dtype=float, device=dev)
        self.episode_sum = wp.zeros((nworld, nterm), dtype=float, device=dev)
        self.terms_torch: torch.Tensor = wp.to_torch(self.terms)
        self.reward_torch: torch.Tensor = wp.to_torch(self.reward)
        self.group_reward_torch: torch.Tensor = wp.to_torch(self.group_reward)
        self.episode_sum_torch: torch.Tensor = wp.to_torch(self.episode_sum)

        self._launches: list[tuple[Any, list, list[tuple[int, str]], list]] = []
        for col, t in enumerate(self.entries):
            self._check_kernel(t)
            if not _flag(cfg, t.active, owner, t.name, "active"):
                continue
            inputs: list = [self._bind(t, name, cfg, constants) for name in t.inputs] + [col]
            slots = [(i, a.key) for i, a in enumerate(inputs) if isinstance(a, _Data)]
            outputs = [self._bind(t, name, cfg, constants) for name in t.outputs]
            if any(isinstance(a, _Data) for a in outputs):
                raise ValueError(f"{owner} {t.name}: outputs must be the task's buffers, not step data")
            self._launches.append((t.kernel, inputs, slots, [*outputs, self.terms]))

    def _check_kernel(self, t: RewardTerm) -> None:
        args = [a.label for a in getattr(getattr(t.kernel, "adj", None), "args", [])]
        want = [*t.inputs, "term_col", *t.outputs, "terms_out"]
        ok = len(args) == len(want) and args[len(t.inputs)] == "term_col" and args[-1] == "terms_out"
        for k, name in enumerate(want):
            suffix = "_out" if len(t.inputs) < k else "_in"
            ok = ok and k < len(args) and args[k] in (name, name + suffix)
        if not ok:
            raise ValueError(
                f"{self.owner} {t.name}: the entry gives ({', '.join(want)}) but kernel "
                f"{getattr(t.kernel, 'key', t.kernel)!r} takes ({', '.join(args)})"
            )

    def _bind(self, t: RewardTerm, name: str, cfg: Any, constants: Mapping[str, Any]) -> Any:
        if name in self.data_names:
            return _Data(name)
        if name in constants:
            return constants[name]
        if hasattr(cfg, name):
            value = getattr(cfg, name)
            return int(value) if isinstance(value, bool) else value
        raise ValueError(
            f"{self.owner} {t.name}: input {name!r} is bound nowhere (step data {sorted(self.data_names)}, "
            f"constants {sorted(constants)} or a field of {type(cfg).__name__})"
        )

    def compute(self, data: Mapping[str, Any]) -> None:
        """Every active term, then the weighted sum; `data` maps each name of `data` to its array."""
        missing = self.data_names - data.keys()
        if missing:
            raise ValueError(f"{self.owner}.compute: step data {sorted(missing)} missing")
        n, dev = self.nworld, self.device
        for kernel, inputs, slots, outputs in self._launches:
            args = list(inputs)
            for i, key in slots:
                args[i] = data[key]
            wp.launch(kernel, dim=n, inputs=args, outputs=outputs, device=dev)
        wp.launch(
            reward_sum,
            dim=n,
            inputs=[self.weight, self.term_dt, self.term_group, self.only_positive, self.terms],
            outputs=[self.reward, self.group_reward, self.episode_sum],
            device=dev,
        )

    def group_terms(self) -> tuple[tuple[str, tuple[str, ...]], ...]:
        """(group, term names) per column of `group_reward` (`reward_groups` of the entries)."""
        return reward_groups(self.entries)

    def named(self, per_term: torch.Tensor) -> dict[str, torch.Tensor]:
        """{logged name: per_term[..., k]} for a tensor whose last axis follows the table."""
        if per_term.shape[-1] != len(self.names):
            raise ValueError(
                f"{self.owner}.named: last axis {per_term.shape[-1]}, table has {len(self.names)}"
            )
        return {name: per_term[..., k] for k, name in enumerate(self.names)}
