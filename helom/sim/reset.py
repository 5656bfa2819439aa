"""Kernel that resets the physics state of selected worlds (capturable: no allocation, no host sync)."""

import warp as wp


@wp.kernel
def reset_state_kernel(
    # Model:
    nq: int,
    nv: int,
    nu: int,
    # Data in:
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
