"""Controller tracking errors over the paper's Table II command ranges, printed like Table II.

    python scripts/eval_tracking.py --policy assets/checkpoints/controller/policy.pt --device cuda

For each row one command component is drawn uniformly in the row's range (every other command at its
default: zero velocity, feet at their default positions), held for `--hold` seconds and redrawn; the
error e = command - measured is recorded at every control step once a world has held its current
command for `--settle` seconds (counted per world from each redraw, and from a reset after a fall).
Velocities are in the base frame; feet in the base frame. The foot rows command the left front foot:
x as an absolute base-frame position (its default x is 0.504 m, so the range is default + [-0.03,
0.22]), y and z as offsets from its default (the paper gives no default for y; an absolute y in
[-0.3, 0.3] would put the left foot across the right one). Prints
mean |e| [min e, max e] per row beside the paper's HeLoM column (simulation here, hardware there).
`--plot PNG` draws each row's error against the commanded value (binned mean and 10-90 % band): a
bias that does not depend on the command (a reward too flat near zero error) looks different from one
that grows toward the range's ends (a limit of reach or speed); `--out` stores the same bins.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import torch
import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.envs.controller import ControllerEnv, ControllerEnvConfig  # noqa: E402
from helom.envs.policy_driver import PolicyDriver  # noqa: E402
from helom.sim.actuator_options import (  # noqa: E402
    ActuatorModel,
    add_actuator_model_args,
    check_actuator_model_args,
)
from helom.sim.device import DeviceError, resolve_device  # noqa: E402

# (metric, range label, command columns, absolute range or offset range, paper HeLoM mean|e|).
# The linear-velocity rows draw v_x and v_y independently in the range and pool both components' errors.
ROWS = (
    ("Linear velocity", "[-0.2, 0.2] m/s", (0, 1), (-0.2, 0.2), "offset", 0.035),
    ("Linear velocity", "[-0.4, 0.4] m/s", (0, 1), (-0.4, 0.4), "offset", 0.044),
    ("Angular velocity", "[-0.50, 0.50] rad/s", (2,), (-0.5, 0.5), "offset", 0.105),
    ("Angular velocity", "[-0.75, 0.75] rad/s", (2,), (-0.75, 0.75), "offset", 0.128),
    ("Foot tracking", "x [0.475, 0.725] m", (3,), (0.475, 0.725), "absolute", 0.022),
    ("Foot tracking", "y [-0.300, 0.300] m", (4,), (-0.3, 0.3), "offset", 0.010),
    ("Foot tracking", "z [-0.075, 0.075] m", (5,), (-0.075, 0.075), "offset", 0.008),
)


def measured(env: ControllerEnv, col: int) -> torch.Tensor:
    """The measured quantity that command column `col` asks for, (N,)."""
    if col in (0, 1):
        return env.priv.priv_torch[:, col]  # base-frame linear velocity
    if col == 2:
        return env.sim.t.qvel[:, env.base_dofadr + 5]  # yaw rate in the base frame
    foot, axis = divmod(col - 3, 3)
    return env.feet.foot_pos_torch[:, foot, axis]


def evaluate_row(
    env: ControllerEnv,
    driver: PolicyDriver,
    cols: tuple[int, ...],
    rng: tuple[float, float],
    mode: str,
    seconds: float,
    hold: float,
    settle: float,
    commands_out: list[np.ndarray] | None = None,
) -> np.ndarray:
    """Errors e = command - measured of the row's command columns (pooled), (M,). When `commands_out`
    is a list, the commanded values of the same samples (as offsets from the default for "offset"
    rows, absolute for "absolute" rows) are appended to it as one array."""
    low, high = np.zeros(9, np.float32), np.zeros(9, np.float32)
    default = env.commands.cmd_default.numpy()[0]
    for col in cols:
        lo, hi = rng if mode == "offset" else (rng[0] - default[col], rng[1] - default[col])
        low[col], high[col] = lo, hi
    env.set_command_ranges(low, high)
    env.commands.cfg = dataclasses.replace(env.commands.cfg, resample_steps=round(hold / env.dt))
    obs = env.reset()
    driver.reset(obs["policy"])
    errors, commands, done = [], [], None
    steps, settle_steps = round(seconds / env.dt), round(settle / env.dt)
    # Steps each world has been under its current command (0 right after a resample or a reset, when
    # the state still answers the previous one): the settle is counted per world from there.
    held = wp.to_torch(env.commands.timer)
    for _ in range(steps):
        actions = driver.act(obs["policy"], done)
        obs, _, done, _ = env.step(actions)
        ok = (held >= settle_steps) & ~done
        for col in cols:
            cmd = env.commands.command_torch[:, col]
            errors.append((cmd - measured(env, col))[ok].cpu())
            commands.append((cmd - float(default[col]) if mode == "offset" else cmd)[ok].cpu())
    if commands_out is not None:
        commands_out.append(torch.cat(commands).numpy())
    return torch.cat(errors).numpy()


def error_bins(
    command: np.ndarray, error: np.ndarray, rng: tuple[float, float], nbins: int = 6
) -> list[dict]:
    """Error statistics in `nbins` equal bins of the commanded value over `rng` (empty bins left out)."""
    edges = np.linspace(rng[0], rng[1], nbins + 1)
    idx = np.clip(np.digitize(command, edges) - 1, 0, nbins - 1)
    out = []
    for b in range(nbins):
        e = error[idx == b]
        if e.size:
            out.append(
                {
                    "command_lo": float(edges[b]),
                    "command_hi": float(edges[b + 1]),
                    "samples": int(e.size),
                    "mean": float(e.mean()),
                    "mean_abs": float(np.abs(e).mean()),
                    "p10": float(np.percentile(e, 10)),
                    "p90": float(np.percentile(e, 90)),
                }
            )
    return out


def plot_bins(rows: list[dict], path: Path) -> None:
    """One panel per row: binned mean error and its 10-90 % band against the commanded value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(14, 6.5))
    for ax, r in zip(axes.flat, rows, strict=False):
        mid = [(b["command_lo"] + b["command_hi"]) / 2 for b in r["by_command"]]
        ax.fill_between(
            mid, [b["p10"] for b in r["by_command"]], [b["p90"] for b in r["by_command"]], alpha=0.3
        )
        ax.plot(mid, [b["mean"] for b in r["by_command"]], "o-", label="mean e")
        ax.axhline(0.0, color="k", lw=0.8)
        for s in (-1, 1):
            ax.axhline(s * r["paper_mean_abs"], color="tab:red", ls="--", lw=0.8)
        ax.set_title(f"{r['metric']} {r['range']}", fontsize=9)
        ax.set_xlabel("command" + (" offset" if r["mode"] == "offset" else ""))
        ax.set_ylabel("e = command - measured")
    for ax in list(axes.flat)[len(rows) :]:
        ax.axis("off")
    fig.suptitle("tracking error vs commanded value (dashed: +-paper HeLoM mean|e|)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--policy", type=Path, required=True, help="exported controller policy.pt (sidecar beside)"
    )
    p.add_argument("--device", default="cpu")
    p.add_argument("--num-envs", type=int, default=None)
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--hold", type=float, default=5.0)
    p.add_argument("--settle", type=float, default=1.0)
    p.add_argument("--seed", type=int, default=123)
    p.add_argument("--out", type=Path, default=None, help="write the table as JSON here")
    p.add_argument("--plot", type=Path, default=None, help="write the error-vs-command figure (PNG) here")
    add_actuator_model_args(p)
    a = p.parse_args(argv)
    check_actuator_model_args(p, a)
    return a


