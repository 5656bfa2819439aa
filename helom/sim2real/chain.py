"""The serial chains a fixed-base model's recorded joints form: what the fitting simulator
(diffsim.py) needs to run their coupled multibody dynamics.

A recorded joint moves with every joint on its path to the fixed base and with every joint below it.
On a fixed base, chains hanging off the base (the legs of a robot bolted to a stand) do not couple:
each is simulated alone. A chain is serial (each moving body carries one hinge or slide joint and at
most one moving child); bodies welded to a moving body (no joint of their own) are merged into it,
so the simulator sees one rigid body per joint. All quantities are taken from the compiled MuJoCo
model at `qpos0`, in the frames MuJoCo uses: a body's frame is its parent's composed with the fixed
offset (body_pos, body_quat) and the joint's rotation about its anchor (jnt_pos, jnt_axis) by
q - qpos0 (slide: translation along the axis).

Not simulated: contacts and joint limits (the replay has both; `limit_notes` flags recordings that
reach a limit), tendons other than the effect library's transmission, gravity compensation, fluid
forces. Models with a floating base (free joint) go to the MuJoCo backend (mjfit.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

HINGE, SLIDE = 0, 1


class ChainError(ValueError):
    """The recorded joints of a model do not form chains the simulator can run; names the joint."""

    def __init__(self, model_path, joint: str, problem: str):
        super().__init__(f"{model_path}: joint '{joint}': {problem}")
        self.joint = joint


@dataclass
class Chain:
    """One serial chain, root to tip; arrays have one row per joint of the chain."""

    cols: list[int]  # column of each chain joint in the recording's joint list
    jtype: np.ndarray  # (n,) HINGE / SLIDE
    fix_pos: np.ndarray  # (n, 3) body origin at qpos0 in the previous chain body's frame (k = 0: world)
    fix_rot: np.ndarray  # (n, 3, 3) body orientation at qpos0 relative to the previous chain body
    axis: np.ndarray  # (n, 3) joint axis, body frame
    jpos: np.ndarray  # (n, 3) joint anchor, body frame
    ref: np.ndarray  # (n,) qpos0 of the joint
    mass: np.ndarray  # (n,) mass of the body and everything welded to it
    com: np.ndarray  # (n, 3) its centre of mass, body frame
    inertia: np.ndarray  # (n, 3, 3) its rotational inertia about that centre, body frame
    M0: np.ndarray  # (n, n) mass matrix of the chain at qpos0, without armature

    @property
    def n(self) -> int:
        return len(self.cols)


def _quat_mat(q: np.ndarray) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, np.float64))
    return R.reshape(3, 3)


def _jointed(m: mujoco.MjModel, b: int) -> bool:
    return int(m.body_jntnum[b]) > 0


def _moving_parent(m: mujoco.MjModel, b: int) -> int:
    """Nearest ancestor of body b that has a joint, -1 if none (b hangs off the fixed base)."""
    p = int(m.body_parentid[b])
    while p > 0:
        if _jointed(m, p):
            return p
        p = int(m.body_parentid[p])
    return -1


def _welded(m: mujoco.MjModel, b: int) -> list[int]:
    """Body b and its descendants reached without crossing a joint."""
    out, stack = [], [b]
    while stack:
        x = stack.pop()
        out.append(x)
        stack += [c for c in range(1, m.nbody) if int(m.body_parentid[c]) == x and not _jointed(m, c)]
    return out


def _composite(m: mujoco.MjModel, d: mujoco.MjData, bodies: list[int], b: int):
    """Mass, centre of mass and inertia (about it) of `bodies`, in body b's frame at qpos0."""
    mass = float(sum(m.body_mass[x] for x in bodies))
    Rb, pb = d.xmat[b].reshape(3, 3), d.xpos[b]
    if mass <= 0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    c = sum(m.body_mass[x] * d.xipos[x] for x in bodies) / mass
    inertia = np.zeros((3, 3))
    for x in bodies:
        R = d.ximat[x].reshape(3, 3)
        r = d.xipos[x] - c
        inertia += R @ np.diag(m.body_inertia[x]) @ R.T + m.body_mass[x] * (
            r @ r * np.eye(3) - np.outer(r, r)
        )
    return mass, Rb.T @ (c - pb), Rb.T @ inertia @ Rb


