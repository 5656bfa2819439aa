"""The MuJoCo backend of the fits, for floating-base (whole-robot) logs: the fitting simulator is the
replay itself (replay.replay_signals on the updated model of each configuration), so on clean data its
error is the replay's. A walking robot's ground contacts (MuJoCo's soft contacts, pyramidal cones,
its Newton solver) are not reproduced by the Warp chain simulator, and mujoco_warp 4.0 has no
backward pass, so gradients here are finite differences: each candidate is fitted by
Levenberg-Marquardt (forward-difference Jacobian with a coarse-to-fine step) on the residuals of every
segment, each segment weighted by its starting MSE so that the sum of
squares is the first-order expansion of the chain backend's objective (mean log segment MSE).
This is the fallback of the design, for logs with contacts; fixed-base chains use diffsim.py.
"""

from __future__ import annotations

import mujoco
import numpy as np

from helom.sim2real.dataset import Config, RecData, Segment, cut_segments, joint_scales
from helom.sim2real.effects import Scales
from helom.sim2real.fit import FitResult, copy_config, initial_configs, params_of, project
from helom.sim2real.model_writer import updated_model
from helom.sim2real.nominal import extract, local_quadratic
from helom.sim2real.recording import Recording
from helom.sim2real.replay import replay_signals


def actuator_groups(m: mujoco.MjModel, joints: list[str]) -> list[list[str]]:
    """Joints whose nominal servo and joint are identical (kp, kv, force range, damping, armature,
    friction loss): actuators of one type, which share effect parameters in the MuJoCo backend (a
    whole robot has many joints and every parameter costs a replay per Jacobian)."""
    from helom.sim2real.nominal import find_servo

    groups: dict[tuple, list[str]] = {}
    for n in joints:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        a = find_servo(m, j)[0]
        dof = int(m.jnt_dofadr[j])
        key = tuple(
            np.round(
                [
                    m.actuator_gainprm[a, 0],
                    m.actuator_biasprm[a, 2],
                    *m.actuator_forcerange[a],
                    m.dof_damping[dof],
                    m.dof_armature[dof],
                    m.dof_frictionloss[dof],
                ],
                9,
            )
        )
        groups.setdefault(key, []).append(n)
    return list(groups.values())


def _pose_inertia(m: mujoco.MjModel, rec: Recording, n: int = 32) -> np.ndarray:
    """Mean M[dof, dof] of the recorded joints over `n` measured whole-robot poses."""
    from helom.sim2real.replay import servo_joints, set_measured_state

    d = mujoco.MjData(m)
    joints, others = servo_joints(m, rec.joint_names), servo_joints(m, rec.other_joints)
    dofs = [jt.dof for jt in joints]
    M = np.zeros((m.nv, m.nv))
    zero = np.zeros_like(rec.q)
    out = []
    for k in np.linspace(0, len(rec.t) - 1, min(n, len(rec.t))).astype(int):
        set_measured_state(m, d, rec, k, zero, joints, others)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_crb(m, d)
        mujoco.mj_fullM(m, d, M)
        out.append(M[dofs, dofs])
    return np.mean(out, axis=0)


class MjDataset:
    """Recordings for the MuJoCo backend (same interface as dataset.Dataset for the selection)."""

    def __init__(self, recs: list[Recording]):
        self.recs: list[RecData] = []
        self.inertia: list[np.ndarray] = []
        self.notes: list[str] = []
        models: dict[str, mujoco.MjModel] = {}
        for rec in recs:
            key = str(rec.model_path)
            if key not in models:
                models[key] = mujoco.MjModel.from_xml_path(key)
            m = models[key]
            vel, acc = local_quadratic(rec.t, rec.q)
            if rec.qd is not None:
                vel = rec.qd
            self.recs.append(RecData(rec, extract(m, rec.joint_names), vel, acc, [], []))
            self.inertia.append(_pose_inertia(m, rec))
        self.timestep = float(next(iter(models.values())).opt.timestep)
        self.joint_names = recs[0].joint_names
        self.groups = actuator_groups(next(iter(models.values())), self.joint_names)
        if any(len(g) > 1 for g in self.groups):
            self.notes.append(
                "MuJoCo backend: joints with identical nominal actuators share effect parameters: "
                + "; ".join(", ".join(g) for g in self.groups)
            )

    def scales(self, rec_ids: list[int]) -> list[Scales]:
        return joint_scales(
            [self.recs[i] for i in rec_ids], [self.inertia[i] for i in rec_ids], self.timestep
        )

    def segments(self, rec_ids: list[int], length: float) -> list[Segment]:
        return cut_segments([self.recs[i].rec for i in rec_ids], rec_ids, length)


