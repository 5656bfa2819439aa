"""Home stance of Daisy: inverse kinematics of each leg to HEBI's walking-demo foot positions."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from helom.model.daisy import FOOT_RADIUS, LEG_MOUNTS, STANCE_DEPTH, STANCE_RADIUS


def stance_foot_targets(lateral: float = 0.0625) -> np.ndarray:
    """Foot-site targets (6, 3) in the base frame: 0.55 m from the body centre, 0.21 m below the mounts.

    The leg's own geometry puts the foot `lateral` m to the side of its radial line (X5 link
    offsets), so the radial distance is chosen to keep the 0.55 m distance from the centre.
    """
    targets = []
    for leg, yaw, _ in LEG_MOUNTS:
        side = 1.0 if leg % 2 == 1 else -1.0  # left feet sit at -y of their leg frame
        y = -side * lateral
        x = math.sqrt(STANCE_RADIUS**2 - y**2)
        c, s = math.cos(yaw), math.sin(yaw)
        targets.append([c * x - s * y, s * x + c * y, -STANCE_DEPTH])
    return np.asarray(targets)


def solve_home(mjm: mujoco.MjModel, iters: int = 100) -> np.ndarray:
    """Joint angles (18) that put each foot site on its stance target with the base at the origin."""
    d = mujoco.MjData(mjm)
    d.qpos[:] = 0.0
    d.qpos[3] = 1.0
    targets = stance_foot_targets()
    jac = np.zeros((3, mjm.nv))
    for leg_idx, (leg, _, _) in enumerate(LEG_MOUNTS):
        sid = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_SITE, f"L{leg}_foot")
        # Start with the knee bent downward (sign differs left/right), then Gauss-Newton.
        side = -1.0 if leg % 2 == 1 else 1.0
        dofs = [6 + 3 * leg_idx + k for k in range(3)]
        d.qpos[7 + 3 * leg_idx : 10 + 3 * leg_idx] = [0.0, -0.3 * side, 1.5 * side]
        for _ in range(iters):
            mujoco.mj_kinematics(mjm, d)
            mujoco.mj_comPos(mjm, d)
            err = targets[leg_idx] - d.site_xpos[sid]
            if np.linalg.norm(err) < 1e-10:
                break
            mujoco.mj_jacSite(mjm, d, jac, None, sid)
            j = jac[:, dofs]
            step = np.linalg.lstsq(j, err, rcond=None)[0]
            d.qpos[7 + 3 * leg_idx : 10 + 3 * leg_idx] += step
    return d.qpos[7:].copy()


HOME_BASE_HEIGHT = STANCE_DEPTH + FOOT_RADIUS
