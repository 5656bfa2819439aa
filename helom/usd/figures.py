"""USD stages of the paper figures' rollouts, written beside their PNGs by scripts/make_figures.py.

`usd_parts(PARTS)` wraps each rendered part of helom.figures.runner (Figs. 3-5, the controller
walk): while the part's `make` runs, every rollout it simulates (`run_push` of helom.figures.push,
`run_episode` of helom.deploy.runner) is kept, and afterwards written as a time-sampled stage
<NAME>.usdc in the output folder (a second rollout of the same part: <NAME>_2.usdc, ...), listed
with the part's files. A stage holds the robot, the object and the target (push figures: one
world per scenario on a grid, `WORLD_SPACING` apart; a world whose rollout ended early holds its
last state), sampled at about `USD_RATE_HZ` (the rollouts run at 50 Hz; every state would make
megabytes), body poses in 32-bit floats (half the size again). View it with usdview, Blender
(File > Import > Universal Scene Description) or Omniverse (README.md, "USD").
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

RENDERED = ("fig3", "fig4", "fig5", "controller")
"""The parts of helom.figures.runner.PARTS that render a simulated rollout."""
USD_RATE_HZ = 10.0
"""Time samples per second of simulated time in the stages."""
WORLD_SPACING = 5.0
"""Metres between the worlds of a multi-scenario stage (a push moves the robot 1-2 m)."""


class UsdPart:
    """A figure part whose `make` also writes the USD stages of its rollouts."""

    def __init__(self, mod: Any) -> None:
        self.mod = mod
        self.NAME = mod.NAME
        self.__doc__ = mod.__doc__

    def make(self, ctx) -> dict:
        with capture(self.mod) as caught:
            res = self.mod.make(ctx)
        files = write_stages(ctx.out, self.NAME, caught, doc=f"helom {ctx.command}")
        return {**res, "files": [*res.get("files", []), *(p.name for p in files)]}


def usd_parts(parts: dict[str, Any]) -> dict[str, Any]:
    """`parts` with the rendered ones wrapped in `UsdPart`."""
    return {k: UsdPart(m) if k in RENDERED else m for k, m in parts.items()}


@contextmanager
def capture(mod: Any):
    """Inside: the rollouts simulated through `mod.run_push` and helom.deploy.runner.run_episode, as
    ("push", mjm, dt, records) / ("walk", mjm, dt, log) tuples in the yielded list."""
    import helom.deploy.runner as deploy_runner

    caught: list[tuple] = []
    patches = []
    if hasattr(mod, "run_push"):
        orig_push = mod.run_push

        def run_push(env, *args, **kwargs):
            recs = orig_push(env, *args, **kwargs)
            caught.append(("push", env.inner.sim.mjm, float(env.dt), recs))
            return recs

        patches.append((mod, "run_push", orig_push, run_push))
    orig_episode = deploy_runner.run_episode

    def run_episode(mjm, *args, **kwargs):
        log = orig_episode(mjm, *args, **kwargs)
        dt = float(log.time[1] - log.time[0]) if len(log.time) > 1 else 0.02
        caught.append(("walk", mjm, dt, log))
        return log

    patches.append((deploy_runner, "run_episode", orig_episode, run_episode))
    for owner, name, _, new in patches:
        setattr(owner, name, new)
    try:
        yield caught
    finally:
        for owner, name, old, _ in patches:
            setattr(owner, name, old)


def _stride(dt: float) -> int:
    return max(int(round(1.0 / (dt * USD_RATE_HZ))), 1)


def _yaw_quat(yaw: float) -> list[float]:
    return [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]


def write_stages(out: Path, name: str, caught: list[tuple], doc: str = "helom") -> list[Path]:
    """One <name>[_k].usdc per caught rollout; returns the paths."""
    from helom.usd.exporter import export_rollout_usd, kinematics_rollout

    paths = []
    for k, (kind, mjm, dt, data) in enumerate(caught):
        path = Path(out) / (f"{name}.usdc" if k == 0 else f"{name}_{k + 1}.usdc")
        step = _stride(dt)
        if kind == "walk":
            qpos = np.asarray(data.qpos)[::step]
            xpos, xquat = kinematics_rollout(mjm, qpos)
            what = f"{name}: the controller's rollout (robot), {qpos.shape[0]} samples every {step * dt:g} s"
            paths.append(
                export_rollout_usd(
                    path, mjm, xpos, xquat, step * dt, doc=f"{what}; {doc}", sample_precision="float"
                )
            )
            continue
        recs = data
        length = max(len(r.qpos) for r in recs)
        # worlds that ended early keep their last state, so all worlds share one time axis
        qpos = np.stack(
            [np.concatenate([r.qpos, np.repeat(r.qpos[-1:], length - len(r.qpos), 0)]) for r in recs], 1
        )
        qpos = qpos[::step]
        xpos, xquat = kinematics_rollout(mjm, qpos)
        sizes = None
        if all(r.geom_size is not None for r in recs):
            sizes = np.stack([r.geom_size for r in recs])
        t, n = qpos.shape[:2]  # full (T, nworld, .) arrays: (nworld, .) alone is ambiguous when T == nworld
        target_pos = np.broadcast_to([[r.target[0], r.target[1], 0.0] for r in recs], (t, n, 3))
        target_quat = np.broadcast_to([_yaw_quat(float(r.target[2])) for r in recs], (t, n, 4))
        half = np.array([[0.5 * r.object_size[0], 0.5 * r.object_size[1], 0.005] for r in recs])
        scenarios = ", ".join(f"World_{w}: {r.scenario.name}" for w, r in enumerate(recs))
        what = (
            f"{name}: robot, object and target (green slab) per world ({scenarios}); "
            f"{qpos.shape[0]} samples every {step * dt:g} s"
        )
        paths.append(
            export_rollout_usd(
                path,
                mjm,
                xpos,
                xquat,
                step * dt,
                spacing=WORLD_SPACING,
                geom_size=sizes,
                target_pos=target_pos,
                target_quat=target_quat,
                target_size=half,
                doc=f"{what}; {doc}",
                sample_precision="float",
            )
        )
    return paths
