"""Object sampling on the device: the GPU twin of `sample_object_params` + `object_batch_arrays`.

`ObjectSampler` redraws the pushed object of the masked worlds inside a captured env step: a box
or cylinder (`sample_primitive_object`: size, mass, COM, friction, restitution and the ground's
friction from `ObjectRanges`, written into the per-world mujoco_warp Model fields exactly as
`object_batch_arrays` computes them on the host, tested against it), or, for an irregular mesh
object, only its friction and the ground's (`sample_object_friction`). Each draw also writes the
packed x_t^p parameter row (kernels.planner_obs.OBJECT_PARAM_LAYOUT) the Planner's critic observes.

Box/cylinder type alternates per world and episode ((world + episode) % 2, so exactly 1:1) when
cylinder_fraction = 0.5, else it is a Bernoulli draw.
"""

from __future__ import annotations

import mujoco
import numpy as np
import warp as wp

from helom.objects.batch import apply_object_batch, object_batch_arrays
from helom.objects.irregular import IrregularObject
from helom.objects.params import ObjectRanges, sample_object_params
from kernels.planner_obs import NOBJECT_PARAM, pack_object_params

wp.set_module_options({"enable_backward": False})

UNUSED_SIZE = 1e-3
"""Size of a world's unused object geom (helom.objects.batch's default): a speck inside the used one."""


@wp.func
def object_contact_friction(mu: float, mu_ground: float, average: int) -> float:
    """Friction the object geoms carry: mu ("max": MuJoCo combines it with the ground's by max), or
    the object-ground contact's (mu + mu_ground) / 2 ("average", the geoms having priority)."""
    if average != 0:
        return 0.5 * (mu + mu_ground)
    return mu


@wp.kernel
def sample_primitive_object(
    # In:
    seed: int,
    body_id: int,
    box_geom: int,
    cylinder_geom: int,
    ground_geom: int,
    dof_adr: int,
    length: wp.vec2,
    width: wp.vec2,
    height: wp.vec2,
    mass_range: wp.vec2,
    friction_range: wp.vec2,
    ground_friction_range: wp.vec2,
    friction_average: int,
    com_lo: wp.vec3,
    com_hi: wp.vec3,
    restitution_range: wp.vec2,
    cylinder_fraction: float,
    unused_size: float,
    world_subtree_base: float,
    mask_in: wp.array[int],
    # Out:
    rng_counter_out: wp.array[int],
    object_type_out: wp.array[int],
    object_size_out: wp.array[wp.vec3],
    object_params_out: wp.array2d[float],
    geom_size_out: wp.array2d[wp.vec3],
    geom_rbound_out: wp.array2d[float],
    geom_aabb_out: wp.array3d[wp.vec3],
    geom_friction_out: wp.array2d[wp.vec3],
    body_mass_out: wp.array2d[float],
    body_inertia_out: wp.array2d[wp.vec3],
    body_ipos_out: wp.array2d[wp.vec3],
    body_subtreemass_out: wp.array2d[float],
    body_invweight0_out: wp.array2d[wp.vec2],
    dof_invweight0_out: wp.array2d[float],
):
    """New box/cylinder in the masked worlds: per-world Model fields as `object_batch_arrays`; (nworld,).

    Sizes are full extents (a cylinder keeps the width as its diameter), inertia is the uniform
    solid's about the (shifted) COM, derived fields (rbound, aabb, subtree mass, invweight0) in
    closed form; object_params_out gets the packed x_t^p row (OBJECT_PARAM_LAYOUT).
    """
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    episode = rng_counter_out[worldid]
    rng = wp.rand_init(seed, worldid + episode * mask_in.shape[0])
    rng_counter_out[worldid] = episode + 1
    # Exactly 1:1 at fraction 0.5: alternate per world and episode; otherwise a Bernoulli draw.
    u_type = wp.randf(rng)
    if cylinder_fraction == 0.5:
        u_type = 0.25 + 0.5 * float((worldid + episode) % 2)
    is_cyl = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if u_type < cylinder_fraction:
        is_cyl = 1
    sx = wp.randf(rng, length[0], length[1])
    sy = wp.randf(rng, width[0], width[1])
    sz = wp.randf(rng, height[0], height[1])
    m = wp.randf(rng, mass_range[0], mass_range[1])
    mu = wp.randf(rng, friction_range[0], friction_range[1])
    mu_ground = wp.randf(rng, ground_friction_range[0], ground_friction_range[1])
    com = wp.vec3(
        wp.randf(rng, com_lo[0], com_hi[0]),
        wp.randf(rng, com_lo[1], com_hi[1]),
        wp.randf(rng, com_lo[2], com_hi[2]),
    )
    e = wp.randf(rng, restitution_range[0], restitution_range[1])
    if is_cyl != 0:
        sx = sy
    size = wp.vec3(sx, sy, sz)
    half = 0.5 * size
    r = half[1]
    hh = half[2]
    inertia = wp.vec3(0.0)
    u = unused_size
    box_size = wp.vec3(u, u, u)
    cyl_size = wp.vec3(u, u, 0.0)
    if is_cyl != 0:
        ixy = m * (3.0 * r * r + sz * sz) / 12.0
        inertia = wp.vec3(ixy, ixy, 0.5 * m * r * r)
        cyl_size = wp.vec3(r, hh, 0.0)
    else:
        inertia = (m / 12.0) * wp.vec3(sy * sy + sz * sz, sx * sx + sz * sz, sx * sx + sy * sy)
        box_size = half
    object_type_out[worldid] = is_cyl
    object_size_out[worldid] = size

    geom_size_out[worldid, box_geom] = box_size
    geom_size_out[worldid, cylinder_geom] = cyl_size
    cyl_half = wp.vec3(cyl_size[0], cyl_size[0], cyl_size[1])
    geom_aabb_out[worldid, box_geom, 0] = wp.vec3(0.0)
    geom_aabb_out[worldid, box_geom, 1] = box_size
    geom_aabb_out[worldid, cylinder_geom, 0] = wp.vec3(0.0)
    geom_aabb_out[worldid, cylinder_geom, 1] = cyl_half
    geom_rbound_out[worldid, box_geom] = wp.length(box_size)
    geom_rbound_out[worldid, cylinder_geom] = wp.sqrt(cyl_size[0] * cyl_size[0] + cyl_size[1] * cyl_size[1])

    mu_contact = object_contact_friction(mu, mu_ground, friction_average)
    for g in range(3):
        gid = box_geom
        val = mu_contact
        if g == 1:
            gid = cylinder_geom
        elif g == 2:
            gid = ground_geom
            val = mu_ground
        f = geom_friction_out[worldid, gid]
        geom_friction_out[worldid, gid] = wp.vec3(val, f[1], f[2])

    body_mass_out[worldid, body_id] = m
    body_inertia_out[worldid, body_id] = inertia
    body_ipos_out[worldid, body_id] = com
    body_subtreemass_out[worldid, body_id] = m
    body_subtreemass_out[worldid, 0] = world_subtree_base + m
    inv_i = wp.vec3(1.0 / inertia[0], 1.0 / inertia[1], 1.0 / inertia[2])
    inv_rot = (inv_i[0] + inv_i[1] + inv_i[2]) / 3.0
    body_invweight0_out[worldid, body_id] = wp.vec2(1.0 / m, inv_rot)
    c0 = com[0] * com[0]
    c1 = com[1] * com[1]
    c2 = com[2] * com[2]
    trans = 1.0 / m + (inv_i[0] * (c1 + c2) + inv_i[1] * (c0 + c2) + inv_i[2] * (c0 + c1)) / 3.0
    for i in range(3):
        dof_invweight0_out[worldid, dof_adr + i] = trans
        dof_invweight0_out[worldid, dof_adr + 3 + i] = inv_rot

    # packed x_t^p parameters: dims (3), mass, com (3), inertia (row-major 3x3), restitution, friction
    for i in range(3):
        object_params_out[worldid, i] = size[i]
        object_params_out[worldid, 4 + i] = com[i]
    object_params_out[worldid, 3] = m
    for i in range(9):
        object_params_out[worldid, 7 + i] = 0.0
    object_params_out[worldid, 7] = inertia[0]
    object_params_out[worldid, 11] = inertia[1]
    object_params_out[worldid, 15] = inertia[2]
    object_params_out[worldid, 16] = e
    object_params_out[worldid, 17] = mu


