"""Per-world command sampling for the Controller and the resample timer.

HeLoM command layout u_cmd (9): [v_x, v_y, w_z, p_lf (3), p_rf (3)], velocities in the base frame,
front-foot targets in the base frame. The kernel is generic: entry k is sampled as
cmd_default[k] + U(cmd_low[k], cmd_high[k]), so the ranges (training: paper section III-C.1,
evaluation: any other ranges) are arrays, not constants, and may be per world (leading dim nbatch,
indexed worldid % nbatch).

Foot-separation constraint p_rf,y < p_lf,y - min_sep: the two y entries are re-drawn (rejection
sampling, i.e. the uniform distribution restricted to the feasible set) up to `max_tries` times;
if still infeasible (only when the ranges make it likely), both are projected symmetrically about
their midpoint to a separation of min_sep + 2 mm, which may leave the offset range by up to
min_sep / 2.

RNG: each sampling of world w draws from wp.rand_init(seed, w + counter[w] * nworld) and then
increments the per-world counter, so a run is reproducible from its seed regardless of which
worlds are resampled when.
"""

import dataclasses

import numpy as np
import torch
import warp as wp

wp.set_module_options({"enable_backward": False})

COMMAND_LAYOUT: tuple[str, ...] = (
    "vx",
    "vy",
    "wz",
    "p_lf_x",
    "p_lf_y",
    "p_lf_z",
    "p_rf_x",
    "p_rf_y",
    "p_rf_z",
)
"""Entries of u_cmd in order."""
P_LF_Y = 4
"""Column of p_lf,y in u_cmd."""
P_RF_Y = 7
"""Column of p_rf,y in u_cmd."""


