"""Can a front foot reach its target, and does the controller take it there? (issue 12's foot rows)

Two measurements per target offset of one commanded foot, both in the base frame:

- `reach_error`: how close the leg's own joints, within their limits, can put the foot with the base
  held at the keyframe pose (damped least squares from the keyframe and from seeded random starts).
  Zero means the leg can reach it, so the controller's error there is the policy's. The floor is
  not in it: a target below the standing foot (a negative z offset) asks the other legs to lift the
  base, which this does not judge.
- `hold_target`: the exported controller in plain MuJoCo (`helom.deploy`), standing, with that target
  held; the mean foot position after `settle` s and its error, and the leg's PD target against its
  joint angles (kp * (target - q), the effort the policy asks for). A target the leg can reach, with
  the policy's joint targets where the joints already are, is a target the policy does not ask for;
  a large effort with the foot short of it is a leg held back (contact, torque limit).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

AXES = "xyz"


def leg_joints(mjm: mujoco.MjModel, site: str, base_body: str) -> list[int]:
    """Ids of the hinge and slide joints between body `base_body` and site `site`, base first."""
    sid = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_SITE, site)
    bid = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, base_body)
    if sid < 0 or bid < 0:
        raise ValueError(f"helom/eval/reach.py: the model has no site {site!r} or body {base_body!r}")
    chain, b = [], int(mjm.site_bodyid[sid])
    while b != bid:
        if b == 0:
            raise ValueError(f"helom/eval/reach.py: site {site!r} is not below body {base_body!r}")
        chain.append(b)
        b = int(mjm.body_parentid[b])
    hinge = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    return [
        j
        for b in reversed(chain)
        for j in range(mjm.njnt)
        if mjm.jnt_bodyid[j] == b and int(mjm.jnt_type[j]) in hinge
    ]


def _foot_in_base(d: mujoco.MjData, sid: int, bid: int) -> np.ndarray:
    return d.xmat[bid].reshape(3, 3).T @ (d.site_xpos[sid] - d.xpos[bid])


def _at_keyframe(mjm: mujoco.MjModel, keyframe: str) -> mujoco.MjData:
    d = mujoco.MjData(mjm)
    mujoco.mj_resetDataKeyframe(mjm, d, mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_KEY, keyframe))
    return d


def keyframe_foot(mjm: mujoco.MjModel, site: str, base_body: str, keyframe: str = "home") -> np.ndarray:
    """The foot site's base-frame position at `keyframe`."""
    d = _at_keyframe(mjm, keyframe)
    mujoco.mj_kinematics(mjm, d)
    sid = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_SITE, site)
    return _foot_in_base(d, sid, mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, base_body))


def reach_error(
    mjm: mujoco.MjModel,
    site: str,
    base_body: str,
    target: np.ndarray,
    *,
    keyframe: str = "home",
    starts: int = 16,
    iters: int = 200,
    seed: int = 0,
) -> tuple[float, np.ndarray]:
    """(distance m, joint angles) of the closest base-frame foot position to `target` that the leg's
    joints reach within their limits (base at the keyframe pose; the first start is the keyframe)."""
    d = _at_keyframe(mjm, keyframe)
    q0 = d.qpos.copy()
    sid = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_SITE, site)
    bid = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, base_body)
    joints = leg_joints(mjm, site, base_body)
    qadr, dadr = mjm.jnt_qposadr[joints], mjm.jnt_dofadr[joints]
    lim = mjm.jnt_limited[joints].astype(bool)
    lo = np.where(lim, mjm.jnt_range[joints, 0], -np.pi)
    hi = np.where(lim, mjm.jnt_range[joints, 1], np.pi)
    rng = np.random.default_rng(seed)
    jac = np.zeros((3, mjm.nv))
    best = (np.inf, q0[qadr].copy())
    for s in range(starts):
        d.qpos[:] = q0
        if s:
            d.qpos[qadr] = rng.uniform(lo, hi)
        for _ in range(iters):
            mujoco.mj_kinematics(mjm, d)
            mujoco.mj_comPos(mjm, d)
            err = target - _foot_in_base(d, sid, bid)
            mujoco.mj_jacSite(mjm, d, jac, None, sid)
            J = (d.xmat[bid].reshape(3, 3).T @ jac)[:, dadr]
            step = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(3), err)
            d.qpos[qadr] = np.clip(d.qpos[qadr] + 0.5 * step, lo, hi)
        mujoco.mj_kinematics(mjm, d)
        dist = float(np.linalg.norm(target - _foot_in_base(d, sid, bid)))
        if dist < best[0]:
            best = (dist, d.qpos[qadr].copy())
    return best


