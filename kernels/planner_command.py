"""The Planner's action mapping: normalized planner action a_p (9) -> Controller command u_cmd (9).

    u_raw = u_offset + u_scale * a_p     u_offset = default + (low + high) / 2, u_scale = (high - low) / 2
    u_cmd = clip(u_raw, default + low, default + high)

then, when the right front foot's y target is not `min_sep` to the right of the left one (the
Controller's separation constraint p_rf,y < p_lf,y - min_sep), both y targets move symmetrically
about their midpoint to a separation of min_sep + 2 mm (as the command sampler's fallback).
`sep_left_col < 0` switches the separation off (commands without foot targets).
"""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel
def planner_command(
    # In:
    cmd_offset: wp.array[float],
    cmd_scale: wp.array[float],
    cmd_low: wp.array[float],
    cmd_high: wp.array[float],
    sep_left_col: int,
    sep_right_col: int,
    min_sep: float,
    action_in: wp.array2d[float],
    # Out:
    command_raw_out: wp.array2d[float],
    command_out: wp.array2d[float],
):
    """u_raw = offset + scale * a_p; u_cmd = clip(u_raw), foot separation enforced; launch (nworld,)."""
    worldid = wp.tid()
    for k in range(action_in.shape[1]):
        u = cmd_offset[k] + cmd_scale[k] * action_in[worldid, k]
        command_raw_out[worldid, k] = u
        command_out[worldid, k] = wp.clamp(u, cmd_low[k], cmd_high[k])
    if sep_left_col < 0:
        return
    yl = command_out[worldid, sep_left_col]
    yr = command_out[worldid, sep_right_col]
    if yr >= yl - min_sep:
        mid = 0.5 * (yl + yr)
        half = 0.5 * min_sep + 0.001
        command_out[worldid, sep_left_col] = mid + half
        command_out[worldid, sep_right_col] = mid - half
