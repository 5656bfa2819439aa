"""The tracking rows through `helom.deploy` in plain MuJoCo: the exported policy as the robot's computer
runs it (TorchScript + sidecar, numpy observation builder, `mujoco.mj_step`; no Warp), on the nominal
Daisy model, one episode at a time.

Each draw runs `episodes` episodes of `seconds` from the home keyframe. Commands are drawn as the env's
sampler draws them (`sample_command`: each of the draw's columns uniformly in its range, every other
column at the sidecar's default; the same foot-separation rule), held `hold` seconds and redrawn. A
sample is the state after control step k under the command of step k, counted once that command has
been held `settle` seconds, leaving out the redraw step as the env does. A fall (training's
termination: base below 0.1 m or tilted past |g_xy| 0.8) ends the episode: the fall is counted and the
rest of the episode is not sampled (the env instead resets the world and goes on).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from helom.eval.rows import DRAWS, RECORDED, Draw
from helom.eval.stats import DrawSamples, Progress, check_timing, concat, summarize

NREC = len(RECORDED)
MIN_FOOT_SEP_Y = 0.15
"""= kernels.commands.CommandConfig.min_foot_sep_y (not imported: that module needs Warp; a test checks)."""
MAX_TRIES = 16
"""= kernels.commands.CommandConfig.max_tries."""


def sample_command(
    rng: np.random.Generator,
    default: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    sep_cols: tuple[int, int] | None,
) -> np.ndarray:
    """default + U(low, high) per column, then p_rf,y < p_lf,y - MIN_FOOT_SEP_Y (re-drawn up to
    MAX_TRIES times, then both projected about their midpoint), as `kernels.commands.sample_commands`."""
    cmd = np.asarray(default, np.float64) + rng.uniform(low, high)
    if sep_cols is None:
        return cmd
    left, right = sep_cols
    yl, yr = cmd[left], cmd[right]
    for _ in range(MAX_TRIES):
        if yr < yl - MIN_FOOT_SEP_Y:
            break
        yl = default[left] + rng.uniform(low[left], high[left])
        yr = default[right] + rng.uniform(low[right], high[right])
    if yr >= yl - MIN_FOOT_SEP_Y:
        mid, half = 0.5 * (yl + yr), 0.5 * MIN_FOOT_SEP_Y + 0.001
        yl, yr = mid + half, mid - half
    cmd[left], cmd[right] = yl, yr
    return cmd


def _rotate_inv(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rows of v (T, 3) rotated by the inverse of the unit (w, x, y, z) quaternions q (T, 4)."""
    s, u = q[:, :1], q[:, 1:4]
    return (
        2.0 * np.sum(u * v, axis=1, keepdims=True) * u
        + (s * s - np.sum(u * u, axis=1, keepdims=True)) * v
        - 2.0 * s * np.cross(u, v)
    )


def episode_samples(log, hold_steps: int, settle_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """(command, measured) (M, NREC) of one `helom.deploy.runner.EpisodeLog` (see the module doc)."""
    t = len(log.commands)
    k = np.arange(t)
    held = k % hold_steps + 1  # steps taken under the command of step k, this one included
    ok = (held >= max(settle_steps, 1)) & (held < hold_steps)
    if log.fell:
        ok &= k + 1 < log.fall_step
    st = slice(1, t + 1)  # the state after step k is state k + 1
    foot = _rotate_inv(log.base_quat[st], log.feet_pos[st, 0] - log.base_pos[st])
    measured = np.concatenate([log.base_lin_vel[st, :2], log.base_ang_vel[st, 2:3], foot], axis=1)
    return log.commands[ok, :NREC].astype(np.float32), measured[ok].astype(np.float32)


def run_mujoco(
    policy: str | Path,
    draws: Sequence[Draw] = DRAWS,
    *,
    episodes: int,
    seconds: float,
    hold: float,
    settle: float,
    seed: int,
    mjm=None,
    check_model: bool = True,
    min_base_height: float = 0.1,
    max_gravity_xy: float = 0.8,
    progress: Progress | None = None,
) -> dict[str, DrawSamples]:
    """Samples per draw key of `episodes` plain-MuJoCo episodes per draw (`mjm`: default the nominal
    robot scene). The fall thresholds default to training's (kernels.rewards.TerminationConfig)."""
    from helom.deploy.runner import load_policy, run_episode
    from helom.deploy.sidecar import SidecarError, read_sidecar
    from helom.model.scene import SceneConfig, build_scene

    policy = Path(policy)
    sidecar = read_sidecar(policy.with_suffix(".json"))
    layout = tuple(sidecar.command_layout)
    if layout[:NREC] != RECORDED:
        raise SidecarError(
            f"{policy.with_suffix('.json')}: env.command_layout {list(layout)} does not start with "
            f"{list(RECORDED)} (the tracking rows' command columns)"
        )
    sep = (layout.index("p_lf_y"), layout.index("p_rf_y")) if "p_rf_y" in layout else None
    module = load_policy(policy)
    mjm = mjm if mjm is not None else build_scene(SceneConfig(with_object=False))
    default = np.asarray(sidecar.command_default, np.float64)
    dt = sidecar.control_dt
    check_timing(seconds, hold, settle, dt)
    steps, hold_steps, settle_steps = round(seconds / dt), max(1, round(hold / dt)), round(settle / dt)
    nholds = -(-steps // hold_steps)
    loop = list(enumerate(draws))
    out: dict[str, DrawSamples] = {}
    for i, draw in progress(loop, len(loop), "plain MuJoCo draws") if progress else loop:
        low, high = draw.offsets(default)
        parts = []
        for e in range(episodes):
            rng = np.random.default_rng([seed, i, e])
            cmds = [sample_command(rng, default, low, high, sep) for _ in range(nholds)]

            def command_fn(t: float, cmds=cmds) -> np.ndarray:
                return cmds[min(round(t / dt) // hold_steps, nholds - 1)]

            log = run_episode(
                mjm,
                module,
                sidecar,
                command_fn,
                seconds,
                check_model=check_model,
                stop_on_fall=True,
                min_base_height=min_base_height,
                max_gravity_xy=max_gravity_xy,
            )
            c, m = episode_samples(log, hold_steps, settle_steps)
            parts.append(DrawSamples(c, m, default[:NREC].astype(np.float32), 1, int(log.fell)))
        out[draw.key] = concat(parts) if parts else DrawSamples.empty(default[:NREC])
    return out


def evaluate_mujoco(
    policy: str | Path,
    *,
    episodes: int = 4,
    seconds: float = 20.0,
    hold: float = 5.0,
    settle: float = 1.0,
    seed: int = 123,
    progress: Progress | None = None,
) -> dict:
    """The tracking result of `policy` through `helom.deploy` in plain MuJoCo (nominal model)."""
    samples = run_mujoco(
        policy,
        DRAWS,
        episodes=episodes,
        seconds=seconds,
        hold=hold,
        settle=settle,
        seed=seed,
        progress=progress,
    )
    return {
        "backend": "mujoco",
        "simulator": "plain MuJoCo through helom.deploy (nominal Daisy scene, PD actuators, home keyframe)",
        "episodes_per_draw": episodes,
        "domain_randomization": False,
        **summarize(samples),
    }
