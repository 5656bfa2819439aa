"""Small `@wp.func` helpers shared by the kernels of this package.

Quaternions are MuJoCo's (w, x, y, z), also when stored in a `wp.quat` (so `q[0]` is w), which is
not Warp's own (x, y, z, w) convention: never use `wp.quat_rotate` on MuJoCo quaternions.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

vec10 = wp.types.vector(length=10, dtype=float)
"""Same layout as mujoco_warp's vec10 (actuator_gainprm / actuator_biasprm element type)."""


@wp.func
def quat_rotate(q: wp.quat, v: wp.vec3) -> wp.vec3:
    """Rotates `v` by the unit (w, x, y, z) quaternion `q` (body frame -> world frame)."""
    s = q[0]
    u = wp.vec3(q[1], q[2], q[3])
    return 2.0 * wp.dot(u, v) * u + (s * s - wp.dot(u, u)) * v + 2.0 * s * wp.cross(u, v)


@wp.func
def quat_rotate_inv(q: wp.quat, v: wp.vec3) -> wp.vec3:
    """Rotates `v` by the inverse of the unit (w, x, y, z) quaternion `q` (world -> body frame)."""
    s = q[0]
    u = wp.vec3(q[1], q[2], q[3])
    return 2.0 * wp.dot(u, v) * u + (s * s - wp.dot(u, u)) * v - 2.0 * s * wp.cross(u, v)


@wp.func
def quat_yaw(q: wp.quat) -> float:
    """Yaw (rotation about world z, ZYX Euler convention) of the (w, x, y, z) quaternion `q`."""
    w = q[0]
    x = q[1]
    y = q[2]
    z = q[3]
    return wp.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@wp.func
def projected_gravity(q: wp.quat) -> wp.vec3:
    """Unit gravity direction (0, 0, -1) expressed in the frame of the body with orientation `q`."""
    return quat_rotate_inv(q, wp.vec3(0.0, 0.0, -1.0))


@wp.func
def wrap_to_pi(a: float) -> float:
    """Maps the angle `a` (rad) to [-pi, pi)."""
    two_pi = 2.0 * wp.pi
    return a - two_pi * wp.floor((a + wp.pi) / two_pi)


@wp.func
def free_quat(qpos: wp.array2d[float], worldid: int, qposadr: int) -> wp.quat:
    """Normalized (w, x, y, z) quaternion of the free joint whose qpos starts at `qposadr`."""
    a = qposadr + 3
    q = wp.quat(qpos[worldid, a], qpos[worldid, a + 1], qpos[worldid, a + 2], qpos[worldid, a + 3])
    return wp.normalize(q)
