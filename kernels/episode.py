"""Episode kernels of a batched legged-robot env: action -> joint targets, start states and resets,
episode counters, and the non-finite guard.

Every kernel is launched inside a captured env step (no allocation, no host sync) and takes its
model sizes and index arrays as inputs, so any floating-base robot can use them (Daisy's envs and
the Go1 peer benchmark in benchmarks/peer do).
"""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel
def apply_action(
    # In:
    actuator_id: wp.array[int],
    default_joint_pos: wp.array[float],
    action_scale: float,
    action_clip: float,
    action_in: wp.array2d[float],
    # Out:
    action_out: wp.array2d[float],
    # Data out:
    ctrl_out: wp.array2d[float],
):
    """Joint position targets q* = q_default + scale * clip(a); the clipped a is what rewards see."""
    worldid, i = wp.tid()
    a = wp.clamp(action_in[worldid, i], -action_clip, action_clip)
    action_out[worldid, i] = a
    ctrl_out[worldid, actuator_id[i]] = default_joint_pos[i] + action_scale * a


@wp.kernel
def initial_state(
    # In:
    seed: int,
    base_qposadr: int,
    joint_qposadr: wp.array[int],
    yaw_range: float,
    joint_noise: float,
    home_qpos: wp.array[float],
    reset_in: wp.array[int],
    # Out:
    rng_counter_out: wp.array[int],
    # Data out:
    qpos_out: wp.array2d[float],
    # Out:
    last_action_out: wp.array2d[float],
):
    """Start pose of a new episode: `home` turned by a random yaw, joints jittered around home; the
    previous action (an observation) starts at zero."""
    worldid = wp.tid()
    if reset_in[worldid] == 0:
        return
    for i in range(last_action_out.shape[1]):
        last_action_out[worldid, i] = 0.0
    nworld = reset_in.shape[0]
    state = wp.rand_init(seed, worldid + nworld * rng_counter_out[worldid])
    rng_counter_out[worldid] = rng_counter_out[worldid] + 1
    for i in range(home_qpos.shape[0]):
        qpos_out[worldid, i] = home_qpos[i]
    yaw = wp.randf(state, -yaw_range, yaw_range)
    # home has an identity base orientation, so the new quaternion is a pure yaw (w, x, y, z)
    qpos_out[worldid, base_qposadr + 3] = wp.cos(0.5 * yaw)
    qpos_out[worldid, base_qposadr + 4] = 0.0
    qpos_out[worldid, base_qposadr + 5] = 0.0
    qpos_out[worldid, base_qposadr + 6] = wp.sin(0.5 * yaw)
    for j in range(joint_qposadr.shape[0]):
        adr = joint_qposadr[j]
        qpos_out[worldid, adr] = home_qpos[adr] + wp.randf(state, -joint_noise, joint_noise)


@wp.kernel
def episode_step_count(
    # Out:
    episode_step_out: wp.array[int],
):
    worldid = wp.tid()
    episode_step_out[worldid] = episode_step_out[worldid] + 1


@wp.kernel
def finish_episodes(
    # In:
    done_in: wp.array[int],
    episode_sum_in: wp.array2d[float],
    # Out:
    episode_step_out: wp.array[int],
    episode_start_out: wp.array[int],
    finished_sum_out: wp.array2d[float],
    finished_len_out: wp.array[int],
):
    """For worlds that just finished: keep their episode sums and length for logging, clear the counters.

    `finished_len_out` is 0 for worlds that did not finish this step, so a logger can average the
    finished episodes with one masked reduction on the device. The length is the steps actually
    taken: `episode_step - episode_start`, where `episode_start` is the time-limit counter's value
    when the episode began (non-zero only for the staggered first episodes; read, then cleared).
    """
    worldid = wp.tid()
    if done_in[worldid] == 0:
        finished_len_out[worldid] = 0
        return
    for k in range(episode_sum_in.shape[1]):
        finished_sum_out[worldid, k] = episode_sum_in[worldid, k]
    finished_len_out[worldid] = episode_step_out[worldid] - episode_start_out[worldid]
    episode_step_out[worldid] = 0
    episode_start_out[worldid] = 0


@wp.kernel
def find_nonfinite(
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    # Out:
    bad_out: wp.array[int],
    bad_total_out: wp.array[int],
):
    """bad[w] = 1 where the physics state holds a NaN or Inf (a blown-up world); bad_total += count."""
    worldid = wp.tid()
    bad = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    for i in range(qpos_in.shape[1]):
        if not wp.isfinite(qpos_in[worldid, i]):
            bad = 1
    for i in range(qvel_in.shape[1]):
        if not wp.isfinite(qvel_in[worldid, i]):
            bad = 1
    bad_out[worldid] = bad
    if bad != 0:
        wp.atomic_add(bad_total_out, 0, 1)


@wp.kernel
def end_nonfinite(
    # In:
    bad_in: wp.array[int],
    # Out:
    done_out: wp.array[int],
    time_out_out: wp.array[int],
    reward_out: wp.array2d[float],
    episode_sum_out: wp.array2d[float],
):
    """Where bad: the episode ends (not a time-out, so no bootstrap) and its rewards and sums are zero,
    so the masked reset that follows restarts the world and no NaN reaches the learner; (nworld,)."""
    worldid = wp.tid()
    if bad_in[worldid] == 0:
        return
    done_out[worldid] = 1
    time_out_out[worldid] = 0
    for k in range(reward_out.shape[1]):
        reward_out[worldid, k] = 0.0
    for k in range(episode_sum_out.shape[1]):
        episode_sum_out[worldid, k] = 0.0


@wp.kernel
def reset_state_kernel(
    # Model:
    nq: int,
    nv: int,
    nu: int,
    # In:
    reset_in: wp.array[int],
    qpos_ref_in: wp.array2d[float],
    ctrl_ref_in: wp.array2d[float],
    # Data out:
    qpos_out: wp.array2d[float],
    qvel_out: wp.array2d[float],
    ctrl_out: wp.array2d[float],
    qacc_warmstart_out: wp.array2d[float],
):
    # qpos_ref/ctrl_ref hold one row per world, or one row for all (worldid % shape[0]).
    worldid = wp.tid()
    if reset_in[worldid] == 0:
        return
    ref = worldid % qpos_ref_in.shape[0]
    for i in range(nq):
        qpos_out[worldid, i] = qpos_ref_in[ref, i]
    for i in range(nv):
        qvel_out[worldid, i] = 0.0
        qacc_warmstart_out[worldid, i] = 0.0
    cref = worldid % ctrl_ref_in.shape[0]
    for i in range(nu):
        ctrl_out[worldid, i] = ctrl_ref_in[cref, i]
