"""Controller tracking in the mujoco_warp env (the training simulator): every draw in one batched pass.

The env's worlds are split among the draws (`assign_worlds`: contiguous blocks, sizes differing by at
most one); each world's command ranges are its draw's (the command sampler takes per-world ranges), so
all of Table II's rows run in one pass of `seconds` (more passes only when there are fewer worlds than
draws). Per world the command is held `hold` seconds and redrawn; a sample (one control step of one
world) counts once the world has held its current command `settle` seconds (the env's command timer:
zero on the redraw step, whose state still answers the previous command, and after a reset) and did
not terminate on that step. A fall (a termination that is not a time-out) resets the world, which
draws a new command and settles again. Commanded and measured values are written into device buffers
every step and copied to the host once per pass (no host sync inside the loop).

Measured: base-frame linear velocity (the privileged observation), yaw rate (the free joint's
body-frame angular velocity), the left front foot in the base frame (the reward's foot positions).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import torch
import warp as wp

from helom.eval.rows import DRAWS, RECORDED, Draw
from helom.eval.stats import DrawSamples, Progress, check_timing, concat, summarize

NREC = len(RECORDED)
CONTROL_DT = 0.02
"""The env's control period (s), used to size episodes before the env exists (should it differ, a
time-out may come within a pass: it only restarts that world, it is not a fall)."""


def assign_worlds(ndraws: int, nworld: int) -> list[np.ndarray]:
    """World -> draw index, one (nworld,) array per pass. Every draw gets at least one world; the draws
    of a pass share its worlds in contiguous blocks whose sizes differ by at most one."""
    if ndraws < 1 or nworld < 1:
        raise ValueError(
            f"helom/eval/tracking.py: need at least one draw and one world, got {ndraws}, {nworld}"
        )
    npass = -(-ndraws // nworld)
    bounds = np.linspace(0, ndraws, npass + 1).round().astype(int)  # draws split evenly over passes
    return [
        lo + np.arange(nworld) * (hi - lo) // nworld for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)
    ]


def set_world_command_ranges(env, low: np.ndarray, high: np.ndarray) -> None:
    """Per-world command ranges ((nworld, ncmd) offsets from the default) on the env's command sampler.

    The sampler reads row `world % rows` of its range arrays; the env builds them with one row, so the
    first call gives them one row per world (new arrays) and asks the simulator to re-capture its CUDA
    graphs (a graph keeps the arrays it was captured with); later calls copy into those arrays."""
    cs = env.commands
    low, high = np.asarray(low, np.float32), np.asarray(high, np.float32)
    if low.shape != (env.num_envs, cs.ncmd) or high.shape != low.shape:
        raise ValueError(
            f"helom/eval/tracking.py set_world_command_ranges: low/high must be ({env.num_envs}, {cs.ncmd}), "
            f"got {low.shape} and {high.shape}"
        )
    if cs.cmd_low.shape[0] != env.num_envs:
        cs.cmd_low = wp.zeros(low.shape, dtype=float, device=cs.device)
        cs.cmd_high = wp.zeros(low.shape, dtype=float, device=cs.device)
        _recapture(env)
    cs.set_ranges(low, high)


def _recapture(env) -> None:
    """Make the env's next step re-capture its CUDA graph (after arrays or launch constants changed)."""
    invalidate = getattr(env.sim, "invalidate_graph", None)
    if invalidate is not None:
        invalidate()
    elif getattr(env, "_graph", None) is not None:  # an env that captures once and for all
        raise RuntimeError(
            "helom/eval/tracking.py: the env has captured its step and cannot re-capture it; "
            "evaluate on a fresh env"
        )


def eval_command_config(cfg, hold_steps: int):
    """The env's command config for evaluation: redraw every `hold_steps`, no standing or single-axis
    draws (a training option; each draw says itself which columns move)."""
    over = {"resample_steps": int(hold_steps)}
    names = {f.name for f in dataclasses.fields(cfg)}
    over.update({k: 0.0 for k in ("stand_prob", "single_axis_prob") if k in names})
    return dataclasses.replace(cfg, **over)


def _measure(env, out: torch.Tensor) -> None:
    """Write the measured values of the `RECORDED` columns into `out` (nworld, NREC)."""
    out[:, 0:2] = env.priv.priv_torch[:, 0:2]  # base-frame linear velocity
    out[:, 2] = env.sim.t.qvel[:, env.base_dofadr + 5]  # yaw rate, body frame
    out[:, 3:6] = env.feet.foot_pos_torch[:, 0, :]  # left front foot, base frame


