"""The outcome of each Planner step (paper IV-A's success rule), as the env's step launches it.

`judge_step`: after the termination terms, each world's step is judged: a step succeeds with the
object in the band and the robot standing; an episode's first such step is its success and its time;
it is done on a tilt, a robot fall, the 25 s limit or (with `end_on_success`) its success; a time-out
is the limit alone; the curriculum's per-axis success is recorded. `record_finished`: a world whose
episode ended keeps that episode's outcome, time, length, reward sums, distance and yaw error until
its next one ends (what evaluations and the training log read). Both read and write `PlannerEnv`'s
arrays (helom/envs/planner/env.py) and are captured in its step graph."""

from __future__ import annotations

from typing import TYPE_CHECKING

import warp as wp

from kernels.planner_outcome import finish_planner_episodes, planner_outcome

if TYPE_CHECKING:
    from helom.envs.planner.env import PlannerEnv


def judge_step(env: PlannerEnv) -> None:
    """Success, done and time-out of this step (kernels.planner_outcome.planner_outcome)."""
    n = env.num_envs
    wp.launch(
        planner_outcome,
        dim=n,
        inputs=[
            env.cfg.termination.max_episode_steps,
            env.dt,
            env.end_on_success_flag,
            env.episode_step,
            env.episode_start,
            env.robot_fall.done,
            env.termination.success,
            env.termination.tilt,
        ],
        outputs=[
            env.step_success,
            env.reached,
            env.success_time,
            env.done,
            env.time_out,
            env.success2d,
        ],
    )


def record_finished(env: PlannerEnv) -> None:
    """The finished episodes' records (kernels.planner_outcome.finish_planner_episodes)."""
    n = env.num_envs
    wp.launch(
        finish_planner_episodes,
        dim=n,
        inputs=[
            env.done,
            env.reached,
            env.success_time,
            env.robot_fall.done,
            env.termination.tilt,
            env.episode_step,
            env.episode_start,
            env.reward.episode_sum,
            env.termination.distance,
            env.termination.yaw_error,
        ],
        outputs=[
            env.last_valid,
            env.last_outcome,
            env.last_time,
            env.last_length,
            env.last_sum,
            env.last_distance,
            env.last_yaw_error,
        ],
    )
