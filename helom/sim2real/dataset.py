"""Recordings on the fitting simulator's grid, and the segment losses the fits minimise.

Recordings are cut into segments, each simulated from its own measured state (multiple shooting),
so a fit sees every segment at once and errors do not compound over a whole recording. Every
configuration (candidate effect set x initial guess) is a block of rows of one DiffSim batch (one row
per segment and chain): the whole candidate library is fitted in one pass of launches.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from helom.sim2real import diffsim as ds
from helom.sim2real.chain import Chain, chains, limit_notes
from helom.sim2real.effects import Scales, apply_row, gradient_map, nominal_row, padding_row, row_mode
from helom.sim2real.nominal import ModelNominal, extract, local_quadratic, zoh_index
from helom.sim2real.recording import Recording

Config = dict[str, dict[str, dict[str, float]]]
"""{joint: {effect: {param: value}}}"""


@dataclass
class RecData:
    rec: Recording
    nominal: ModelNominal
    vel: np.ndarray
    acc: np.ndarray
    streams: list[int]  # stream index per recorded joint
    chains: list[int]  # the batch's chains of this recording's model


@dataclass
class Segment:
    rec: int
    i0: int
    i1: int


def pose_inertia(m: mujoco.MjModel, rec: Recording, n: int = 64) -> np.ndarray:
    """Mean over `n` measured poses of M[dof, dof] of each recorded joint (armature included)."""
    d = mujoco.MjData(m)
    dofs = [int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in rec.joint_names]
    qadr = [int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in rec.joint_names]
    M = np.zeros((m.nv, m.nv))
    out = []
    for k in np.linspace(0, len(rec.t) - 1, min(n, len(rec.t))).astype(int):
        d.qpos[:] = m.qpos0
        d.qpos[qadr] = rec.q[k]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_crb(m, d)
        mujoco.mj_fullM(m, d, M)
        out.append(M[dofs, dofs])
    return np.mean(out, axis=0)


def drive_peak(m: mujoco.MjModel, rec: Recording, acc: np.ndarray, vel: np.ndarray) -> np.ndarray:
    """(J,) 99th percentile of |the torque the drive delivered| by inverse dynamics of the nominal
    model on the measured motion (servo powered): the scale of a torque limit. The nominal PD torque
    kp (q_cmd - q) is not: where the servo saturates, the joint lags and that estimate grows without
    bound (35 Nm for a 1.3 Nm limit on a light arm)."""
    d = mujoco.MjData(m)
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in rec.joint_names]
    qa, da = [int(m.jnt_qposadr[i]) for i in ids], [int(m.jnt_dofadr[i]) for i in ids]
    on = np.ones(len(rec.t), bool) if rec.servo_on is None else rec.servo_on.min(axis=1) > 0
    out = []
    for k in np.nonzero(on)[0][:: max(1, int(on.sum()) // 400)]:
        d.qpos[:], d.qvel[:], d.qacc[:] = m.qpos0, 0.0, 0.0
        d.qpos[qa], d.qvel[da], d.qacc[da] = rec.q[k], vel[k], acc[k]
        mujoco.mj_inverse(m, d)
        out.append(d.qfrc_inverse[da])
    return np.percentile(np.abs(np.array(out)), 99, axis=0) if out else np.full(len(ids), np.inf)


def joint_scales(
    recs: list[RecData], inertia: list[np.ndarray], timestep: float, drive: list[np.ndarray] | None = None
) -> list[Scales]:
    """Per-joint magnitudes of the data, for initial guesses and bounds (`drive`: per recording,
    drive_peak; None where inverse dynamics cannot say, e.g. through ground contacts)."""
    out = []
    for j in range(recs[0].rec.n_joints):
        taus, vs, kps, kds, dts = [], [], [], [], []
        for rd in recs:
            nom = rd.nominal.joints[j]
            r = rd.rec
            vc = 0 if r.qd_cmd is None else r.qd_cmd[:, j]
            taus.append(
                nom.kp * (r.q_cmd[:, j] - r.q[:, j]) + nom.kvv * (vc - rd.vel[:, j]) - nom.kvp * rd.vel[:, j]
            )
            vs.append(rd.vel[:, j])
            kps.append(nom.kp)
            kds.append(nom.kvp + nom.kvv)
            dts.append(r.control_dt)
        tau, v = np.concatenate(taus), np.concatenate(vs)
        tau_rms = max(float(np.sqrt(np.mean(tau**2))), 1e-6)
        tau_peak = max(float(np.percentile(np.abs(tau), 99)), tau_rms)
        tau_drive = tau_peak if drive is None else min(max(float(max(x[j] for x in drive)), 1e-6), tau_peak)
        out.append(
            Scales(
                inertia=float(np.mean([x[j] for x in inertia])),
                kp=float(np.mean(kps)),
                kd=float(np.mean(kds)),
                tau=tau_rms,
                tau_peak=tau_peak,
                tau_drive=tau_drive,
                speed=max(float(np.std(v)), 1e-3),
                speed_peak=max(float(np.percentile(np.abs(v), 99)), 1e-3),
                control_dt=float(np.median(dts)),
                timestep=timestep,
            )
        )
    return out


def cut_segments(recs: list[Recording], rec_ids: list[int], length: float) -> list[Segment]:
    """Consecutive segments of `length` s of each recording; a last piece shorter than half a segment
    joins the one before (it would be mostly burn-in)."""
    out = []
    for i, rec in zip(rec_ids, recs, strict=True):
        t = rec.t
        idx = list(np.searchsorted(t, np.arange(t[0], t[-1], length))) + [len(t)]
        segs = []
        for a, b in zip(idx[:-1], idx[1:], strict=True):
            if segs and (b - a < 4 or t[b - 1] - t[a] < 0.5 * length):
                segs[-1] = (segs[-1][0], b)
            elif b - a >= 4:
                segs.append((a, b))
        out += [Segment(i, int(a), int(b)) for a, b in segs]
    return out


class Dataset:
    """Recordings of fixed-base models on the physics-step grid: command streams, the chains of the
    recorded joints (chain.py), velocity and acceleration estimates."""

    def __init__(self, recs: list[Recording]):
        self.recs: list[RecData] = []
        self.streams: list[ds.Stream] = []
        self.chains: list[Chain] = []
        self.notes: list[str] = []
        self.inertia: list[np.ndarray] = []  # per recording, (J,) mean joint-space inertia
        self.drive: list[np.ndarray] = []  # per recording, (J,) drive_peak
        models: dict[str, tuple[mujoco.MjModel, ModelNominal, list[int]]] = {}
        gravity = set()
        for rec in recs:
            key = str(rec.model_path)
            if key not in models:
                m = mujoco.MjModel.from_xml_path(key)
                ids = []
                for ch in chains(m, rec.joint_names, rec.model_path):
                    ids.append(len(self.chains))
                    self.chains.append(ch)
                models[key] = (m, extract(m, rec.joint_names), ids)
                gravity.add(tuple(m.opt.gravity))
            m, nomm, ids = models[key]
            self.notes += limit_notes(m, rec.joint_names, rec.q, rec.name)
            self.inertia.append(pose_inertia(m, rec))
            h = nomm.timestep
            n = int(np.ceil((rec.t[-1] - rec.t[0]) / h)) + 2
            grid = rec.t[0] + h * np.arange(n)
            k = zoh_index(rec.t, grid)
            sids = []
            for j in range(rec.n_joints):

                def col(a, default, k=k, j=j, n=n):
                    return a[k, j] if a is not None else np.full(n, default)

                self.streams.append(
                    ds.Stream(
                        cmd_pos=rec.q_cmd[k, j],
                        cmd_vel=col(rec.qd_cmd, 0.0),
                        tau_ff=col(rec.tau_ff, 0.0),
                        servo_on=col(rec.servo_on, 1.0),
                    )
                )
                sids.append(len(self.streams) - 1)
            vel, acc = local_quadratic(rec.t, rec.q)
            if rec.qd is not None:
                vel = rec.qd
            self.drive.append(drive_peak(m, rec, acc, vel))
            self.recs.append(RecData(rec, nomm, vel, acc, sids, ids))
        hs = {r.nominal.timestep for r in self.recs}
        if len(hs) != 1:
            raise ValueError(f"recordings' models have different timesteps {sorted(hs)}; use one")
        if len(gravity) != 1:
            raise ValueError(f"recordings' models have different gravity {sorted(gravity)}; use one")
        self.timestep = hs.pop()
        self.gravity = np.array(gravity.pop())
        self.joint_names = recs[0].joint_names

    def scales(self, rec_ids: list[int]) -> list[Scales]:
        return joint_scales(
            [self.recs[i] for i in rec_ids],
            [self.inertia[i] for i in rec_ids],
            self.timestep,
            [self.drive[i] for i in rec_ids],
        )

    def segments(self, rec_ids: list[int], length: float) -> list[Segment]:
        return cut_segments([self.recs[i].rec for i in rec_ids], rec_ids, length)


class Problem:
    """Sum of squared position errors of segments under parameter configurations."""

    def __init__(
        self, data: Dataset, segments: list[Segment], burn_in: float = 0.0, state_scale: float = 1.0
    ):
        self.data, self.segments, self.burn_in = data, segments, burn_in
        self.state_scale = state_scale  # of state_step (Options.state_step_scale)
        self.eps2 = 1e-8  # rad^2; the workflow sets the squared noise floor
        h = data.timestep
        self.seg_start, seg_steps = [], []
        for s in segments:
            t = data.recs[s.rec].rec.t
            start = int(round((t[s.i0] - t[0]) / h))
            self.seg_start.append(start)
            seg_steps.append(int(np.ceil((t[s.i1 - 1] - t[0]) / h - start)) + 2)
        self.L = max(seg_steps)
        self._cache: dict[tuple, ds.DiffSim] = {}
        self._bound: np.ndarray | None = None
        self.weight_sum = np.zeros(len(segments))
        J = len(data.joint_names)
        for si, s in enumerate(segments):
            t = data.recs[s.rec].rec.t
            self.weight_sum[si] = ((t[s.i0 : s.i1] - t[s.i0]) >= self.burn_in).sum() * J
        # rows of one configuration: (segment, chain)
        self.block = [(si, c) for si, s in enumerate(segments) for c in data.recs[s.rec].chains]
        self.seg_of_row = np.array([si for si, _ in self.block])
        self.nd = max(ch.n for ch in data.chains)
        # where each joint sits in a block: (row offsets, chain slot)
        self.joint_rows: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for j, jn in enumerate(data.joint_names):
            rr, kk = [], []
            for r, (_, c) in enumerate(self.block):
                if j in data.chains[c].cols:
                    rr.append(r)
                    kk.append(data.chains[c].cols.index(j))
            self.joint_rows[jn] = (np.array(rr), np.array(kk))

    def _sim(self, modes: tuple) -> ds.DiffSim:
        """DiffSim with one row per (config, segment, chain); configs differ only in their modes."""
        if modes in self._cache:
            return self._cache[modes]
        d = self.data
        h = d.timestep
        rows, s_row, s_dof, s_step, s_frac, s_val, s_w = [], [], [], [], [], [], []
        for mode_c in modes:
            for si, c in self.block:
                s = self.segments[si]
                rd = d.recs[s.rec]
                t = rd.rec.t
                start = self.seg_start[si]
                cols = d.chains[c].cols
                r = len(rows)
                rows.append(
                    ds.Row(
                        chain=c,
                        streams=[rd.streams[j] for j in cols],
                        start=start,
                        modes=[int(mode_c[j]) for j in cols],
                        q0=rd.rec.q[s.i0, cols],
                        v0=rd.vel[s.i0, cols],
                        a0=rd.acc[s.i0, cols],
                    )
                )
                x = (t[s.i0 : s.i1] - t[0]) / h - start
                x = np.clip(x, 0, self.L - 1e-6)
                n = np.minimum(np.floor(x).astype(np.int64), self.L - 1)
                w = ((t[s.i0 : s.i1] - t[s.i0]) >= self.burn_in).astype(np.float64)
                for k, j in enumerate(cols):
                    s_row.append(np.full(len(n), r))
                    s_dof.append(np.full(len(n), k))
                    s_step.append(n)
                    s_frac.append(x - n)
                    s_val.append(rd.rec.q[s.i0 : s.i1, j])
                    s_w.append(w)
        cat = np.concatenate
        samples = tuple(cat(a) for a in (s_row, s_dof, s_step, s_frac, s_val, s_w))
        sim = ds.DiffSim(h, self.L, d.gravity, rows, d.streams, d.chains, samples)
        if len(self._cache) > 6:
            self._cache.pop(next(iter(self._cache)))
        self._cache[modes] = sim
        return sim

    def rows_for(self, configs: list[Config]) -> tuple[np.ndarray, np.ndarray, tuple]:
        """(P, nominal P) of shape (C * rows per config, nd, NP), and the modes per config."""
        d = self.data
        modes = tuple(tuple(row_mode(cfg.get(jn, {})) for jn in d.joint_names) for cfg in configs)
        pad = padding_row()
        nominal = np.tile(pad, (len(self.block), self.nd, 1))
        for r, (si, c) in enumerate(self.block):
            rd = d.recs[self.segments[si].rec]
            for k, j in enumerate(d.chains[c].cols):
                nominal[r, k] = nominal_row(rd.nominal.joints[j])
        P = np.tile(nominal, (len(configs), 1, 1))
        for ci, cfg in enumerate(configs):
            for jn, eff in cfg.items():
                if not eff:
                    continue
                rr, kk = self.joint_rows[jn]
                for r, k in zip(rr, kk, strict=True):
                    R = ci * len(self.block) + r
                    P[R, k] = apply_row(nominal[r, k], eff, d.timestep)
        return P, np.tile(nominal, (len(configs), 1, 1)), modes

    def evaluate(
        self,
        configs: list[Config],
        grad: bool = False,
        state: np.ndarray | None = None,
        seg_weights: np.ndarray | None = None,
    ) -> tuple[np.ndarray, list | None, np.ndarray | None]:
        """(C, S) sums of squared errors; with `grad`, per config {joint: {effect: {param: dL/dp}}}
        of the total over segments, and dL/d(initial-state offsets) per row. `state` (rows, nd, 3)
        offsets each row's initial velocities (from the measured ones), rotor positions (from static
        balance) and rotor velocities: nuisance parameters of the segment, not of the model.
        Gradients are of sum_s seg_weights[c, s] * sse[c, s] (weights 1 if None)."""
        P, base, modes = self.rows_for(configs)
        sim = self._sim(modes)
        dv0 = dvm0 = None
        if state is not None:
            rotor = sim.row_mode.numpy() > 0
            dv0, dvm0 = state[..., 0], state[..., 2] * rotor
            P[..., ds.P_DQM0] = state[..., 1] * rotor
        loss, gP, gv = sim.run(P, grad=grad, dv0=dv0, dvm0=dvm0)
        C, S, B = len(configs), len(self.segments), len(self.block)
        sse = np.zeros((C, S))
        np.add.at(sse, (np.repeat(np.arange(C), B), np.tile(self.seg_of_row, C)), loss)
        sse[~np.isfinite(sse)] = np.inf
        if not grad:
            return sse, None, None
        gP, gv = np.nan_to_num(gP), np.nan_to_num(gv)
        if seg_weights is not None:
            w = np.asarray(seg_weights, np.float64)[np.repeat(np.arange(C), B), np.tile(self.seg_of_row, C)]
            gP, gv = gP * w[:, None, None], gv * w[:, None, None]
        grads = []
        for ci, cfg in enumerate(configs):
            gc: dict = {}
            for jn, eff in cfg.items():
                if not eff:
                    continue
                rr, kk = self.joint_rows[jn]
                R = ci * B + rr
                for en, pn, cols in gradient_map(eff):
                    g = 0.0
                    for col, mul in cols:
                        g += float(np.sum(gP[R, kk, col] * (base[R, kk, col] if mul else 1.0)))
                    gc.setdefault(jn, {}).setdefault(en, {})[pn] = g
            grads.append(gc)
        return sse, grads, np.stack([gv[..., 0], gP[..., ds.P_DQM0], gv[..., 1]], axis=-1)

    def mse(self, sse: np.ndarray) -> np.ndarray:
        """Per-config MSE pooled over segments."""
        return sse.sum(axis=1) / self.weight_sum.sum()

    def objective(self, sse: np.ndarray) -> np.ndarray:
        """Per-config mean over segments of log(segment MSE + eps2): every segment counts the same,
        so one transient far from the model (a start-up, a collision) cannot dominate a fit."""
        return np.log(sse / self.weight_sum[None, :] + self.eps2).mean(axis=1)

    def objective_weights(self, sse: np.ndarray) -> np.ndarray:
        """d objective / d sse[c, s]: the segment weights that make a gradient of the objective."""
        S = sse.shape[1]
        w = 1.0 / (S * (sse + self.eps2 * self.weight_sum[None, :]))
        return np.where(np.isfinite(w), w, 0.0)

    def n_rows(self, n_configs: int) -> int:
        return n_configs * len(self.block)

    def state_shape(self, n_configs: int) -> tuple[int, int, int]:
        return (self.n_rows(n_configs), self.nd, 3)

    def state_step(self) -> np.ndarray:
        """Adam step sizes of the initial-state offsets (velocity, rotor position, rotor velocity):
        2 % of the recordings' 95th-percentile speed, times `state_scale`."""
        speeds = [np.percentile(np.abs(r.vel), 95) for r in self.data.recs]
        v = 0.02 * max(float(np.mean(speeds)), 1e-3)
        return np.array([v, 2e-3, v]) * self.state_scale

    def state_bound(self) -> np.ndarray:
        """Largest initial-state offsets (rows, nd, 3: velocity, rotor position, rotor velocity) a
        segment may take: enough for the error of the measured or estimated velocity, too little to
        let a segment coast on a made-up velocity (which would favour sluggish, high-inertia models).
        A logged velocity is off by its noise (10 % of the speed's spread); an estimate from positions
        also by the local fit's bias, which grows with the acceleration over its window (a 50 Hz log of
        a step response: several rad/s), so its bound adds |acceleration| x 3 sample periods. A rotor
        starts at static balance with the link's velocity and gets no offsets of its own: they would
        give transmission models freedoms the rigid ones lack (a stiff spring then beats the armature
        it imitates on short segments)."""
        if self._bound is None:
            d = self.data
            speed = max(float(np.mean([np.std(r.vel) for r in d.recs])), 1e-3)
            b = np.zeros((len(self.block), self.nd, 3))
            for r, (si, c) in enumerate(self.block):
                s = self.segments[si]
                rd = d.recs[s.rec]
                dt = float(np.median(np.diff(rd.rec.t)))
                for k, j in enumerate(d.chains[c].cols):
                    extra = 0.0 if rd.rec.qd is not None else 3 * dt * abs(float(rd.acc[s.i0, j]))
                    b[r, k, 0] = 0.1 * speed + extra
            self._bound = b
        return self._bound

    def clip_state(self, x: np.ndarray) -> np.ndarray:
        b = np.tile(self.state_bound(), (x.shape[0] // len(self.block), 1, 1))
        return np.clip(x, -b, b)

    def segment_mse(self, sse: np.ndarray) -> np.ndarray:
        return sse / self.weight_sum[None, :]


def cfg_effects(cfg: Config, order: list[str]) -> list[dict]:
    """Report form: [{"name", "params"}] in `order`; params scalar for one joint, else per joint."""
    joints = list(cfg)
    out = []
    for e in order:
        if len(joints) == 1:
            params = dict(cfg[joints[0]].get(e, {}))
        else:
            params = {p: {j: cfg[j][e][p] for j in joints if e in cfg[j]} for p in cfg[joints[0]].get(e, {})}
        out.append({"name": e, "params": params})
    return out


def restrict(cfg: Config, effects: tuple[str, ...]) -> Config:
    """A copy of `cfg` with only `effects` on each joint."""
    return {j: {e: dict(v) for e, v in c.items() if e in effects} for j, c in cfg.items()}
