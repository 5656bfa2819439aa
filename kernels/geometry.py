"""Point-to-surface distances of primitive shapes and object pose helpers (`@wp.func`s).

Distance convention (used by the Planner's r_foot_obj): the *unsigned* Euclidean distance from a
point to the surface of the solid when the point is outside, and 0 when it is inside or on the
surface ("inside = in contact"). A foot pressed into an object therefore reads 0, never negative,
so exp(-d / sigma) saturates at 1 exactly when the foot touches.

Poses are (pos, rot) with `rot` a row-major 3x3 rotation matrix mapping local to world coordinates,
as mujoco_warp's `geom_xmat` / `xmat` (world = rot @ local + pos). Sizes follow MuJoCo's
`geom_size`: box (hx, hy, hz) half extents; cylinder (radius, half height, -); sphere (radius, -, -);
capsule (radius, half length of the segment, -). Other geom types (mesh, ellipsoid, ...) fall back
to their axis-aligned bounding box in the geom frame (`geom_aabb`: center, half size), which
contains the shape, so the fallback distance is a lower bound of the true one.

Quaternions are MuJoCo's (w, x, y, z) (see kernels/math.py).
"""

import warp as wp

from kernels.math import quat_rotate, quat_yaw, wrap_to_pi

wp.set_module_options({"enable_backward": False})

# mujoco.mjtGeom / mujoco_warp GeomType values (kernels/ does not import mujoco).
GEOM_SPHERE = wp.constant(2)
GEOM_CAPSULE = wp.constant(3)
GEOM_CYLINDER = wp.constant(5)
GEOM_BOX = wp.constant(6)


@wp.func
def point_to_local(p: wp.vec3, pos: wp.vec3, rot: wp.mat33) -> wp.vec3:
    """Coordinates of the world point `p` in the frame (pos, rot)."""
    return wp.transpose(rot) @ (p - pos)


@wp.func
def point_box_distance(p: wp.vec3, pos: wp.vec3, rot: wp.mat33, half: wp.vec3) -> float:
    """Distance from `p` to the surface of the box with half extents `half` at (pos, rot); 0 inside."""
    q = point_to_local(p, pos, rot)
    dx = wp.max(wp.abs(q[0]) - half[0], 0.0)
    dy = wp.max(wp.abs(q[1]) - half[1], 0.0)
    dz = wp.max(wp.abs(q[2]) - half[2], 0.0)
    return wp.sqrt(dx * dx + dy * dy + dz * dz)


@wp.func
def point_cylinder_distance(
    p: wp.vec3, pos: wp.vec3, rot: wp.mat33, radius: float, half_height: float
) -> float:
    """Distance from `p` to the surface of the solid cylinder (axis = local z) at (pos, rot); 0 inside."""
    q = point_to_local(p, pos, rot)
    dr = wp.max(wp.sqrt(q[0] * q[0] + q[1] * q[1]) - radius, 0.0)
    dz = wp.max(wp.abs(q[2]) - half_height, 0.0)
    return wp.sqrt(dr * dr + dz * dz)


@wp.func
def point_sphere_distance(p: wp.vec3, pos: wp.vec3, radius: float) -> float:
    """Distance from `p` to the surface of the solid sphere centred at `pos`; 0 inside."""
    return wp.max(wp.length(p - pos) - radius, 0.0)


@wp.func
def point_capsule_distance(
    p: wp.vec3, pos: wp.vec3, rot: wp.mat33, radius: float, half_length: float
) -> float:
    """Distance from `p` to the surface of the capsule (segment along local z) at (pos, rot); 0 inside."""
    q = point_to_local(p, pos, rot)
    z = wp.clamp(q[2], -half_length, half_length)
    return wp.max(wp.length(q - wp.vec3(0.0, 0.0, z)) - radius, 0.0)


@wp.func
def point_geom_distance(
    p: wp.vec3,
    geom_type: int,
    size: wp.vec3,
    aabb_center: wp.vec3,
    aabb_half: wp.vec3,
    pos: wp.vec3,
    rot: wp.mat33,
) -> float:
    """Distance from `p` to a MuJoCo geom's surface (0 inside); unsupported types use their aabb box."""
    if geom_type == GEOM_BOX:
        return point_box_distance(p, pos, rot, size)
    if geom_type == GEOM_CYLINDER:
        return point_cylinder_distance(p, pos, rot, size[0], size[1])
    if geom_type == GEOM_SPHERE:
        return point_sphere_distance(p, pos, size[0])
    if geom_type == GEOM_CAPSULE:
        return point_capsule_distance(p, pos, rot, size[0], size[1])
    return point_box_distance(p, pos + rot @ aabb_center, rot, aabb_half)


@wp.func
def object_yaw(q: wp.quat) -> float:
    """Object yaw (rad): heading of its local x axis about world z (ZYX yaw) of the (w,x,y,z) `q`."""
    return quat_yaw(q)


@wp.func
def yaw_error(target_yaw: float, yaw: float) -> float:
    """Signed yaw error target - current wrapped to [-pi, pi) (e_theta^s; theta_z is its abs)."""
    return wrap_to_pi(target_yaw - yaw)


@wp.func
def object_tilt(q: wp.quat) -> float:
    """Tilt angle (rad, in [0, pi]) between the object's local z axis and world z, any direction.

    This combines rotation about x and y (roll and pitch) and does not depend on the yaw, which is
    what "tilt about the x and y axes" means for an object standing on the ground.
    """
    z = quat_rotate(q, wp.vec3(0.0, 0.0, 1.0))
    return wp.acos(wp.clamp(z[2], -1.0, 1.0))


@wp.func
def yaw_quat(yaw: float) -> wp.quat:
    """(w, x, y, z) quaternion of a rotation by `yaw` about world z."""
    return wp.quat(wp.cos(0.5 * yaw), 0.0, 0.0, wp.sin(0.5 * yaw))