class MjProblem:
    """Segment SSEs of configurations by MuJoCo replays (the Problem interface, forward only)."""

    def __init__(self, data: MjDataset, segments: list[Segment], burn_in: float = 0.0):
        self.data, self.segments, self.burn_in = data, segments, burn_in
        self.eps2 = 1e-8
        J = len(data.joint_names)
        self.weights = []
        for s in segments:
            t = data.recs[s.rec].rec.t
            self.weights.append(((t[s.i0 : s.i1] - t[s.i0]) >= burn_in).astype(np.float64))
        self.weight_sum = np.array([w.sum() * J for w in self.weights])

    def residuals(self, cfg: Config) -> list[np.ndarray]:
        """Per segment, (samples, J) weighted position errors of the replay from its measured start."""
        models: dict = {}
        out = []
        for s, w in zip(self.segments, self.weights, strict=True):
            rec = self.data.recs[s.rec].rec
            if rec.model_path not in models:
                models[rec.model_path] = (
                    updated_model(rec.model_path, rec.joint_names, cfg)
                    if cfg and any(cfg.values())
                    else mujoco.MjModel.from_xml_path(str(rec.model_path))
                )
            q = replay_signals(models[rec.model_path], rec, s.i0, s.i1)["q"]
            e = (q - rec.q[s.i0 : s.i1]) * np.sqrt(w)[:, None]
            out.append(np.where(np.isfinite(e), e, 1e3))
        return out

    def evaluate(self, configs: list[Config], grad: bool = False, **_) -> tuple[np.ndarray, None, None]:
        if grad:
            raise NotImplementedError("the MuJoCo backend has no gradients: mjfit.fit differences them")
        sse = np.array([[float(np.sum(e**2)) for e in self.residuals(c)] for c in configs])
        return sse, None, None

    def objective(self, sse: np.ndarray) -> np.ndarray:
        return np.log(sse / self.weight_sum[None, :] + self.eps2).mean(axis=1)

    def segment_mse(self, sse: np.ndarray) -> np.ndarray:
        return sse / self.weight_sum[None, :]


def refine(problem: MjProblem, configs: list[Config], iters: int = 0) -> tuple[np.ndarray, None]:
    """Whole-robot logs start every segment from the logged state (velocities included): no
    nuisance refit."""
    return problem.evaluate(configs)[0], None


def levenberg_marquardt(fun, u0, lo, hi, iters: int, step: float = 0.08):
    """Levenberg-Marquardt on residuals fun(u) within bounds, with a central-difference Jacobian of
    step `step` in u (log parameters: 8 %; linear ones: 8 % of their scale). Dry friction makes a
    replay's residual rough at small scales (a 0.1 % parameter change can move a stick-slip event):
    steps of 1e-3 gave Jacobians of the wrong sign and no progress on a walking robot's load-dependent
    friction, steps shrinking to 1 % stalled 40 % off; 8-10 % steps reach 3 %. Returns (u, costs)."""
    u = np.asarray(u0, np.float64).copy()
    f = fun(u)
    cost = float(f @ f)
    hist, lam = [cost], 1e-2
    for _ in range(iters):
        cols = []
        for i in range(len(u)):
            e = np.eye(len(u))[i] * step
            up, dn = np.minimum(u + e, hi), np.maximum(u - e, lo)
            cols.append((fun(up) - fun(dn)) / max(up[i] - dn[i], 1e-12))
        J = np.stack(cols, axis=1)
        g, H = J.T @ f, J.T @ J
        accepted = False
        while lam < 1e8:
            du = -np.linalg.solve(H + lam * (np.diag(np.diag(H)) + 1e-12 * np.eye(len(u))), g)
            un = np.clip(u + du, lo, hi)
            fn = fun(un)
            cn = float(fn @ fn)
            if cn < cost:
                accepted = True
                rel = (cost - cn) / max(cost, 1e-300)
                u, f, cost, lam = un, fn, cn, lam / 3
                break
            lam *= 4
        hist.append(cost)
        if not accepted or rel < 1e-4:
            break
    return u, hist