def run_sim(
    env,
    driver,
    draws: Sequence[Draw] = DRAWS,
    *,
    seconds: float,
    hold: float,
    settle: float,
    progress: Progress | None = None,
) -> dict[str, DrawSamples]:
    """Roll the policy out on `env` (a `ControllerEnv`, see `make_env`) for every draw; samples per draw
    key. The env's command ranges and redraw interval are set here; `driver` is a `PolicyDriver`."""
    n, dt = env.num_envs, env.dt
    check_timing(seconds, hold, settle, dt)
    steps, settle_steps = round(seconds / dt), max(round(settle / dt), 1)  # never the redraw step
    default = env.commands.cmd_default.numpy()[0].astype(np.float64)
    env.commands.cfg = eval_command_config(env.commands.cfg, round(hold / dt))
    _recapture(env)  # the redraw interval is a launch constant of the captured step
    held = wp.to_torch(env.commands.timer)  # steps under the current command (views, never rebound)
    command = env.commands.command_torch
    dev = env.device
    parts: dict[str, list[DrawSamples]] = {d.key: [] for d in draws}
    passes = assign_worlds(len(draws), n)
    for p, assign in enumerate(passes):
        ranges = [draws[i].offsets(default) for i in assign]
        set_world_command_ranges(env, np.stack([r[0] for r in ranges]), np.stack([r[1] for r in ranges]))
        obs = env.reset()
        driver.reset(obs["policy"])
        cmd_buf = torch.empty((steps, n, NREC), device=dev)
        meas_buf = torch.empty((steps, n, NREC), device=dev)
        ok_buf = torch.empty((steps, n), dtype=torch.bool, device=dev)
        falls = torch.zeros(n, dtype=torch.int64, device=dev)
        done = None
        loop: Iterable = range(steps)
        if progress is not None:
            loop = progress(loop, steps, f"tracking pass {p + 1}/{len(passes)}")
        for k in loop:
            obs, _, done, extras = env.step(driver.act(obs["policy"], done))
            ok_buf[k] = (held >= settle_steps) & ~done
            cmd_buf[k] = command[:, :NREC]
            _measure(env, meas_buf[k])
            falls += done & ~extras["time_outs"]
        c, m = cmd_buf.cpu().numpy(), meas_buf.cpu().numpy()  # the pass's one copy to the host
        ok, f = ok_buf.cpu().numpy(), falls.cpu().numpy()
        for i in np.unique(assign):
            w = np.flatnonzero(assign == i)
            sel = ok[:, w]
            parts[draws[i].key].append(
                DrawSamples(c[:, w][sel], m[:, w][sel], default[:NREC], len(w), int(f[w].sum()))
            )
    return {k: concat(v) for k, v in parts.items()}


def make_env(
    num_envs: int, device: str, seed: int, seconds: float, domain_rand: bool, actuators=None, termination=None
):
    """A fresh evaluation `ControllerEnv` (no staggered first episodes, no time-out within `seconds`)
    with `actuators` (a `helom.sim.actuator_options.ActuatorModel`, None: PD) attached; returns
    (env, what the run records about the actuator model)."""
    from helom.envs.controller import ControllerEnv, ControllerEnvConfig

    cfg = ControllerEnvConfig(
        num_envs=num_envs, device=device, seed=seed, domain_rand=domain_rand, stagger_episodes=False
    )
    cfg.termination = dataclasses.replace(
        termination or cfg.termination, max_episode_steps=round(seconds / CONTROL_DT) + 1
    )
    env = ControllerEnv(cfg)
    record = actuators.attach(env.sim) if actuators is not None else {}
    return env, record


def evaluate_sim(
    policy: str | Path,
    *,
    device: str = "cpu",
    num_envs: int = 17,
    seconds: float = 20.0,
    hold: float = 5.0,
    settle: float = 1.0,
    seed: int = 123,
    domain_rand: bool = True,
    actuators=None,
    progress: Progress | None = None,
) -> dict:
    """The tracking result of `policy` (exported policy.pt, sidecar beside) in the mujoco_warp env."""
    from helom.envs.policy_driver import PolicyDriver

    env, record = make_env(num_envs, device, seed, seconds, domain_rand, actuators)
    driver = PolicyDriver(policy, num_envs, env.obs_dims["policy"], env.device, role="controller")
    samples = run_sim(env, driver, DRAWS, seconds=seconds, hold=hold, settle=settle, progress=progress)
    return {
        "backend": "sim",
        "simulator": "mujoco_warp ControllerEnv",
        "num_envs": num_envs,
        "passes": len(assign_worlds(len(DRAWS), num_envs)),
        "domain_randomization": domain_rand,
        "standin": record.get("standin"),
        "actuator_net": record.get("actuator_net"),
        **summarize(samples),
    }
