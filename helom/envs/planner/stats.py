"""What a PlannerEnv reports and saves: device-side episode statistics for the logs, the arrays of
its checkpoint state, and the deployment facts of its policy's sidecar."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
import warp as wp

from helom.envs.planner.config import PLANNER_OBS_LAYOUT
from kernels.commands import COMMAND_LAYOUT
from kernels.planner_outcome import OUTCOME_NAMES, OUTCOME_SUCCESS

if TYPE_CHECKING:
    from helom.envs.planner.env import PlannerEnv


def episode_stats(env: PlannerEnv) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
    """Statistics of each world's last finished episode, as device scalars (no host sync):
    per-second reward terms ("episode") and outcome rates, success time, the object-target distance and
    yaw error at the episode's end and curriculum levels ("log")."""
    valid = env.last_valid_t
    count = valid.sum().clamp(min=1.0)
    outcome = env.last_outcome_t
    log: dict[str, torch.Tensor] = {}
    for code, name in enumerate(OUTCOME_NAMES):
        log[f"{name}_rate"] = ((outcome == code).float() * valid).sum() / count
    ok = (outcome == OUTCOME_SUCCESS).float() * valid
    log["success_time_s"] = (env.last_time_t * ok).sum() / ok.sum().clamp(min=1.0)
    log["final_distance_m"] = (env.last_distance_t * valid).sum() / count
    log["final_yaw_error_rad"] = (env.last_yaw_error_t * valid).sum() / count
    levels = env.curriculum.level_torch.float()
    log["curriculum_level_y"] = levels[:, 0].mean()
    log["curriculum_level_yaw"] = levels[:, 1].mean()
    seconds = (env.last_length_t.float() * env.dt).clamp(min=env.dt)[:, None]
    per_second = ((env.last_sum_t / seconds) * valid[:, None]).sum(0) / count
    episode = env.reward.table.named(per_second)
    return episode, log


def curriculum_progress_arrays(env: PlannerEnv) -> dict[str, wp.array]:
    """The curriculum's learned progress: levels and the success statistics that move them."""
    c = env.curriculum
    return {
        "curriculum_level": c.level,
        "curriculum_ema": c.ema,
        "curriculum_count": c.count,
        "curriculum_success_sum": c.success_sum,
    }


def planner_state_arrays(env: PlannerEnv) -> dict[str, wp.array]:
    """The Planner task's checkpoint state (the core's and the controller history are saved beside)."""
    c = env.curriculum
    out = {
        "target": env.target,
        "episode_step": env.episode_step,
        "episode_start": env.episode_start,
        "reached": env.reached,
        "success_time": env.success_time,
        "fresh": env.fresh,
        "command": env.command,
        "command_raw": env.command_raw,
        "last_command_raw": env.last_command_raw,
        "place_rng": env.place_rng,
        **env.objects.state_arrays(),
        "reward_episode_sum": env.reward.episode_sum,
        "reward_d_task": env.reward.d_task,
        "contact": env.priv.contact,
        **curriculum_progress_arrays(env),
        "curriculum_target": c.target,
        "curriculum_target_level": c.target_level,
        "curriculum_rng": c.rng_counter,
        "curriculum_since": c.since,
        "last_valid": env.last_valid,
        "last_outcome": env.last_outcome,
        "last_time": env.last_time,
        "last_length": env.last_length,
        "last_distance": env.last_distance,
        "last_yaw_error": env.last_yaw_error,
        "last_sum": env.last_sum,
        "end_on_success": env.end_on_success_flag,
        "disturbed": env.disturbed,
        "disturb_draw": env.disturb_draw,
    }
    if env.primitive:
        m = env.core.sim.m
        for name in (
            "geom_size",
            "geom_rbound",
            "geom_aabb",
            "body_subtreemass",
            "body_invweight0",
            "dof_invweight0",
            "body_iquat",
        ):
            out["model." + name] = getattr(m, name)
    return out


_OLDER = {
    "last_distance": "keep",  # logs only, not kept by checkpoints before 2026-12-18
    "last_yaw_error": "keep",
    "episode_start": "zero",  # checkpoints before the stagger: no offset
    "curriculum_since": "zero",  # before 2026-12-24: wait one generation
    "disturbed": "keep",  # before the training disturbance (2026-12-24): as the env left them
    "disturb_draw": "keep",
}
"""Arrays that checkpoints of older code lack: kept as the env has them, or zeroed."""


def load_planner_state(env: PlannerEnv, state: dict) -> None:
    """Restore `env.state_dict()`; reads checkpoints of the code before the locomotion core ("inner."
    keys, the command kept in the inner Controller's buffer) and those lacking the arrays of `_OLDER`."""
    prefix = "core." if any(k.startswith("core.") for k in state) else "inner."
    for k, a in env.core.state_arrays().items():
        wp.to_torch(a).copy_(state[prefix + k])
    for k, a in planner_state_arrays(env).items():
        if k == "command" and k not in state:
            k = "inner.command"
        if k not in state and k in _OLDER:
            if _OLDER[k] == "zero":
                a.zero_()
            continue
        wp.to_torch(a).copy_(state[k])
    env.frozen.history_t.copy_(state["history"])


def planner_export_info(env: PlannerEnv) -> dict:
    """Deployment facts of the Planner policy for its JSON sidecar."""
    tc = env.cfg.termination
    return {
        "obs_layout": [[name, size] for name, size in PLANNER_OBS_LAYOUT],
        "critic_obs": "[o_t^p (81), x_t^p (20)] (training only)",
        "action_layout": list(COMMAND_LAYOUT),
        "action_to_command": "u = clip(command_offset + command_scale * a, command_low, command_high); "
        "then if p_rf_y >= p_lf_y - min_foot_sep_y both move symmetrically about their "
        "midpoint to a separation of min_foot_sep_y + 2 mm",
        "command_offset": env.command_offset.tolist(),
        "command_scale": env.command_scale.tolist(),
        "command_low": env.command_low.tolist(),
        "command_high": env.command_high.tolist(),
        "min_foot_sep_y": env.min_foot_sep,
        "control_dt": env.dt,
        "target": "world (x*, y*, yaw*); o_t^p takes its pose in the base frame (kernels/planner_obs.py)",
        "success_dist": tc.success_dist,
        "success_yaw": tc.success_yaw,
        "episode_length_s": tc.episode_length_s,
        "friction_combine": env.cfg.friction_combine,
        "controller": {
            "source": env.controller.source,
            "history_length": env.controller.history_length,
            "env": env.controller.info.get("env", {}),
        },
        "reward_groups": [[name, list(terms)] for name, terms in env.reward.table.group_terms()],
    }
