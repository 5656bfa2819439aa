"""Domain randomization of HeLoM Table IV, written into batched mujoco_warp Model arrays.

A mujoco_warp Model field is per-world when its leading dim is nworld (create it with
`mjw.put_model(mjm, batch_sizes=batch_sizes(nworld))`); its kernels index `worldid % shape[0]`.
The kernels read nominal values from separate arrays (copies taken before any randomization) and
overwrite the randomized fields only for the worlds whose mask is non-zero.

What is sampled (one draw per world and parameter, shared by all listed geoms/bodies/actuators, so
that one row of `params` describes a world exactly; our choice, the paper does not say):
  friction       slide friction of every listed geom (spin/roll keep their nominal values). MuJoCo
                 combines the two geoms of a contact with max(), so list the ground as well.
  com shift      added to body_ipos of one body (the base)
  mass scale     multiplies body_mass of the listed bodies
  inertia scale  multiplies body_inertia of the listed bodies (independent of the mass scale)
  kp, kd scale   two independent scales; position actuators get gainprm[0] = kp s_kp,
                 biasprm[1] = -kp s_kp, biasprm[2] = -kd s_kd (kp, kd read from the nominal arrays)
Derived fields (body_subtreemass, body_invweight0, dof_invweight0) are not updated; they only enter
constraint regularization. Call `mujoco_warp.set_const` afterwards if they must follow (they must
then be batched too).

RNG: wp.rand_init(seed + salt, w + counter[w] * nworld) per kernel, counter advanced once per
randomization by `advance_rng_counter`, so results are reproducible from the seed.
"""

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
import warp as wp

from kernels.math import vec10

wp.set_module_options({"enable_backward": False})


DR_PARAMS: tuple[str, ...] = (
    "friction",
    "com_x",
    "com_y",
    "com_z",
    "mass_scale",
    "inertia_scale",
    "kp_scale",
    "kd_scale",
)
"""Columns of the per-world `params` buffer (also the tail of the privileged observation)."""

BATCHED_FIELDS: tuple[str, ...] = (
    "geom_friction",
    "body_ipos",
    "body_mass",
    "body_inertia",
    "actuator_gainprm",
    "actuator_biasprm",
)
"""mujoco_warp Model fields written here; they must have leading dim nworld."""

_COL_FRICTION = DR_PARAMS.index("friction")
_COL_COM = DR_PARAMS.index("com_x")
_COL_KP = DR_PARAMS.index("kp_scale")
_SALT_FRICTION = 0
_SALT_BODY = 1_000_003
_SALT_GAINS = 2_000_006


def batch_sizes(nworld: int) -> dict[str, int]:
    """`batch_sizes` argument of `mujoco_warp.put_model` that makes every BATCHED_FIELDS per-world."""
    return {name: nworld for name in BATCHED_FIELDS}


@dataclasses.dataclass(frozen=True)
class DomainRandConfig:
    """Table IV ranges (uniform) and the seed."""

    friction: tuple[float, float] = (0.4, 1.2)
    """Slide friction coefficient."""
    com_x: tuple[float, float] = (-0.2, 0.1)
    """Base COM shift along body x (m)."""
    com_y: tuple[float, float] = (-0.1, 0.1)
    """Base COM shift along body y (m)."""
    com_z: tuple[float, float] = (-0.1, 0.1)
    """Base COM shift along body z (m)."""
    mass_scale: tuple[float, float] = (0.9, 1.1)
    """Link mass scale."""
    inertia_scale: tuple[float, float] = (0.9, 1.1)
    """Link inertia scale."""
    kp_kd_scale: tuple[float, float] = (0.9, 1.1)
    """Scale of the actuator kp and (independently drawn) kd; nominal kp = 100, kd = 2 on Daisy."""
    seed: int = 0
    """RNG seed of the randomization stream."""


@wp.kernel
def randomize_geom_friction(
    # In:
    seed: int,
    friction_lo: float,
    friction_hi: float,
    geom_id: wp.array[int],
    geom_friction_nominal: wp.array2d[wp.vec3],
    param_col: int,
    mask_in: wp.array[int],
    rng_counter_in: wp.array[int],
    # Out:
    geom_friction_out: wp.array2d[wp.vec3],
    params_out: wp.array2d[float],
):
    """Slide friction ~ U(lo, hi), one per world, on the listed geoms; launch (nworld,).

    params_out[w, param_col] = the friction (skipped when param_col < 0).
    """
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    rng = wp.rand_init(seed, worldid + rng_counter_in[worldid] * mask_in.shape[0])
    mu = wp.randf(rng, friction_lo, friction_hi)
    nom = worldid % geom_friction_nominal.shape[0]
    for i in range(geom_id.shape[0]):
        g = geom_id[i]
        f = geom_friction_nominal[nom, g]
        geom_friction_out[worldid, g] = wp.vec3(mu, f[1], f[2])
    if param_col >= 0:
        params_out[worldid, param_col] = mu