def fit(
    problem: MjProblem,
    candidates: list[tuple[tuple[str, ...], Config]],
    scales: list[Scales],
    iters: int = 120,
    lr: float = 0.0,
    starts: int = 2,
    keep: int = 1,
    fresh: bool = True,
) -> list[FitResult]:
    """Each candidate from its warm start (or the best of a few grid starts): Levenberg-Marquardt with
    a central-difference Jacobian (each iteration costs two replays of every segment per parameter),
    at most `iters` // 5 iterations. Joints of one actuator type share their parameters."""
    data = problem.data
    leader = {n: g[0] for g in data.groups for n in g}
    results = []
    for effects, warm in candidates:
        plist = [x for x in params_of(effects, data, scales) if leader[x[0]] == x[0]]
        cfgs = initial_configs(effects, warm, data, scales, max_starts=starts)
        sse0 = problem.evaluate(cfgs)[0]
        cfg0 = copy_config(cfgs[int(np.argmin(problem.objective(sse0)))])
        seg_scale = 1.0 / np.sqrt(problem.segment_mse(problem.evaluate([cfg0])[0])[0] + problem.eps2)
        seg_scale /= np.sqrt(problem.weight_sum * len(problem.segments))

        def to_u(cfg, plist=plist):
            return np.array(
                [
                    np.log(cfg[j][e][p.name]) if p.log else cfg[j][e][p.name] / p.scale(s)
                    for j, e, p, s in plist
                ]
            )

        def to_cfg(u, plist=plist, effects=effects):
            vals = {
                (j, e, p.name): float(np.exp(x)) if p.log else float(x * p.scale(s))
                for (j, e, p, s), x in zip(plist, u, strict=True)
            }
            cfg = {j: {e: {} for e in effects} for j in data.joint_names}
            for (j0, e, pn), v in vals.items():
                for j in data.joint_names:
                    if leader[j] == j0:
                        cfg[j][e][pn] = v
            if "backlash" in effects and "series_elasticity" in effects:
                for j in cfg:
                    cfg[j]["backlash"]["rotor_inertia"] = cfg[j]["series_elasticity"]["rotor_inertia"]
            return cfg

        def fun(u, seg_scale=seg_scale):
            res = problem.residuals(to_cfg(u))
            return np.concatenate([(e * k).ravel() for e, k in zip(res, seg_scale, strict=True)])

        lo = np.array(
            [np.log(p.bounds(s)[0]) if p.log else p.bounds(s)[0] / p.scale(s) for _, _, p, s in plist]
        )
        hi = np.array(
            [np.log(p.bounds(s)[1]) if p.log else p.bounds(s)[1] / p.scale(s) for _, _, p, s in plist]
        )
        u0 = np.clip(to_u(cfg0), lo + 1e-9, hi - 1e-9)
        u, hist = levenberg_marquardt(fun, u0, lo, hi, max(iters // 5, 3))
        cfg = to_cfg(u)
        project(cfg, data, scales)
        obj = float(problem.objective(problem.evaluate([cfg])[0])[0])
        results.append(FitResult(effects, cfg, obj, len(plist), hist))
    return results
