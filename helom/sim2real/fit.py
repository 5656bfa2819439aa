"""Fitting effect parameters by gradient descent through the differentiable simulator.

Recordings are cut into segments, each simulated from its own measured state (multiple shooting),
so a fit of a few hundred Adam steps sees every segment at once and errors do not compound over a
whole recording. Every configuration (candidate effect set x initial guess) is a block of rows of
one DiffSim batch: the whole candidate library is fitted in one pass of launches.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import mujoco
import numpy as np

from helom.sim2real import diffsim as ds
from helom.sim2real.effects import LIBRARY, Scales, apply_row, backlash_stiffness, nominal_row, param_gradient
from helom.sim2real.load import JointLoad, joint_load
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
    streams: list[int]  # stream index per joint
    tables: list[int]  # table index per joint
    load: JointLoad | None = None  # whole-robot logs with tau: the rest of the robot's load


@dataclass
class Segment:
    rec: int
    i0: int
    i1: int


class Dataset:
    """Recordings on the physics-step grid: command streams, tables, velocity estimates, and for
    whole-robot logs with tau the load from the rest of the robot (load.py)."""

    def __init__(self, recs: list[Recording]):
        self.recs: list[RecData] = []
        self.streams: list[ds.Stream] = []
        self.tables: list[tuple[np.ndarray, np.ndarray, float, float]] = []
        self.joint_nominals = []  # per table
        self.notes: list[str] = []
        models: dict[str, tuple[mujoco.MjModel, ModelNominal, list[int]]] = {}
        for rec in recs:
            key = str(rec.model_path)
            if key not in models:
                m = mujoco.MjModel.from_xml_path(key)
                nomm = extract(m, rec.joint_names)
                ids = []
                for jn in nomm.joints:
                    ids.append(len(self.tables))
                    self.tables.append((jn.inertia_table, jn.torque_table, jn.table_lo, jn.table_step))
                    self.joint_nominals.append(jn)
                models[key] = (m, nomm, ids)
            m, nomm, ids = models[key]
            load = joint_load(m, rec, nomm) if rec.measured_load else None
            if rec.whole_robot and load is None:
                self.notes.append(
                    f"{rec.name}: whole-robot log without tau: fitted per joint without the load of the "
                    "ground and the rest of the robot"
                )
            h = nomm.timestep
            n = int(np.ceil((rec.t[-1] - rec.t[0]) / h)) + 2
            grid = rec.t[0] + h * np.arange(n)
            k = zoh_index(rec.t, grid)
            sids = []
            for j in range(rec.n_joints):

                def col(a, default, k=k, j=j, n=n):
                    return a[k, j] if a is not None else np.full(n, default)

                def lerp(attr, j=j, grid=grid, t=rec.t, load=load):  # continuous, not a held command
                    return None if load is None else np.interp(grid, t, getattr(load, attr)[:, j])

                self.streams.append(
                    ds.Stream(
                        cmd_pos=rec.q_cmd[k, j],
                        cmd_vel=col(rec.qd_cmd, 0.0),
                        tau_ff=col(rec.tau_ff, 0.0),
                        servo_on=col(rec.servo_on, 1.0),
                        inertia=lerp("inertia"),
                        tau_load=lerp("tau_load"),
                    )
                )
                sids.append(len(self.streams) - 1)
            vel, acc = local_quadratic(rec.t, rec.q)
            if rec.qd is not None:
                vel = rec.qd
            if load is not None:
                acc = load.acc  # the acceleration the load was computed with (a rotor's start)
            self.recs.append(RecData(rec, nomm, vel, acc, sids, ids, load))
        hs = {r.nominal.timestep for r in self.recs}
        if len(hs) != 1:
            raise ValueError(f"recordings' models have different timesteps {sorted(hs)}; use one")
        self.timestep = hs.pop()
        self.joint_names = recs[0].joint_names

    def scales(self, rec_ids: list[int]) -> list[Scales]:
        """Per-joint magnitudes of the data, for initial guesses and bounds."""
        out = []
        for j in range(len(self.joint_names)):
            taus, vs, inert, kps, kds, dts = [], [], [], [], [], []
            for i in rec_ids:
                rd = self.recs[i]
                nom = rd.nominal.joints[j]
                r = rd.rec
                vc = 0 if r.qd_cmd is None else r.qd_cmd[:, j]
                taus.append(
                    nom.kp * (r.q_cmd[:, j] - r.q[:, j])
                    + nom.kvv * (vc - rd.vel[:, j])
                    - nom.kvp * rd.vel[:, j]
                )
                vs.append(rd.vel[:, j])
                inert.append(np.mean(rd.load.inertia[:, j] if rd.load else nom.inertia(r.q[:, j])))
                kps.append(nom.kp)
                kds.append(nom.kvp + nom.kvv)
                dts.append(r.control_dt)
            tau, v = np.concatenate(taus), np.concatenate(vs)
            kp = float(np.mean(kps))
            tau_rms = max(float(np.sqrt(np.mean(tau**2))), 1e-6)
            out.append(
                Scales(
                    inertia=float(np.mean(inert)),
                    kp=kp,
                    kd=float(np.mean(kds)),
                    tau=tau_rms,
                    tau_peak=max(float(np.percentile(np.abs(tau), 99)), tau_rms),
                    speed=max(float(np.std(v)), 1e-3),
                    speed_peak=max(float(np.percentile(np.abs(v), 99)), 1e-3),
                    control_dt=float(np.median(dts)),
                    timestep=self.timestep,
                )
            )
        return out

    def segments(self, rec_ids: list[int], length: float) -> list[Segment]:
        out = []
        for i in rec_ids:
            t = self.recs[i].rec.t
            edges = np.arange(t[0], t[-1], length)
            idx = np.searchsorted(t, edges)
            idx = list(idx) + [len(t)]
            for a, b in zip(idx[:-1], idx[1:], strict=True):
                if b - a >= 4:
                    out.append(Segment(i, int(a), int(b)))
        return out


class Problem:
    """Sum of squared position errors of segments under parameter configurations."""

    def __init__(self, data: Dataset, segments: list[Segment], burn_in: float = 0.0):
        self.data, self.segments, self.burn_in = data, segments, burn_in
        self.eps2 = 1e-8  # rad^2; the workflow sets the squared noise floor
        h = data.timestep
        self.seg_start = []
        self.seg_steps = []
        for s in segments:
            t = data.recs[s.rec].rec.t
            start = int(round((t[s.i0] - t[0]) / h))
            self.seg_start.append(start)
            self.seg_steps.append(int(np.ceil((t[s.i1 - 1] - t[0]) / h - start)) + 2)
        self.L = max(self.seg_steps)
        self._cache: dict[tuple, ds.DiffSim] = {}
        self.weight_sum = np.zeros(len(segments))
        J = len(data.joint_names)
        for si, s in enumerate(segments):
            t = data.recs[s.rec].rec.t
            w = (t[s.i0 : s.i1] - t[s.i0]) >= self.burn_in
            self.weight_sum[si] = w.sum() * J

    def _sim(self, modes: tuple[int, ...]) -> ds.DiffSim:
        """DiffSim with one row per (config, segment, joint); configs differ only in their modes."""
        if modes in self._cache:
            return self._cache[modes]
        d = self.data
        h = d.timestep
        rows, s_row, s_step, s_frac, s_val, s_w = [], [], [], [], [], []
        J = len(d.joint_names)
        for mode_c in modes:
            for si, s in enumerate(self.segments):
                rd = d.recs[s.rec]
                t = rd.rec.t
                start = self.seg_start[si]
                for j in range(J):
                    nom = rd.nominal.joints[j]
                    r = len(rows)
                    mode = mode_c[j] if isinstance(mode_c, tuple) else mode_c
                    rows.append(
                        ds.Row(
                            table=rd.tables[j],
                            stream=rd.streams[j],
                            start=start,
                            mode=int(mode),
                            q0=float(rd.rec.q[s.i0, j]),
                            v0=float(rd.vel[s.i0, j]),
                            a0=float(rd.acc[s.i0, j]),
                            consts=(0.0, 0.0, nom.invweight0),
                        )
                    )
                    x = (t[s.i0 : s.i1] - t[0]) / h - start
                    x = np.clip(x, 0, self.L - 1e-6)
                    n = np.floor(x).astype(np.int64)
                    n = np.minimum(n, self.L - 1)
                    w = ((t[s.i0 : s.i1] - t[s.i0]) >= self.burn_in).astype(np.float64)
                    s_row.append(np.full(len(n), r))
                    s_step.append(n)
                    s_frac.append(x - n)
                    s_val.append(rd.rec.q[s.i0 : s.i1, j])
                    s_w.append(w)
        cat = np.concatenate
        sim = ds.DiffSim(
            h, self.L, rows, d.streams, d.tables, (cat(s_row), cat(s_step), cat(s_frac), cat(s_val), cat(s_w))
        )
        if len(self._cache) > 6:
            self._cache.pop(next(iter(self._cache)))
        self._cache[modes] = sim
        return sim

    def rows_for(self, configs: list[Config]) -> tuple[np.ndarray, list, tuple]:
        d = self.data
        J = len(d.joint_names)
        P, base, modes = [], [], []
        for cfg in configs:
            mode_c = []
            for j in range(J):
                jn = d.joint_names[j]
                mode_c.append(apply_row(np.zeros(ds.NP), cfg.get(jn, {}))[1])
            modes.append(tuple(mode_c))
            for s in self.segments:
                rd = d.recs[s.rec]
                for j in range(J):
                    nom = rd.nominal.joints[j]
                    Pn = nominal_row(nom)
                    eff = cfg.get(d.joint_names[j], {})
                    row, _ = apply_row(Pn, eff, d.timestep)
                    if "backlash" in eff and "series_elasticity" not in eff:
                        pass  # the kernel derives the contact stiffness
                    P.append(row)
                    base.append(Pn)
        return np.array(P), base, tuple(modes)

    def evaluate(
        self,
        configs: list[Config],
        grad: bool = False,
        state: np.ndarray | None = None,
        seg_weights: np.ndarray | None = None,
    ) -> tuple[np.ndarray, list | None, np.ndarray | None]:
        """(C, S) sums of squared errors; with `grad`, per config {joint: {effect: {param: dL/dp}}}
        of the total over segments, and dL/d(initial-state offsets) per row. `state` (C*S*J, 2)
        offsets each row's initial velocity (from the measured one), rotor position (from static
        balance) and rotor velocity: nuisance parameters of the segment, not of the model.
        Gradients are of sum_s seg_weights[c, s] * sse[c, s] (weights 1 if None)."""
        P, base, modes = self.rows_for(configs)
        sim = self._sim(modes)
        dv0 = dvm0 = None
        if state is not None:
            rotor = np.array([r.mode for r in sim.rows]) > 0
            dv0, dvm0 = state[:, 0], state[:, 2] * rotor
            P[:, ds.P_DQM0] = state[:, 1] * rotor
        loss, gP, gv = sim.run(P, grad=grad, dv0=dv0, dvm0=dvm0)
        C, S, J = len(configs), len(self.segments), len(self.data.joint_names)
        sse = loss.reshape(C, S, J).sum(axis=2)
        bad = ~np.isfinite(sse)
        sse[bad] = np.inf
        if not grad:
            return sse, None, None
        if seg_weights is not None:
            w = np.repeat(np.asarray(seg_weights, np.float64).reshape(-1), J)
            gP, gv = gP * w[:, None], gv * w[:, None]
        grads = []
        r = 0
        for cfg in configs:
            gc: dict = {}
            for _s in range(S):
                for j in range(J):
                    jn = self.data.joint_names[j]
                    eff = cfg.get(jn, {})
                    if eff:
                        g = param_gradient(base[r], eff, np.nan_to_num(gP[r]))
                        for en, gp in g.items():
                            for pn, val in gp.items():
                                gc.setdefault(jn, {}).setdefault(en, {}).setdefault(pn, 0.0)
                                gc[jn][en][pn] += val
                    r += 1
            grads.append(gc)
        return sse, grads, np.nan_to_num(np.stack([gv[:, 0], gP[:, ds.P_DQM0], gv[:, 1]], axis=1))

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
        return n_configs * len(self.segments) * len(self.data.joint_names)

    def state_step(self) -> np.ndarray:
        """Adam step sizes of the initial-state offsets (velocity, rotor position)."""
        speeds = [np.percentile(np.abs(r.vel), 95) for r in self.data.recs]
        v = 0.02 * max(float(np.mean(speeds)), 1e-3)
        return np.array([v, 2e-3, v])

    def refine(self, configs: list[Config], iters: int = 40) -> tuple[np.ndarray, np.ndarray]:
        """Segment SSEs (C, S) after fitting each segment's initial velocity with the model fixed:
        the model is scored, not the noise of a differentiated encoder."""
        x = np.zeros((self.n_rows(len(configs)), 3))
        adam = _Adam(x.shape, self.state_step())
        best_sse = None
        for it in range(iters + 1):
            sse, _, gx = self.evaluate(configs, grad=it < iters, state=x)
            best_sse = sse.copy() if best_sse is None else np.minimum(best_sse, sse)
            if it == iters:
                break
            # each row's own segment error: normalise per segment (the offsets are per segment)
            w = np.repeat(self.objective_weights(sse).reshape(-1), len(self.data.joint_names))
            x = self.clip_state(adam.step(x, gx * w[:, None], it))
        return best_sse, x

    def state_bound(self) -> np.ndarray:
        """Largest initial-state offsets (velocity, rotor position, rotor velocity) a segment may take:
        enough for the noise of a measured or estimated velocity, too little to let a segment coast
        on a made-up velocity (which would favour sluggish, high-inertia models)."""
        speed = max(float(np.mean([np.std(r.vel) for r in self.data.recs])), 1e-3)
        return np.array([0.1 * speed, 0.05, 0.3 * speed])

    def clip_state(self, x: np.ndarray) -> np.ndarray:
        b = self.state_bound()
        return np.clip(x, -b, b)


class _Adam:
    def __init__(self, shape, lr: float, b1: float = 0.9, b2: float = 0.999):
        self.m = np.zeros(shape)
        self.v = np.zeros(shape)
        self.lr, self.b1, self.b2 = lr, b1, b2

    def step(self, x: np.ndarray, g: np.ndarray, it: int, scale: float = 1.0) -> np.ndarray:
        self.m = self.b1 * self.m + (1 - self.b1) * g
        self.v = self.b2 * self.v + (1 - self.b2) * g * g
        mh = self.m / (1 - self.b1 ** (it + 1))
        vh = self.v / (1 - self.b2 ** (it + 1))
        return x - self.lr * scale * mh / (np.sqrt(vh) + 1e-30)


@dataclass
class FitResult:
    effects: tuple[str, ...]
    config: Config
    fit_objective: float  # Problem.objective on the fit segments
    n_params: int
    history: list[float] = field(default_factory=list)


def _params_of(effects: tuple[str, ...], data: Dataset, scales: list[Scales]):
    """[(joint, effect, Param, Scales)] of the free parameters of an effect set."""
    out = []
    for j, jn in enumerate(data.joint_names):
        nom = data.recs[0].nominal.joints[j]
        for e in effects:
            for p in LIBRARY[e].active_params(nom):
                if e == "backlash" and p.name == "rotor_inertia" and "series_elasticity" in effects:
                    continue
                out.append((jn, e, p, scales[j]))
    return out


def _project(cfg: Config, data: Dataset, scales: list[Scales]) -> None:
    """Clamp to bounds; keep the transmission spring integrable at the timestep."""
    h = data.timestep
    for j, jn in enumerate(data.joint_names):
        s = scales[j]
        for e, vals in cfg.get(jn, {}).items():
            for p in LIBRARY[e].params:
                if p.name in vals:
                    lo, hi = p.bounds(s)
                    vals[p.name] = float(np.clip(vals[p.name], lo, hi))
        se = cfg.get(jn, {}).get("series_elasticity")
        if se:
            jm = se["rotor_inertia"]
            kmax = 0.25 / (h * h) / (1.0 / jm + 1.0 / s.inertia)
            se["stiffness"] = float(min(se["stiffness"], kmax))


def initial_configs(
    effects: tuple[str, ...], warm: Config, data: Dataset, scales: list[Scales], max_starts: int = 24
) -> list[Config]:
    """Warm-start values where known; a grid over the initial guesses of the others (the same grid
    index for every joint, each joint's values from its own scales, to keep the starts few)."""
    allp = _params_of(effects, data, scales)
    keys = sorted({(e, p.name) for jn, e, p, _ in allp if p.name not in warm.get(jn, {}).get(e, {})})
    sizes = []
    for e, pn in keys:
        p = next(p for p in LIBRARY[e].params if p.name == pn)
        sizes.append(len(p.grid(scales[0])))
    combos = list(itertools.product(*[range(n) for n in sizes]))
    if len(combos) > max_starts:
        rng = np.random.default_rng(0)
        combos = [combos[i] for i in sorted(rng.choice(len(combos), max_starts, replace=False))]
    out = []
    for combo in combos:
        cfg: Config = {}
        for jn, e, p, s in allp:
            known = warm.get(jn, {}).get(e, {})
            val = known[p.name] if p.name in known else p.grid(s)[combo[keys.index((e, p.name))]]
            cfg.setdefault(jn, {}).setdefault(e, {})[p.name] = float(val)
        _project(cfg, data, scales)
        out.append(cfg)
    return out


def _to_u(p, val: float, s: Scales) -> float:
    return float(np.log(max(val, 1e-300))) if p.log else val / p.scale(s)


def _from_u(p, u: float, s: Scales) -> float:
    return float(np.exp(u)) if p.log else u * p.scale(s)


def fit(
    problem: Problem,
    candidates: list[tuple[tuple[str, ...], Config]],
    scales: list[Scales],
    iters: int = 120,
    lr: float = 0.08,
    keep: int = 3,
) -> list[FitResult]:
    """Fit every candidate (effect set, warm-start values): a grid of starts scored forward only,
    then Adam on the best `keep` starts of each, jointly with each segment's initial velocity."""
    data = problem.data
    starts: list[tuple[int, Config]] = []
    for ci, (effects, warm) in enumerate(candidates):
        # warm starts (earlier rounds' values) and fresh ones: an earlier effect's value may have
        # compensated for the effect now added
        cfgs = initial_configs(effects, warm, data, scales)
        if warm and any(warm.values()):
            cfgs += initial_configs(effects, {}, data, scales, max_starts=16)
        for cfg in cfgs:
            starts.append((ci, cfg))
    sse, _, _ = problem.evaluate([c for _, c in starts])
    mse0 = problem.objective(sse)
    chosen: list[tuple[int, Config]] = []
    chosen_sse = []
    for ci in range(len(candidates)):
        idx = sorted((k for k, (c, _) in enumerate(starts) if c == ci), key=lambda k: mse0[k])
        chosen += [starts[k] for k in idx[:keep]]
        chosen_sse += [sse[k] for k in idx[:keep]]
    seg_w = problem.objective_weights(np.array(chosen_sse))
    configs = [c for _, c in chosen]
    owners = [ci for ci, _ in chosen]
    plist = [_params_of(candidates[ci][0], data, scales) for ci in owners]
    to_u = lambda cfg, pl: np.array([_to_u(p, cfg[jn][e][p.name], s) for jn, e, p, s in pl])  # noqa: E731
    u = [to_u(cfg, pl) for cfg, pl in zip(configs, plist, strict=True)]
    adams = [_Adam(x.shape, lr) for x in u]
    x0 = np.zeros((problem.n_rows(len(configs)), 3))
    adam_x = _Adam(x0.shape, problem.state_step())
    rows_per = problem.n_rows(1)
    best = [(np.inf, None) for _ in configs]
    hist: list[list[float]] = [[] for _ in configs]
    lr_scale = np.ones(len(configs))
    for it in range(iters + 1):
        for k, (cfg, pl) in enumerate(zip(configs, plist, strict=True)):
            for (jn, e, p, s), uv in zip(pl, u[k], strict=True):
                cfg[jn][e][p.name] = _from_u(p, uv, s)
            _project(cfg, data, scales)
            u[k] = to_u(cfg, pl)
        sse, grads, gx = problem.evaluate(configs, grad=it < iters, state=x0, seg_weights=seg_w)
        mse = problem.objective(sse)
        seg_w = np.where(np.isfinite(sse), problem.objective_weights(sse), seg_w)
        for k in range(len(configs)):
            hist[k].append(float(mse[k]))
            if mse[k] < best[k][0]:
                best[k] = (float(mse[k]), _copy(configs[k]))
            elif not np.isfinite(mse[k]) and best[k][1] is not None:
                configs[k] = _copy(best[k][1])
                u[k] = to_u(configs[k], plist[k])
                lr_scale[k] *= 0.5
        if it == iters:
            break
        sched = 0.1 + 0.9 * 0.5 * (1 + np.cos(np.pi * it / max(iters - 1, 1)))
        for k, pl in enumerate(plist):
            if not len(pl) or not np.isfinite(mse[k]):
                continue
            g = np.array([grads[k].get(jn, {}).get(e, {}).get(p.name, 0.0) for jn, e, p, s in pl])
            dpdu = np.array([configs[k][jn][e][p.name] if p.log else p.scale(s) for jn, e, p, s in pl])
            u[k] = adams[k].step(u[k], g * dpdu, it, lr_scale[k] * sched)
        ok = np.repeat(np.isfinite(mse), rows_per)[:, None]
        x0 = np.where(ok, problem.clip_state(adam_x.step(x0, gx, it)), 0.0)
    results = []
    for ci, (effects, _) in enumerate(candidates):
        ks = [k for k, o in enumerate(owners) if o == ci]
        kb = min(ks, key=lambda k: best[k][0])
        npar = len(_params_of(effects, data, scales))
        results.append(FitResult(effects, best[kb][1] or configs[kb], best[kb][0], npar, hist[kb]))
    return results


def _copy(cfg: Config) -> Config:
    return {j: {e: dict(v) for e, v in ej.items()} for j, ej in cfg.items()}


def backlash_k(cfg_joint: dict, link_inertia: float, h: float) -> float:
    bl = cfg_joint["backlash"]
    return backlash_stiffness(bl["rotor_inertia"], link_inertia, h)