def hold_target(mjm, policy, sidecar, command: np.ndarray, foot: int, seconds: float, settle: float) -> dict:
    """Run the deployed controller `seconds` with `command` held; the commanded foot `foot` (index into
    sidecar.commanded_feet) after `settle` s: mean base-frame position, and per leg joint the mean PD
    target, joint angle and kp * (target - q)."""
    from helom.deploy.observation import quat_rotate_inv
    from helom.deploy.runner import run_episode

    log = run_episode(mjm, policy, sidecar, command, seconds)
    k = int(round(settle * sidecar.control_rate_hz))
    if k >= len(log.actions):
        raise ValueError(
            f"helom/eval/reach.py hold_target: settle {settle} s is not shorter than {seconds} s"
        )
    site = sidecar.commanded_feet[foot]
    fi = list(sidecar.foot_sites).index(site)
    rel = log.feet_pos[k:, fi] - log.base_pos[k:]  # world frame, from the base body's origin
    pos = np.mean([quat_rotate_inv(qb, v) for qb, v in zip(log.base_quat[k:], rel, strict=True)], axis=0)
    joints = leg_joints(mjm, site, sidecar.base_body)
    names = [mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints]
    cols = [list(sidecar.joint_names).index(n) for n in names]
    kp = sidecar.per_joint(sidecar.kp)[cols]
    target = sidecar.joint_targets(log.actions[k:])[:, cols]
    q = log.qpos[k + 1 :][:, mjm.jnt_qposadr[joints]]  # the state each action was held to
    return {
        "foot_pos": pos.tolist(),
        "joints": names,
        "joint_target": target.mean(0).tolist(),
        "joint_pos": q.mean(0).tolist(),
        "pd_effort": (kp * (target - q)).mean(0).tolist(),
        "fell": bool(log.fell),
    }


def foot_reach(
    mjm: mujoco.MjModel,
    policy_path: str | Path,
    *,
    foot: int = 0,
    axis: str = "y",
    offsets: Sequence[float],
    seconds: float = 6.0,
    settle: float = 3.0,
) -> dict:
    """Per offset of commanded foot `foot`'s target along base-frame `axis` (from the sidecar's default
    command, the other commands at theirs: standing): the leg's reach error and the held result."""
    from helom.deploy.runner import load_policy
    from helom.deploy.sidecar import read_sidecar

    if axis not in AXES:
        raise ValueError(f"helom/eval/reach.py foot_reach: axis must be one of x, y, z, got {axis!r}")
    sidecar = read_sidecar(Path(policy_path).with_suffix(".json"))
    if not 0 <= foot < len(sidecar.commanded_feet):
        raise ValueError(
            f"{Path(policy_path).with_suffix('.json')}: commanded_feet {list(sidecar.commanded_feet)} "
            f"has no foot {foot}"
        )
    site, a = sidecar.commanded_feet[foot], AXES.index(axis)
    cols = [list(sidecar.command_layout).index(f"p_{('lf', 'rf')[foot]}_{c}") for c in AXES]
    policy = load_policy(policy_path)
    default = np.asarray(sidecar.command_default, float)
    rows = []
    for off in offsets:
        command = default.copy()
        command[cols[a]] += off
        target = command[cols]
        reach, _ = reach_error(mjm, site, sidecar.base_body, target)
        held = hold_target(mjm, policy, sidecar, command, foot, seconds, settle)
        rows.append(
            {
                "offset": float(off),
                "target": target.tolist(),
                "reach_error": reach,
                "held_error": float(np.linalg.norm(target - np.asarray(held["foot_pos"]))),
                **held,
            }
        )
    return {
        "policy": str(policy_path),
        "foot": site,
        "axis": axis,
        "seconds": seconds,
        "settle": settle,
        "rows": rows,
    }
