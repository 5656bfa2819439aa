"""Row helpers for per-world buffers (copy, concatenate, mask, OR flags) and the observation history
ring; launched inside captured env steps, so none allocates or syncs with the host."""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel
def copy_rows(
    # In:
    src_in: wp.array2d[float],
    # Out:
    dst_out: wp.array2d[float],
):
    worldid, i = wp.tid()
    dst_out[worldid, i] = src_in[worldid, i]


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
