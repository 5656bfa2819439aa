"""Command-based curriculum: EMA-of-success levels per dimension and per-world target sampling.

HeLoM (section III-C.2) discretizes the Planner's target y displacement (6 m range) and target yaw
(+-180 deg) into 5 levels each, adjusted independently from an EMA of success. Generic here: ndim
dimensions, nlevel levels, ranges are inputs.

What a level means: dimension d has a full range [lo_d, hi_d] around a center c_d. At level
l in {0, ..., nlevel-1} targets are drawn uniformly from
    [c_d - f (c_d - lo_d), c_d + f (hi_d - c_d)],  f = (l + 1) / nlevel,
so the range grows cumulatively (easy targets stay in the mix) and the top level is the full range.

Levels live in (ngroup, ndim) arrays; world w belongs to group w % ngroup: ngroup = 1 is one global
curriculum, ngroup = nworld a per-world one. Only episodes whose target was drawn at the group's
current level count towards its EMA, so a level change is judged on episodes of the new level.
EMA per finished episode with weight alpha; n episodes finishing in one update with mean success s
move the EMA by (1 - (1 - alpha)^n) (s - ema), i.e. exactly n sequential updates when all n agree.
After a level change the EMA restarts at the midpoint of the two thresholds.

Why a level may wait (`min_episodes_per_world`): episodes of a fixed length (the Planner's 25 s, no
early end on success) finish early only when they fail (the object tilts, the robot falls), so the
first episodes to finish after a level change, or after an env is built (a resumed run), are
failures and the EMA read then is biased low: the HeLoM run of 2026-12-24 fell from level 4 to 0
within 55 iterations of a resume and took 450 iterations to climb back
(assets/checkpoints/planner/README.md). With the option set, a level moves only once that many
episodes per world of the group have been counted since the last change or since the env was built
(1.0: one generation, after which endings of every kind arrive at their steady rates).
"""

import dataclasses

import numpy as np
import torch
import warp as wp

wp.set_module_options({"enable_backward": False})

PLANNER_TARGET_LO: tuple[float, float] = (-3.0, -float(np.pi))
"""Full range low ends of the Planner targets [y displacement (m), yaw (rad)] (our centering of the 6 m)."""
PLANNER_TARGET_HI: tuple[float, float] = (3.0, float(np.pi))
"""Full range high ends of the Planner targets [y displacement (m), yaw (rad)]."""


@dataclasses.dataclass(frozen=True)
class CurriculumConfig:
    """Level count (paper: 5) and EMA/threshold constants (paper silent: our choices)."""

    nlevel: int = 5
    """Number of levels per dimension."""
    ema_alpha: float = 0.05
    """EMA weight of one finished episode."""
    up_threshold: float = 0.8
    """Raise the level when the success EMA exceeds this."""
    down_threshold: float = 0.3
    """Lower the level when the success EMA falls below this."""
    min_episodes_per_world: float = 0.0
    """Move a level only after this many counted episodes per world of the group since the last
    change or since the env was built (module doc; 0: after any update)."""
    seed: int = 0
    """RNG seed of the target stream."""


@wp.kernel
def curriculum_sample(
    # In:
    seed: int,
    nlevel: int,
    range_lo: wp.array[float],
    range_hi: wp.array[float],
    center: wp.array[float],
    level_in: wp.array2d[int],
    mask_in: wp.array[int],
    # Out:
    rng_counter_out: wp.array[int],
    target_out: wp.array2d[float],
    target_level_out: wp.array2d[int],
):
    """Draws target_out[w, d] from the current level of group w % ngroup where mask != 0; launch (nworld,)."""
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    rng = wp.rand_init(seed, worldid + rng_counter_out[worldid] * mask_in.shape[0])
    rng_counter_out[worldid] = rng_counter_out[worldid] + 1
    g = worldid % level_in.shape[0]
    for d in range(target_out.shape[1]):
        lvl = level_in[g, d]
        f = float(lvl + 1) / float(nlevel)
        c = center[d]
        lo = c - f * (c - range_lo[d])
        hi = c + f * (range_hi[d] - c)
        target_out[worldid, d] = wp.randf(rng, lo, hi)
        target_level_out[worldid, d] = lvl


@wp.kernel
def curriculum_accumulate(
    # In:
    done_in: wp.array[int],
    success_in: wp.array2d[float],
    target_level_in: wp.array2d[int],
    level_in: wp.array2d[int],
    # Out:
    count_out: wp.array2d[float],
    success_sum_out: wp.array2d[float],
):
    """Adds finished episodes (done != 0) drawn at the current level to their group; launch (nworld, ndim).

    success_in[w, d] is the success of dimension d (0 or 1, or a fraction).
    """
    worldid, d = wp.tid()
    if done_in[worldid] == 0:
        return
    g = worldid % level_in.shape[0]
    if target_level_in[worldid, d] != level_in[g, d]:
        return
    wp.atomic_add(count_out, g, d, 1.0)
    wp.atomic_add(success_sum_out, g, d, success_in[worldid, d])