@wp.kernel
def randomize_body(
    # In:
    seed: int,
    com_lo: wp.vec3,
    com_hi: wp.vec3,
    mass_lo: float,
    mass_hi: float,
    inertia_lo: float,
    inertia_hi: float,
    com_bodyid: int,
    body_id: wp.array[int],
    body_ipos_nominal: wp.array2d[wp.vec3],
    body_mass_nominal: wp.array2d[float],
    body_inertia_nominal: wp.array2d[wp.vec3],
    param_col: int,
    mask_in: wp.array[int],
    rng_counter_in: wp.array[int],
    # Out:
    body_ipos_out: wp.array2d[wp.vec3],
    body_mass_out: wp.array2d[float],
    body_inertia_out: wp.array2d[wp.vec3],
    params_out: wp.array2d[float],
):
    """COM shift of `com_bodyid` (skipped if < 0), mass and inertia scales of `body_id`; launch (nworld,).

    params_out[w, param_col : param_col + 5] = [com_x, com_y, com_z, mass_scale, inertia_scale].
    """
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    rng = wp.rand_init(seed, worldid + rng_counter_in[worldid] * mask_in.shape[0])
    shift = wp.vec3(
        wp.randf(rng, com_lo[0], com_hi[0]),
        wp.randf(rng, com_lo[1], com_hi[1]),
        wp.randf(rng, com_lo[2], com_hi[2]),
    )
    s_mass = wp.randf(rng, mass_lo, mass_hi)
    s_inertia = wp.randf(rng, inertia_lo, inertia_hi)

    if com_bodyid >= 0:
        body_ipos_out[worldid, com_bodyid] = (
            body_ipos_nominal[worldid % body_ipos_nominal.shape[0], com_bodyid] + shift
        )
    nm = worldid % body_mass_nominal.shape[0]
    ni = worldid % body_inertia_nominal.shape[0]
    for i in range(body_id.shape[0]):
        b = body_id[i]
        body_mass_out[worldid, b] = body_mass_nominal[nm, b] * s_mass
        body_inertia_out[worldid, b] = body_inertia_nominal[ni, b] * s_inertia
    if param_col >= 0:
        params_out[worldid, param_col] = shift[0]
        params_out[worldid, param_col + 1] = shift[1]
        params_out[worldid, param_col + 2] = shift[2]
        params_out[worldid, param_col + 3] = s_mass
        params_out[worldid, param_col + 4] = s_inertia


@wp.kernel
def randomize_actuator_gains(
    # In:
    seed: int,
    scale_lo: float,
    scale_hi: float,
    actuator_id: wp.array[int],
    actuator_gainprm_nominal: wp.array2d[vec10],
    actuator_biasprm_nominal: wp.array2d[vec10],
    param_col: int,
    mask_in: wp.array[int],
    rng_counter_in: wp.array[int],
    # Out:
    actuator_gainprm_out: wp.array2d[vec10],
    actuator_biasprm_out: wp.array2d[vec10],
    params_out: wp.array2d[float],
):
    """kp, kd scales ~ U(lo, hi) (independent) on the listed position actuators; launch (nworld,).

    kp = gainprm_nominal[0], kd = -biasprm_nominal[2]; params_out[w, param_col : +2] = [s_kp, s_kd].
    """
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    rng = wp.rand_init(seed, worldid + rng_counter_in[worldid] * mask_in.shape[0])
    s_kp = wp.randf(rng, scale_lo, scale_hi)
    s_kd = wp.randf(rng, scale_lo, scale_hi)
    ng = worldid % actuator_gainprm_nominal.shape[0]
    nb = worldid % actuator_biasprm_nominal.shape[0]
    for i in range(actuator_id.shape[0]):
        a = actuator_id[i]
        gain = actuator_gainprm_nominal[ng, a]
        bias = actuator_biasprm_nominal[nb, a]
        kp = gain[0] * s_kp
        kd = -bias[2] * s_kd
        gain[0] = kp
        bias[1] = -kp
        bias[2] = -kd
        actuator_gainprm_out[worldid, a] = gain
        actuator_biasprm_out[worldid, a] = bias
    if param_col >= 0:
        params_out[worldid, param_col] = s_kp
        params_out[worldid, param_col + 1] = s_kd


@wp.kernel
def advance_rng_counter(
    # In:
    mask_in: wp.array[int],
    # Out:
    rng_counter_out: wp.array[int],
):
    """counter[w] += 1 where mask != 0 (after all randomization kernels of one reset); launch (nworld,)."""
    worldid = wp.tid()
    if mask_in[worldid] != 0:
        rng_counter_out[worldid] = rng_counter_out[worldid] + 1


