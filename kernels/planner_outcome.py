"""Outcome of a Planner episode (paper III-A.2 / IV-A): done, time-out, first success, and the
record of each world's last finished episode (for logs and evaluation).

`planner_outcome` combines the robot's fall (kernels.rewards.termination with the Controller's
thresholds), the push task's success and tilt flags (kernels.planner_termination.planner_termination)
and the Planner's own step counter; `finish_planner_episodes` keeps the outcome code, success
time, length, reward sums and final object-target distance and yaw error of every episode that just
ended. Both launch (nworld,). Every
parameter is a task constant or a task buffer (none is a MuJoCo model or data field), hence `# In:` /
`# Out:` in mujoco_warp's grouping.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

OUTCOME_SUCCESS = wp.constant(0)
OUTCOME_TIMEOUT = wp.constant(1)
OUTCOME_TILT = wp.constant(2)
OUTCOME_FALL = wp.constant(3)
OUTCOME_NAMES = ("success", "timeout", "tilt", "fall")
"""`last_outcome` codes of a finished episode (success = reached the band at least once)."""


@wp.kernel
def planner_outcome(
    # In:
    max_episode_steps: int,
    dt: float,
    end_on_success_in: wp.array[int],
    episode_step_in: wp.array[int],
    episode_start_in: wp.array[int],
    fall_in: wp.array[int],
    success_in: wp.array[int],
    tilt_in: wp.array[int],
    # Out:
    step_success_out: wp.array[int],
    reached_out: wp.array[int],
    success_time_out: wp.array[float],
    done_out: wp.array[int],
    time_out_out: wp.array[int],
    success2d_out: wp.array2d[float],
):
    """Robot fall + push success/tilt/time -> done, time-out and the episode success; launch (nworld,).

    step_success = in the band this step and the robot standing (feeds r_termination);
    reached / success_time = first success of the episode; done = tilt | fall | 25 s | (success
    if end_on_success); time_out (bootstrap) = the 25 s limit alone ended the episode;
    success2d[w, :] = reached (the curriculum's per-dimension success).
    """
    worldid = wp.tid()
    step = episode_step_in[worldid]
    fell = fall_in[worldid]
    tilt = tilt_in[worldid]
    ok = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if success_in[worldid] != 0 and fell == 0:
        ok = 1
    step_success_out[worldid] = ok
    if ok != 0 and reached_out[worldid] == 0:
        reached_out[worldid] = 1
        success_time_out[worldid] = float(step - episode_start_in[worldid]) * dt
    end_ok = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if ok != 0 and end_on_success_in[0] != 0:
        end_ok = 1
    limit = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if step >= max_episode_steps:
        limit = 1
    done = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if fell != 0 or tilt != 0 or limit != 0 or end_ok != 0:
        done = 1
    timeout = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if limit != 0 and fell == 0 and tilt == 0 and end_ok == 0:
        timeout = 1
    done_out[worldid] = done
    time_out_out[worldid] = timeout
    s = float(reached_out[worldid])
    for d in range(success2d_out.shape[1]):
        success2d_out[worldid, d] = s


@wp.kernel
def judged_episodes(
    # In:
    done_in: wp.array[int],
    episode_start_in: wp.array[int],
    # Out:
    judged_out: wp.array[int],
):
    """Episodes the curriculum judges: finished and not a staggered first episode; launch (nworld,).

    A staggered first episode began part-way into its 25 s (episode_start != 0), so it was cut short
    by the time limit and its failure says nothing about the level.
    """
    worldid = wp.tid()
    judged = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if done_in[worldid] != 0 and episode_start_in[worldid] == 0:
        judged = 1
    judged_out[worldid] = judged


@wp.kernel
def finish_planner_episodes(
    # In:
    done_in: wp.array[int],
    reached_in: wp.array[int],
    success_time_in: wp.array[float],
    fall_in: wp.array[int],
    tilt_in: wp.array[int],
    episode_step_in: wp.array[int],
    episode_start_in: wp.array[int],
    episode_sum_in: wp.array2d[float],
    distance_in: wp.array[float],
    yaw_error_in: wp.array[float],
    # Out:
    last_valid_out: wp.array[float],
    last_outcome_out: wp.array[int],
    last_time_out: wp.array[float],
    last_length_out: wp.array[int],
    last_sum_out: wp.array2d[float],
    last_distance_out: wp.array[float],
    last_yaw_error_out: wp.array[float],
):
    """Keeps the result of each world's last finished episode (for logs and evaluation); launch (nworld,)."""
    worldid = wp.tid()
    if done_in[worldid] == 0:
        return
    outcome = OUTCOME_TIMEOUT
    if reached_in[worldid] != 0:
        outcome = OUTCOME_SUCCESS
    elif fall_in[worldid] != 0:
        outcome = OUTCOME_FALL
    elif tilt_in[worldid] != 0:
        outcome = OUTCOME_TILT
    last_valid_out[worldid] = 1.0
    last_outcome_out[worldid] = outcome
    last_time_out[worldid] = success_time_in[worldid]
    last_length_out[worldid] = episode_step_in[worldid] - episode_start_in[worldid]
    last_distance_out[worldid] = distance_in[worldid]
    last_yaw_error_out[worldid] = yaw_error_in[worldid]
    for k in range(episode_sum_in.shape[1]):
        last_sum_out[worldid, k] = episode_sum_in[worldid, k]
