"""Task-side Warp kernels of the HeLoM environments (action mapping, resets, episode bookkeeping,
the non-finite guard, the frozen controller's history, row helpers).

They complement the generic kernels in `kernels/`: each is launched inside the captured env step,
so none allocates or syncs with the host.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel
def apply_action(
    # Model:
    actuator_id: wp.array[int],
    default_joint_pos: wp.array[float],
    action_scale: float,
    action_clip: float,
    # Data in:
    action_in: wp.array2d[float],
    # Data out:
    action_out: wp.array2d[float],
    ctrl_out: wp.array2d[float],
):
    """Joint position targets q* = q_default + scale * clip(a); the clipped a is what rewards see."""
    worldid, i = wp.tid()
    a = wp.clamp(action_in[worldid, i], -action_clip, action_clip)
    action_out[worldid, i] = a
    ctrl_out[worldid, actuator_id[i]] = default_joint_pos[i] + action_scale * a


@wp.kernel
def episode_step_count(
    # Data out:
    episode_step_out: wp.array[int],
):
    worldid = wp.tid()
    episode_step_out[worldid] = episode_step_out[worldid] + 1


@wp.kernel
def finish_episodes(
    # Data in:
    done_in: wp.array[int],
    episode_sum_in: wp.array2d[float],
    # Data out:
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
def copy_rows(
    # Data in:
    src_in: wp.array2d[float],
    # Data out:
    dst_out: wp.array2d[float],
):
    worldid, i = wp.tid()
    dst_out[worldid, i] = src_in[worldid, i]


@wp.kernel
def initial_state(
    # Model:
    seed: int,
    base_qposadr: int,
    joint_qposadr: wp.array[int],
    yaw_range: float,
    joint_noise: float,
    home_qpos: wp.array[float],
    # Data in:
    reset_in: wp.array[int],
    # Data out:
    rng_counter_out: wp.array[int],
    qpos_out: wp.array2d[float],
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
def history_push(
    # In:
    obs_in: wp.array2d[float],
    fresh_in: wp.array[int],
    # Out:
    history_out: wp.array3d[float],
):
    """history[w] (H, D), oldest first: shift by one frame and append obs[w]; a fresh world (new
    episode) gets obs[w] in every frame. Launch (nworld, D); no host state, so it can be captured."""
    worldid, i = wp.tid()
    x = obs_in[worldid, i]
    nh = history_out.shape[1]
    if fresh_in[worldid] != 0:
        for h in range(nh):
            history_out[worldid, h, i] = x
        return
    for h in range(nh - 1):
        history_out[worldid, h, i] = history_out[worldid, h + 1, i]
    history_out[worldid, nh - 1, i] = x


@wp.kernel
def zero_masked_rows(
    # In:
    mask_in: wp.array[int],
    # Out:
    rows_out: wp.array2d[float],
):
    """rows[w, :] = 0 where mask != 0 (e.g. stale contact flags of reset worlds); launch (nworld, ncol)."""
    worldid, i = wp.tid()
    if mask_in[worldid] != 0:
        rows_out[worldid, i] = 0.0


@wp.kernel
def concat_rows(
    # In:
    a_in: wp.array2d[float],
    b_in: wp.array2d[float],
    # Out:
    out: wp.array2d[float],
):
    """out[w] = [a[w], b[w]]; launch (nworld, na + nb)."""
    worldid, i = wp.tid()
    na = a_in.shape[1]
    if i < na:
        out[worldid, i] = a_in[worldid, i]
    else:
        out[worldid, i] = b_in[worldid, i - na]


@wp.kernel
def or_flags(
    # In:
    flag_in: wp.array[int],
    # Out:
    flag_out: wp.array[int],
):
    """flag_out[w] = 1 where flag_in[w] != 0 (other worlds keep theirs); launch (nworld,)."""
    worldid = wp.tid()
    if flag_in[worldid] != 0:
        flag_out[worldid] = 1