@wp.kernel
def curriculum_update(
    # In:
    nlevel: int,
    ema_alpha: float,
    up_threshold: float,
    down_threshold: float,
    min_count: float,
    # Out:
    count_out: wp.array2d[float],
    success_sum_out: wp.array2d[float],
    ema_out: wp.array2d[float],
    level_out: wp.array2d[int],
    since_out: wp.array2d[float],
):
    """Folds the accumulated episodes into the EMA, moves the level (once `since` >= min_count), clears
    sums; launch (ngroup, ndim)."""
    g, d = wp.tid()
    n = count_out[g, d]
    if n <= 0.0:
        return
    mean = success_sum_out[g, d] / n
    count_out[g, d] = 0.0
    success_sum_out[g, d] = 0.0
    k = 1.0 - wp.pow(1.0 - ema_alpha, n)
    ema = ema_out[g, d] + k * (mean - ema_out[g, d])
    lvl = level_out[g, d]
    since = since_out[g, d] + n
    mid = 0.5 * (up_threshold + down_threshold)
    if since >= min_count:
        if ema > up_threshold and lvl < nlevel - 1:
            lvl = lvl + 1
            ema = mid
            since = 0.0
        elif ema < down_threshold and lvl > 0:
            lvl = lvl - 1
            ema = mid
            since = 0.0
    ema_out[g, d] = ema
    level_out[g, d] = lvl
    since_out[g, d] = since


class Curriculum:
    """Owns `level`, `ema` (ngroup, ndim), `target`, `target_level` (nworld, ndim) and the RNG counter.

    Per step: `update(done, success)` for the finished episodes, then `sample(mask)` for the worlds
    that need a new target. `center` defaults to the middle of each range.
    """

    def __init__(
        self,
        nworld: int,
        cfg: CurriculumConfig,
        *,
        range_lo: np.ndarray,
        range_hi: np.ndarray,
        center: np.ndarray | None = None,
        ngroup: int = 1,
        device: wp.DeviceLike = None,
    ) -> None:
        self.device = wp.get_device(device)
        lo = np.asarray(range_lo, np.float32)
        hi = np.asarray(range_hi, np.float32)
        c = 0.5 * (lo + hi) if center is None else np.asarray(center, np.float32)
        if lo.ndim != 1 or lo.shape != hi.shape or c.shape != lo.shape or not ((lo <= c) & (c <= hi)).all():
            raise ValueError(
                f"kernels/curriculum.py Curriculum: need 1-D range_lo <= center <= range_hi of equal "
                f"length, got {lo}, {c}, {hi}"
            )
        if (
            cfg.nlevel < 1
            or not 0.0 < cfg.ema_alpha <= 1.0
            or cfg.down_threshold >= cfg.up_threshold
            or cfg.min_episodes_per_world < 0.0
        ):
            raise ValueError(f"kernels/curriculum.py Curriculum: bad config {cfg}")
        if not 1 <= ngroup <= nworld:
            raise ValueError(
                f"kernels/curriculum.py Curriculum: ngroup must be in [1, {nworld}], got {ngroup}"
            )
        self.nworld = nworld
        self.cfg = cfg
        self.ndim = lo.shape[0]
        self.range_lo = wp.array(lo, dtype=float, device=self.device)
        self.range_hi = wp.array(hi, dtype=float, device=self.device)
        self.center = wp.array(c, dtype=float, device=self.device)
        shape_g = (ngroup, self.ndim)
        self.level = wp.zeros(shape_g, dtype=int, device=self.device)
        mid = 0.5 * (cfg.up_threshold + cfg.down_threshold)
        self.ema = wp.array(np.full(shape_g, mid, np.float32), dtype=float, device=self.device)
        self.count = wp.zeros(shape_g, dtype=float, device=self.device)
        self.success_sum = wp.zeros(shape_g, dtype=float, device=self.device)
        # Episodes counted since the last level change or since this object was built; not kept by
        # light checkpoints on purpose (a resumed run waits its generation too, module doc).
        self.since = wp.zeros(shape_g, dtype=float, device=self.device)
        self.min_count = float(cfg.min_episodes_per_world) * nworld / ngroup
        self.target = wp.zeros((nworld, self.ndim), dtype=float, device=self.device)
        self.target_level = wp.zeros((nworld, self.ndim), dtype=int, device=self.device)
        self.rng_counter = wp.zeros(nworld, dtype=int, device=self.device)
        self.target_torch: torch.Tensor = wp.to_torch(self.target)
        self.level_torch: torch.Tensor = wp.to_torch(self.level)

    def update(self, done: wp.array, success: wp.array) -> None:
        """Counts the finished episodes (done (nworld,) int, success (nworld, ndim) float), moves levels."""
        if success.shape != (self.nworld, self.ndim):
            raise ValueError(
                f"kernels/curriculum.py Curriculum.update: success must be ({self.nworld}, "
                f"{self.ndim}), got {success.shape}"
            )
        wp.launch(
            curriculum_accumulate,
            dim=(self.nworld, self.ndim),
            inputs=[done, success, self.target_level, self.level],
            outputs=[self.count, self.success_sum],
            device=self.device,
        )
        c = self.cfg
        wp.launch(
            curriculum_update,
            dim=self.level.shape,
            inputs=[
                int(c.nlevel),
                float(c.ema_alpha),
                float(c.up_threshold),
                float(c.down_threshold),
                self.min_count,
            ],
            outputs=[self.count, self.success_sum, self.ema, self.level, self.since],
            device=self.device,
        )

    def sample(self, mask: wp.array) -> None:
        """Draws new targets for the worlds with mask != 0 ((nworld,) int)."""
        wp.launch(
            curriculum_sample,
            dim=self.nworld,
            inputs=[
                int(self.cfg.seed),
                int(self.cfg.nlevel),
                self.range_lo,
                self.range_hi,
                self.center,
                self.level,
                mask,
            ],
            outputs=[self.rng_counter, self.target, self.target_level],
            device=self.device,
        )