def _ids(name: str, values: Sequence[int] | np.ndarray | None, n: int, start: int, device) -> wp.array:
    arr = np.arange(start, n) if values is None else np.asarray(values)
    if arr.ndim != 1 or not np.issubdtype(arr.dtype, np.integer) or (arr < 0).any() or (arr >= n).any():
        raise ValueError(
            f"kernels/domain_rand.py DomainRandomizer: {name} must be 1-D ints in [0, {n}), got {arr!r}"
        )
    return wp.array(arr.astype(np.int32), dtype=int, device=device)


class DomainRandomizer:
    """Randomizes the BATCHED_FIELDS of a mujoco_warp Model in place and owns `params` (nworld, 8).

    Nominal values are copied from `m` at construction. Defaults: every geom (ground included),
    every body but the world body, every actuator. Before the first `randomize`, `params` holds the
    nominal row [friction of geom_id[0], 0, 0, 0, 1, 1, 1, 1].
    """

    def __init__(
        self,
        m: Any,
        nworld: int,
        cfg: DomainRandConfig,
        *,
        com_bodyid: int,
        geom_id: Sequence[int] | np.ndarray | None = None,
        body_id: Sequence[int] | np.ndarray | None = None,
        actuator_id: Sequence[int] | np.ndarray | None = None,
        device: wp.DeviceLike = None,
    ) -> None:
        self.device = wp.get_device(device)
        for name in BATCHED_FIELDS:
            arr = getattr(m, name)
            if arr.shape[0] != nworld:
                raise ValueError(
                    f"kernels/domain_rand.py DomainRandomizer: Model.{name} has leading dim {arr.shape[0]}, "
                    f"expected nworld={nworld}; create the model with "
                    "mjw.put_model(mjm, batch_sizes=batch_sizes(nworld))"
                )
        self.m = m
        self.nworld = nworld
        self.cfg = cfg
        ngeom, nbody, nu = m.geom_friction.shape[1], m.body_mass.shape[1], m.actuator_gainprm.shape[1]
        if not -1 <= com_bodyid < nbody:
            raise ValueError(
                f"kernels/domain_rand.py DomainRandomizer: com_bodyid {com_bodyid} not in [-1, {nbody})"
            )
        self.com_bodyid = int(com_bodyid)
        self.geom_id = _ids("geom_id", geom_id, ngeom, 0, self.device)
        self.body_id = _ids("body_id", body_id, nbody, 1, self.device)
        self.actuator_id = _ids("actuator_id", actuator_id, nu, 0, self.device)
        self.nominal = {name: wp.clone(getattr(m, name)) for name in BATCHED_FIELDS}

        first = self.geom_id.numpy()[0] if self.geom_id.shape[0] else 0
        mu0 = float(self.nominal["geom_friction"].numpy()[0, first][0]) if ngeom else 0.0
        row = np.array([mu0, 0, 0, 0, 1, 1, 1, 1], np.float32)
        self.params = wp.array(np.tile(row, (nworld, 1)), dtype=float, device=self.device)
        self.params_torch: torch.Tensor = wp.to_torch(self.params)
        self.rng_counter = wp.zeros(nworld, dtype=int, device=self.device)

    def randomize(self, mask: wp.array) -> None:
        """Draws new parameters for the worlds with mask != 0 ((nworld,) int) and writes them into m."""
        c, m, nom, dev, n = self.cfg, self.m, self.nominal, self.device, self.nworld
        seed = int(c.seed)
        wp.launch(
            randomize_geom_friction,
            dim=n,
            inputs=[
                seed + _SALT_FRICTION,
                *c.friction,
                self.geom_id,
                nom["geom_friction"],
                _COL_FRICTION,
                mask,
                self.rng_counter,
            ],
            outputs=[m.geom_friction, self.params],
            device=dev,
        )
        com_lo = wp.vec3(c.com_x[0], c.com_y[0], c.com_z[0])
        com_hi = wp.vec3(c.com_x[1], c.com_y[1], c.com_z[1])
        wp.launch(
            randomize_body,
            dim=n,
            inputs=[
                seed + _SALT_BODY,
                com_lo,
                com_hi,
                *c.mass_scale,
                *c.inertia_scale,
                self.com_bodyid,
                self.body_id,
                nom["body_ipos"],
                nom["body_mass"],
                nom["body_inertia"],
                _COL_COM,
                mask,
                self.rng_counter,
            ],
            outputs=[m.body_ipos, m.body_mass, m.body_inertia, self.params],
            device=dev,
        )
        wp.launch(
            randomize_actuator_gains,
            dim=n,
            inputs=[
                seed + _SALT_GAINS,
                *c.kp_kd_scale,
                self.actuator_id,
                nom["actuator_gainprm"],
                nom["actuator_biasprm"],
                _COL_KP,
                mask,
                self.rng_counter,
            ],
            outputs=[m.actuator_gainprm, m.actuator_biasprm, self.params],
            device=dev,
        )
        wp.launch(advance_rng_counter, dim=n, inputs=[mask], outputs=[self.rng_counter], device=dev)
