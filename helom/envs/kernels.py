"""Task-side Warp kernels of the HeLoM environments (action mapping, resets, episode bookkeeping).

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
    last_action_out: wp.array2d[float],
):
    """For worlds that just finished: keep their episode sums and length for logging, clear the rest.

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
    for i in range(last_action_out.shape[1]):
        last_action_out[worldid, i] = 0.0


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
):
    """Start pose of a new episode: `home` turned by a random yaw, joints jittered around home."""
    worldid = wp.tid()
    if reset_in[worldid] == 0:
        return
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