@dataclasses.dataclass(frozen=True)
class CommandConfig:
    """Training ranges of the Controller commands (paper section III-C.1) and sampling options."""

    vx_range: tuple[float, float] = (-0.5, 0.5)
    """Commanded base-frame forward velocity v_x (m/s)."""
    vy_range: tuple[float, float] = (-0.3, 0.3)
    """Commanded base-frame lateral velocity v_y (m/s)."""
    wz_range: tuple[float, float] = (-1.0, 1.0)
    """Commanded yaw rate w_z (rad/s)."""
    foot_offset_x: tuple[float, float] = (-0.25, 0.25)
    """Front-foot target offset from its default position, base-frame x (m)."""
    foot_offset_y: tuple[float, float] = (-0.2, 0.2)
    """Front-foot target offset from its default position, base-frame y (m)."""
    foot_offset_z: tuple[float, float] = (-0.2, 0.2)
    """Front-foot target offset from its default position, base-frame z (m)."""
    min_foot_sep_y: float = 0.15
    """Constraint p_rf,y < p_lf,y - min_foot_sep_y (m)."""
    max_tries: int = 16
    """Rejection-sampling attempts for the separation constraint before projecting."""
    single_axis_prob: float = 0.0
    """Our choice (paper silent): probability that a draw keeps only one of the `n_vel` velocity
    entries (v_x, v_y or w_z, picked uniformly) and sets the others to their default (zero), so the
    policy meets pure sideways, backwards and turning commands alone, as Table II evaluates them."""
    stand_prob: float = 0.0
    """Our choice (paper silent): probability that a draw sets every velocity entry to its default
    (zero: stand still while the front feet track their targets). Drawn before `single_axis_prob`."""
    n_vel: int = 3
    """The first `n_vel` command entries are the velocities that `single_axis_prob`/`stand_prob` act on."""
    resample_steps: int = 500
    """Our choice (paper silent): resample every 500 steps (10 s at dt = 0.02); <= 0: on reset only."""
    seed: int = 0
    """RNG seed of the command stream."""

    def low_high(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) arrays (9,) of the offsets added to `command_default` (COMMAND_LAYOUT order)."""
        foot = [self.foot_offset_x, self.foot_offset_y, self.foot_offset_z]
        ranges = [self.vx_range, self.vy_range, self.wz_range, *foot, *foot]
        arr = np.array(ranges, dtype=np.float32)
        return arr[:, 0].copy(), arr[:, 1].copy()


def command_default(default_foot_pos: np.ndarray) -> np.ndarray:
    """Center of the command distribution: zero velocities + default (p_lf, p_rf) in the base frame.

    `default_foot_pos` is (2, 3) or (nbatch, 2, 3), left front foot first; returns (nbatch, 9).
    """
    p = np.asarray(default_foot_pos, dtype=np.float32)
    if p.ndim == 2:
        p = p[None]
    if p.ndim != 3 or p.shape[1:] != (2, 3):
        raise ValueError(
            f"kernels/commands.py command_default: default_foot_pos must be (2, 3) or (nbatch, 2, 3), "
            f"got {np.shape(default_foot_pos)}"
        )
    return np.concatenate([np.zeros((p.shape[0], 3), np.float32), p.reshape(p.shape[0], 6)], axis=1)


@wp.kernel
def sample_commands(
    # In:
    seed: int,
    sep_left_col: int,
    sep_right_col: int,
    min_sep: float,
    max_tries: int,
    n_vel: int,
    single_axis_prob: float,
    stand_prob: float,
    cmd_default: wp.array2d[float],
    cmd_low: wp.array2d[float],
    cmd_high: wp.array2d[float],
    mask_in: wp.array[int],
    # Out:
    rng_counter_out: wp.array[int],
    command_out: wp.array2d[float],
):
    """Resamples command_out[w] where mask_in[w] != 0; launch (nworld,).

    command[k] = cmd_default[k] + U(cmd_low[k], cmd_high[k]); then, if sep_left_col >= 0, enforces
    command[sep_right_col] < command[sep_left_col] - min_sep (rejection, then projection).
    With probability stand_prob the first n_vel entries are set to their default; else with
    probability single_axis_prob all but one of them (picked uniformly). No extra random draw is
    made when both probabilities are 0, so such runs keep the command stream of earlier versions.
    """
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    nworld = mask_in.shape[0]
    rng = wp.rand_init(seed, worldid + rng_counter_out[worldid] * nworld)
    rng_counter_out[worldid] = rng_counter_out[worldid] + 1

    d = worldid % cmd_default.shape[0]
    r = worldid % cmd_low.shape[0]
    for k in range(command_out.shape[1]):
        command_out[worldid, k] = cmd_default[d, k] + wp.randf(rng, cmd_low[r, k], cmd_high[r, k])

    if n_vel > 0 and (stand_prob > 0.0 or single_axis_prob > 0.0):
        u = wp.randf(rng)
        keep = int(-1)  # noqa: UP018 (Warp: dynamic, not constant); -1 = none kept (stand)
        if u >= stand_prob:
            keep = n_vel  # all kept
            if u < stand_prob + single_axis_prob:
                keep = int(wp.randf(rng) * float(n_vel))
                keep = wp.min(keep, n_vel - 1)
        if keep < n_vel:
            for k in range(n_vel):
                if k != keep:
                    command_out[worldid, k] = cmd_default[d, k]

    if sep_left_col < 0:
        return
    yl = command_out[worldid, sep_left_col]
    yr = command_out[worldid, sep_right_col]
    for _ in range(max_tries):
        if yr < yl - min_sep:
            break
        yl = cmd_default[d, sep_left_col] + wp.randf(rng, cmd_low[r, sep_left_col], cmd_high[r, sep_left_col])
        yr = cmd_default[d, sep_right_col] + wp.randf(
            rng, cmd_low[r, sep_right_col], cmd_high[r, sep_right_col]
        )
    if yr >= yl - min_sep:
        mid = 0.5 * (yl + yr)
        half = 0.5 * min_sep + 0.001
        yl = mid + half
        yr = mid - half
    command_out[worldid, sep_left_col] = yl
    command_out[worldid, sep_right_col] = yr


@wp.kernel
def resample_timer(
    # In:
    resample_steps: int,
    reset_in: wp.array[int],
    # Out:
    timer_out: wp.array[int],
    mask_out: wp.array[int],
):
    """Counts control steps per world; mask = 1 (and timer = 0) on reset or every resample_steps.

    Launch (nworld,) once per control step. resample_steps <= 0 resamples on reset only.
    """
    worldid = wp.tid()
    t = timer_out[worldid] + 1
    m = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if reset_in[worldid] != 0 or (resample_steps > 0 and t >= resample_steps):
        m = 1
        t = 0
    timer_out[worldid] = t
    mask_out[worldid] = m


class CommandSampler:
    """Owns `command` (nworld, ncmd), `mask`, `timer` and `rng_counter` (nworld,) int buffers.

    `cmd_default` is (ncmd,) or (nbatch, ncmd) (see `command_default`); `cmd_low`/`cmd_high`
    default to `cfg.low_high()` (HeLoM layout). `sep_cols = None` disables the foot constraint.
    """

    def __init__(
        self,
        nworld: int,
        cfg: CommandConfig,
        *,
        cmd_default: np.ndarray,
        cmd_low: np.ndarray | None = None,
        cmd_high: np.ndarray | None = None,
        sep_cols: tuple[int, int] | None = (P_LF_Y, P_RF_Y),
        device: wp.DeviceLike = None,
    ) -> None:
        self.device = wp.get_device(device)
        self.nworld = nworld
        self.cfg = cfg
        default = np.atleast_2d(np.asarray(cmd_default, dtype=np.float32))
        self.ncmd = default.shape[1]
        if cmd_low is None or cmd_high is None:
            cmd_low, cmd_high = cfg.low_high()
        low, high = self._check_ranges(cmd_low, cmd_high)
        if sep_cols is not None and not all(0 <= c < self.ncmd for c in sep_cols):
            raise ValueError(
                f"kernels/commands.py CommandSampler: sep_cols {sep_cols} outside [0, {self.ncmd})"
            )
        if not 0 <= cfg.n_vel <= self.ncmd:
            raise ValueError(f"kernels/commands.py CommandConfig.n_vel: {cfg.n_vel} outside [0, {self.ncmd}]")
        probs = (cfg.stand_prob, cfg.single_axis_prob)
        if min(probs) < 0.0 or sum(probs) > 1.0:
            raise ValueError(
                "kernels/commands.py CommandConfig: stand_prob and single_axis_prob must be >= 0 with "
                f"a sum <= 1, got {cfg.stand_prob} and {cfg.single_axis_prob}"
            )
        self.sep_cols = (-1, -1) if sep_cols is None else (int(sep_cols[0]), int(sep_cols[1]))
        self.cmd_default = wp.array(default, dtype=float, device=self.device)
        self.cmd_low = wp.array(low, dtype=float, device=self.device)
        self.cmd_high = wp.array(high, dtype=float, device=self.device)
        self.command = wp.zeros((nworld, self.ncmd), dtype=float, device=self.device)
        self.mask = wp.zeros(nworld, dtype=int, device=self.device)
        self.timer = wp.zeros(nworld, dtype=int, device=self.device)
        self.rng_counter = wp.zeros(nworld, dtype=int, device=self.device)
        self.command_torch: torch.Tensor = wp.to_torch(self.command)

    def _check_ranges(self, cmd_low: np.ndarray, cmd_high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        low = np.atleast_2d(np.asarray(cmd_low, dtype=np.float32))
        high = np.atleast_2d(np.asarray(cmd_high, dtype=np.float32))
        if low.shape != high.shape or low.shape[1] != self.ncmd:
            raise ValueError(
                f"kernels/commands.py CommandSampler: cmd_low/cmd_high must both be ({self.ncmd},) "
                f"or (nbatch, {self.ncmd}), got {low.shape} and {high.shape}"
            )
        if (low > high).any():
            raise ValueError("kernels/commands.py CommandSampler: cmd_low must be <= cmd_high")
        return low, high

    def set_ranges(self, cmd_low: np.ndarray, cmd_high: np.ndarray) -> None:
        """Replaces the ranges in place (same number of rows), e.g. for evaluation ranges."""
        low, high = self._check_ranges(cmd_low, cmd_high)
        if low.shape[0] != self.cmd_low.shape[0]:
            raise ValueError(
                f"kernels/commands.py CommandSampler.set_ranges: expected {self.cmd_low.shape[0]} "
                f"rows, got {low.shape[0]}"
            )
        self.cmd_low.assign(low)
        self.cmd_high.assign(high)

    def resample(self, mask: wp.array) -> None:
        """Draws new commands for the worlds with mask != 0 ((nworld,) int)."""
        cfg = self.cfg
        wp.launch(
            sample_commands,
            dim=self.nworld,
            inputs=[
                int(cfg.seed),
                self.sep_cols[0],
                self.sep_cols[1],
                float(cfg.min_foot_sep_y),
                int(cfg.max_tries),
                int(cfg.n_vel),
                float(cfg.single_axis_prob),
                float(cfg.stand_prob),
                self.cmd_default,
                self.cmd_low,
                self.cmd_high,
                mask,
            ],
            outputs=[self.rng_counter, self.command],
            device=self.device,
        )

    def step(self, reset_mask: wp.array) -> None:
        """Advances the timer and resamples the worlds that were reset or whose timer expired."""
        wp.launch(
            resample_timer,
            dim=self.nworld,
            inputs=[int(self.cfg.resample_steps), reset_mask],
            outputs=[self.timer, self.mask],
            device=self.device,
        )
        self.resample(self.mask)