@wp.kernel
def sample_object_friction(
    # In:
    seed: int,
    object_geom: wp.array[int],
    ground_geom: int,
    friction_range: wp.vec2,
    ground_friction_range: wp.vec2,
    friction_average: int,
    mask_in: wp.array[int],
    # Out:
    rng_counter_out: wp.array[int],
    object_params_out: wp.array2d[float],
    geom_friction_out: wp.array2d[wp.vec3],
):
    """Object (all its geoms) and ground friction in the masked worlds (irregular objects); (nworld,)."""
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    rng = wp.rand_init(seed, worldid + rng_counter_out[worldid] * mask_in.shape[0])
    rng_counter_out[worldid] = rng_counter_out[worldid] + 1
    mu = wp.randf(rng, friction_range[0], friction_range[1])
    mu_ground = wp.randf(rng, ground_friction_range[0], ground_friction_range[1])
    mu_contact = object_contact_friction(mu, mu_ground, friction_average)
    for i in range(object_geom.shape[0]):
        g = object_geom[i]
        f = geom_friction_out[worldid, g]
        geom_friction_out[worldid, g] = wp.vec3(mu_contact, f[1], f[2])
    f = geom_friction_out[worldid, ground_geom]
    geom_friction_out[worldid, ground_geom] = wp.vec3(mu_ground, f[1], f[2])
    object_params_out[worldid, object_params_out.shape[1] - 1] = mu