def chains(m: mujoco.MjModel, joint_names: list[str], model_path="model") -> list[Chain]:
    """The serial chains of the recorded joints, or a ChainError naming the first joint that does not
    fit (not recorded but moving with a recorded one, a branch, a joint type the simulator lacks)."""
    jid = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joint_names}
    body_of = {n: int(m.jnt_bodyid[j]) for n, j in jid.items()}
    col_of_body = {b: joint_names.index(n) for n, b in body_of.items()}
    for n, j in jid.items():
        b = body_of[n]
        if int(m.body_jntnum[b]) != 1:
            raise ChainError(
                model_path, n, f"its body carries {int(m.body_jntnum[b])} joints; one is supported"
            )
        if int(m.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            raise ChainError(model_path, n, "not a hinge or slide joint")
    # every moving body above or below a recorded one must be recorded: it moves with it
    for n, b in body_of.items():
        p = _moving_parent(m, b)
        if p >= 0 and p not in col_of_body:
            other = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.body_jntadr[p]))
            raise ChainError(
                model_path, other or f"body {p}", f"moves recorded joint '{n}' but is not recorded"
            )
        kids = [c for c in range(1, m.nbody) if _jointed(m, c) and _moving_parent(m, c) == b]
        for c in kids:
            if c not in col_of_body:
                other = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.body_jntadr[c]))
                raise ChainError(
                    model_path, other or f"body {c}", f"hangs below recorded joint '{n}' but is not recorded"
                )
        if len(kids) > 1:
            raise ChainError(
                model_path, n, "two moving bodies hang below it: only serial chains are simulated"
            )
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_forward(m, d)
    Mfull = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, Mfull)
    out = []
    roots = [b for b in body_of.values() if _moving_parent(m, b) < 0]
    for root in sorted(roots, key=lambda b: col_of_body[b]):
        bodies = [root]
        while True:
            kids = [c for c in range(1, m.nbody) if _jointed(m, c) and _moving_parent(m, c) == bodies[-1]]
            if not kids:
                break
            bodies.append(kids[0])
        n = len(bodies)
        ch = dict(
            jtype=np.zeros(n, np.int32),
            fix_pos=np.zeros((n, 3)),
            fix_rot=np.zeros((n, 3, 3)),
            axis=np.zeros((n, 3)),
            jpos=np.zeros((n, 3)),
            ref=np.zeros(n),
            mass=np.zeros(n),
            com=np.zeros((n, 3)),
            inertia=np.zeros((n, 3, 3)),
        )
        prev_R, prev_p = np.eye(3), np.zeros(3)
        for k, b in enumerate(bodies):
            j = int(m.body_jntadr[b])
            R, p = d.xmat[b].reshape(3, 3), d.xpos[b]
            ch["fix_rot"][k] = prev_R.T @ R
            ch["fix_pos"][k] = prev_R.T @ (p - prev_p)
            prev_R, prev_p = R, p.copy()
            ch["jtype"][k] = HINGE if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE) else SLIDE
            ch["axis"][k] = m.jnt_axis[j]
            ch["jpos"][k] = m.jnt_pos[j]
            ch["ref"][k] = m.qpos0[m.jnt_qposadr[j]]
            ch["mass"][k], ch["com"][k], ch["inertia"][k] = _composite(m, d, _welded(m, b), b)
        dofs = [int(m.jnt_dofadr[m.body_jntadr[b]]) for b in bodies]
        M0 = Mfull[np.ix_(dofs, dofs)] - np.diag(m.dof_armature[dofs])
        out.append(Chain(cols=[col_of_body[b] for b in bodies], M0=M0, **ch))
    return out


def limit_notes(m: mujoco.MjModel, joint_names: list[str], q: np.ndarray, name: str) -> list[str]:
    """Notes for recorded joints whose measured position comes within 1 % of a joint limit: the
    replay has the limit constraint, the fitting simulator does not."""
    notes = []
    for k, n in enumerate(joint_names):
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        if not m.jnt_limited[j]:
            continue
        lo, hi = m.jnt_range[j]
        pad = 0.01 * (hi - lo)
        if q[:, k].min() < lo + pad or q[:, k].max() > hi - pad:
            notes.append(f"{name}: joint {n} reaches its limit: the fitting simulator has no joint limits")
    return notes