def main(argv: list[str] | None = None) -> None:
    a = parse_args(argv)
    try:
        device = resolve_device(a.device)
        actuators = ActuatorModel.from_args(a)
    except (DeviceError, ValueError) as e:
        sys.exit(f"error: {e}")
    n = a.num_envs or (16 if device == "cpu" else 1024)
    # no staggered first episodes: every env starts its 20 s evaluation episode at step 0
    cfg = ControllerEnvConfig(num_envs=n, device=device, seed=a.seed, stagger_episodes=False)
    cfg.termination = dataclasses.replace(cfg.termination, max_episode_steps=round(a.seconds / 0.02) + 1)
    env = ControllerEnv(cfg)
    try:
        actuator_record = actuators.attach(env.sim)
    except ValueError as e:
        sys.exit(f"error: {e}")
    driver = PolicyDriver(a.policy, n, env.obs_dims["policy"], env.device)
    rows = []
    print(f"{'Metric':18} {'Range':22} {'sim mean|e| [min e, max e]':34} paper HeLoM")
    for metric, label, col, rng, mode, paper in ROWS:
        cmds: list[np.ndarray] = []
        e = evaluate_row(env, driver, col, rng, mode, a.seconds, a.hold, a.settle, commands_out=cmds)
        r = {
            "metric": metric,
            "range": label,
            "mean_abs": float(np.abs(e).mean()),
            "min": float(e.min()),
            "max": float(e.max()),
            "samples": int(e.size),
            "paper_mean_abs": paper,
            "meets_paper": bool(np.abs(e).mean() <= paper),
            "mode": mode,
            "by_command": error_bins(cmds[0], e, rng),
        }
        rows.append(r)
        print(
            f"{metric:18} {label:22} {r['mean_abs']:.3f} [{r['min']:.3f}, {r['max']:.3f}]"
            f"{'':12} {paper:.3f} {'ok' if r['meets_paper'] else 'MISS'}"
        )
    if a.plot:
        plot_bins(rows, a.plot)
        print(f"error-vs-command figure: {a.plot}")
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(
            json.dumps(
                {
                    "policy": str(a.policy),
                    "num_envs": n,
                    "seconds": a.seconds,
                    "hold": a.hold,
                    "settle": a.settle,
                    "seed": a.seed,
                    "standin": actuator_record.get("standin"),
                    "actuator_net": actuator_record.get("actuator_net"),
                    "rows": rows,
                },
                indent=2,
            )
        )


if __name__ == "__main__":
    main()