class ObjectSampler:
    """Owns the per-world object draw: `object_type` (0 box, 1 cylinder), `object_size` (full extents),
    `object_params` (x_t^p rows) and the RNG counter; `sample(mask)` redraws the masked worlds.

    For a primitive scene the constructor makes every object field of `m` per-world (an initial host
    draw with `init_seed`; `seed` seeds the device draws), so construct it before any graph capture.
    `irregular` (the scene's mesh body) keeps its shape and mass; only its friction and the ground's
    are drawn.
    """

    def __init__(
        self,
        m,
        mjm: mujoco.MjModel,
        nworld: int,
        ranges: ObjectRanges,
        *,
        init_seed: int,
        seed: int,
        object_body: int,
        object_geoms: np.ndarray,
        ground_geom: int,
        friction_average: bool,
        irregular: IrregularObject | None = None,
        device: wp.DeviceLike = None,
    ) -> None:
        self.m = m
        self.nworld = n = int(nworld)
        self.ranges = ranges
        self.seed = int(seed)
        self.object_body = int(object_body)
        self.ground_geom = int(ground_geom)
        self.friction_average = int(bool(friction_average))
        self.irregular = irregular
        self.device = wp.get_device(device)
        jnt = int(mjm.body_jntadr[object_body])
        self.object_dofadr = int(mjm.jnt_dofadr[jnt])
        with wp.ScopedDevice(self.device):
            self.rng_counter = wp.zeros(n, dtype=int)
            self.object_type = wp.zeros(n, dtype=int)
            self.object_size = wp.zeros(n, dtype=wp.vec3)
            self.object_params = wp.zeros((n, NOBJECT_PARAM), dtype=float)
            self.object_geoms = wp.array(np.asarray(object_geoms, np.int32), dtype=int)
        if irregular is not None:
            self._init_irregular(irregular)
            return

        def geom(name: str) -> int:
            g = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_GEOM, name)
            if g < 0:
                raise KeyError(f"helom/objects/sampling.py ObjectSampler: the scene has no geom {name!r}")
            return g

        self.box_geom, self.cylinder_geom = geom("object_box"), geom("object_cylinder")
        # Makes every object field per-world (before any step or graph capture); `sample` redraws the rows.
        params = sample_object_params(n, seed=init_seed, ranges=ranges)
        apply_object_batch(
            m,
            object_batch_arrays(
                params,
                mjm,
                self.object_body,
                self.box_geom,
                self.cylinder_geom,
                self.ground_geom,
                friction_average=bool(friction_average),
            ),
        )
        self.world_subtree_base = float(mjm.body_subtreemass[0] - mjm.body_mass[self.object_body])

    def _init_irregular(self, obj: IrregularObject) -> None:
        n = self.nworld
        size = np.tile(np.asarray(obj.size, np.float32), (n, 1))
        packed = pack_object_params(
            size,
            np.full(n, obj.mass),
            np.tile(obj.com, (n, 1)),
            np.tile(obj.inertia, (n, 1, 1)),
            np.zeros(n),
            np.full(n, self.ranges.friction[0]),
        )
        self.object_params.assign(packed)
        self.object_size.assign(size)
        self.object_type.zero_()  # placement treats the mesh as its bounding box

    @property
    def primitive(self) -> bool:
        return self.irregular is None

    def sample(self, mask: wp.array) -> None:
        """New objects (or, irregular: new frictions) in the worlds with mask != 0; (nworld,) launch."""
        m, r, n = self.m, self.ranges, self.nworld
        if not self.primitive:
            wp.launch(
                sample_object_friction,
                dim=n,
                inputs=[
                    self.seed,
                    self.object_geoms,
                    self.ground_geom,
                    wp.vec2(*r.friction),
                    wp.vec2(*r.ground_friction),
                    self.friction_average,
                    mask,
                ],
                outputs=[self.rng_counter, self.object_params, m.geom_friction],
                device=self.device,
            )
            return
        com_lo = wp.vec3(*(c[0] for c in r.com_offset))
        com_hi = wp.vec3(*(c[1] for c in r.com_offset))
        wp.launch(
            sample_primitive_object,
            dim=n,
            inputs=[
                self.seed,
                self.object_body,
                self.box_geom,
                self.cylinder_geom,
                self.ground_geom,
                self.object_dofadr,
                wp.vec2(*r.length),
                wp.vec2(*r.width),
                wp.vec2(*r.height),
                wp.vec2(*r.mass),
                wp.vec2(*r.friction),
                wp.vec2(*r.ground_friction),
                self.friction_average,
                com_lo,
                com_hi,
                wp.vec2(*r.restitution),
                float(r.cylinder_fraction),
                UNUSED_SIZE,
                self.world_subtree_base,
                mask,
            ],
            outputs=[
                self.rng_counter,
                self.object_type,
                self.object_size,
                self.object_params,
                m.geom_size,
                m.geom_rbound,
                m.geom_aabb,
                m.geom_friction,
                m.body_mass,
                m.body_inertia,
                m.body_ipos,
                m.body_subtreemass,
                m.body_invweight0,
                m.dof_invweight0,
            ],
            device=self.device,
        )

    def state_arrays(self) -> dict[str, wp.array]:
        """Checkpoint state (keys as PlannerEnv has always saved them)."""
        return {
            "object_rng": self.rng_counter,
            "object_type": self.object_type,
            "object_size": self.object_size,
            "object_params": self.object_params,
        }
