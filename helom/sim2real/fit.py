"""Fitting effect parameters by gradient descent (Adam) through the differentiable simulator.

Each candidate (effect set, warm-start values) is started from a small grid of initial guesses (one
grid index for every joint, plus per-joint variants of the best of them for parameters flagged
`per_joint_starts`, the torque limit: coordinate_starts), scored forward only; the best few are
refined by Adam on log parameters (linear for a delay), jointly
with each segment's initial velocities (nuisance parameters), on the mean log segment MSE
(dataset.Problem.objective). Gradients come from wp.Tape through diffsim's kernels. `polish_fits`
then refines a fit by block-coordinate descent (offsets at fixed parameters, parameters at fixed
offsets): the workflow polishes the named model once selection is done.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from helom.sim2real.dataset import Config, Dataset, Problem
from helom.sim2real.effects import LIBRARY, Scales


class Adam:
    def __init__(self, shape, lr, b1: float = 0.9, b2: float = 0.999):
        self.m = np.zeros(shape)
        self.v = np.zeros(shape)
        self.lr, self.b1, self.b2 = lr, b1, b2

    def step(self, x: np.ndarray, g: np.ndarray, it: int, scale=1.0) -> np.ndarray:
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


def params_of(effects: tuple[str, ...], data: Dataset, scales: list[Scales]):
    """[(joint, effect, Param, Scales)] of the free parameters of an effect set (one value per joint)."""
    out = []
    for j, jn in enumerate(data.joint_names):
        for e in effects:
            for p in LIBRARY[e].params:
                if e == "backlash" and p.name == "rotor_inertia" and "series_elasticity" in effects:
                    continue
                out.append((jn, e, p, scales[j]))
    return out


SPRING_OMEGA_H = 1.9
"""Largest omega x timestep of a fitted transmission spring (omega^2 = k (1 / Jm + 1 / I)): MuJoCo
integrates the spring explicitly (semi-implicit Euler, stable below 2) and the fitting simulator the
same way, step for step, so any spring below the edge is one both integrate alike; the bound only keeps
fits off the unstable edge itself. 0.5 (until 2026-12-18) and 1.0 (until 2026-12-24) excluded
benchmark truths: stiff springs on light rotors (tuning seeds 38 and 104: fitted 63 % and 31 % below
the true stiffness at 1.0, 29 % and 1.3 % at 1.9; docs/sim2real/README.md section 3)."""


def project(cfg: Config, data: Dataset, scales: list[Scales]) -> None:
    """Clamp to bounds; keep the transmission spring integrable at the timestep (SPRING_OMEGA_H)."""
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
            kmax = (SPRING_OMEGA_H / h) ** 2 / (1.0 / jm + 1.0 / s.inertia)
            se["stiffness"] = float(min(se["stiffness"], kmax))


def initial_configs(
    effects: tuple[str, ...], warm: Config, data: Dataset, scales: list[Scales], max_starts: int = 24
) -> list[Config]:
    """Warm-start values where known; a grid over the initial guesses of the others (the same grid
    index for every joint, each joint's values from its own scales, to keep the starts few)."""
    allp = params_of(effects, data, scales)
    keys = sorted({(e, p.name) for jn, e, p, _ in allp if p.name not in warm.get(jn, {}).get(e, {})})
    sizes = [len(next(p for p in LIBRARY[e].params if p.name == pn).grid(scales[0])) for e, pn in keys]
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
        project(cfg, data, scales)
        out.append(cfg)
    return out


def coordinate_starts(
    effects: tuple[str, ...], base: Config, data: Dataset, scales: list[Scales]
) -> list[tuple[tuple[str, str, str], Config]]:
    """Variants of `base` with one joint's value of a `per_joint_starts` parameter moved to each of
    that joint's grid values, keyed (joint, effect, param): initial_configs uses one grid index for
    every joint, so a joint whose own limit is far from the shared index starts (and, where the
    gradient vanishes, stays) off (benchmark tuning seeds 379 and 565: the third joint's torque limit
    stayed at its non-binding start of 3.6 Nm against the true 1.5 Nm)."""
    out = []
    for jn, e, p, s in params_of(effects, data, scales):
        if not p.per_joint_starts:
            continue
        for val in p.grid(s):
            cfg = copy_config(base)
            cfg[jn][e][p.name] = float(val)
            project(cfg, data, scales)
            out.append(((jn, e, p.name), cfg))
    return out


def _per_joint_best(base: Config, base_obj: float, variants, objs: np.ndarray) -> Config | None:
    """`base` with each coordinate at its best variant's value where that beat `base` (the coordinates
    are joints, nearly independent): None when no variant improved."""
    best: dict[tuple[str, str, str], tuple[float, float]] = {}
    for (key, cfg), o in zip(variants, objs, strict=True):
        jn, e, pn = key
        if np.isfinite(o) and o < base_obj and o < best.get(key, (np.inf, 0.0))[0]:
            best[key] = (float(o), cfg[jn][e][pn])
    if not best:
        return None
    out = copy_config(base)
    for (jn, e, pn), (_, val) in best.items():
        out[jn][e][pn] = val
    return out


def _to_u(p, val: float, s: Scales) -> float:
    return float(np.log(max(val, 1e-300))) if p.log else val / p.scale(s)


def _from_u(p, u: float, s: Scales) -> float:
    return float(np.exp(u)) if p.log else u * p.scale(s)


def copy_config(cfg: Config) -> Config:
    return {j: {e: dict(v) for e, v in ej.items()} for j, ej in cfg.items()}


def _u_of(cfg: Config, pl) -> np.ndarray:
    """The optimizer's coordinates of `cfg`'s free parameters `pl` (params_of): log or linear."""
    return np.array([_to_u(p, cfg[jn][e][p.name], s) for jn, e, p, s in pl])


def _set_u(cfg: Config, pl, u: np.ndarray, data: Dataset, scales: list[Scales]) -> None:
    """`cfg`'s free parameters from coordinates `u`, then projected onto their bounds."""
    for (jn, e, p, s), uv in zip(pl, u, strict=True):
        cfg[jn][e][p.name] = _from_u(p, uv, s)
    project(cfg, data, scales)


def _u_gradient(grads: dict, cfg: Config, pl) -> np.ndarray:
    """d objective / d u from the per-parameter gradients Problem.evaluate gives (chain rule through
    the log or linear coordinate)."""
    g = np.array([grads.get(jn, {}).get(e, {}).get(p.name, 0.0) for jn, e, p, s in pl])
    return g * np.array([cfg[jn][e][p.name] if p.log else p.scale(s) for jn, e, p, s in pl])


def refine(problem: Problem, configs: list[Config], iters: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Segment SSEs (C, S) after fitting each segment's initial velocities with the model fixed:
    the model is scored, not the noise of a differentiated encoder."""
    x = np.zeros(problem.state_shape(len(configs)))
    adam = Adam(x.shape, problem.state_step())
    best_sse = None
    for it in range(iters + 1):
        sse, _, gx = problem.evaluate(configs, grad=it < iters, state=x)
        best_sse = sse.copy() if best_sse is None else np.minimum(best_sse, sse)
        if it == iters:
            break
        # each row's own segment error: normalise per segment (the offsets are per segment)
        w = problem.objective_weights(sse)
        B = len(problem.block)
        wr = w[np.repeat(np.arange(len(configs)), B), np.tile(problem.seg_of_row, len(configs))]
        x = problem.clip_state(adam.step(x, gx * wr[:, None, None], it))
    return best_sse, x


def _add_coordinate_starts(problem: Problem, candidates, scales, starts, sse, obj0):
    """Per-joint grid starts (coordinate_starts) around each candidate's best start, scored forward,
    and their per-joint best combined: appended to `starts`; returns the extended (sse, objective)."""
    data = problem.data
    variants: list[tuple[int, tuple[str, str, str], Config]] = []
    bases: dict[int, tuple[int, list[Config]]] = {}  # candidate: (its best start, every config scored)
    for ci, (effects, _) in enumerate(candidates):
        idx = [k for k, (c, _) in enumerate(starts) if c == ci]
        if not idx:
            continue
        kb = min(idx, key=lambda k: obj0[k])
        # a variant equal to a start already scored (every one, on a single joint) would only take a
        # kept start's place from a different one
        seen = [starts[k][1] for k in idx]
        for key, cfg in coordinate_starts(effects, starts[kb][1], data, scales):
            if cfg not in seen:
                seen.append(cfg)
                variants.append((ci, key, cfg))
        bases[ci] = (kb, seen)
    if not variants:
        return sse, obj0
    sse_v, _, _ = problem.evaluate([c for _, _, c in variants])
    obj_v = problem.objective(sse_v)
    combined = []
    for ci, (kb, seen) in bases.items():
        mine = [k for k, v in enumerate(variants) if v[0] == ci]
        if not mine:
            continue
        cfg = _per_joint_best(starts[kb][1], float(obj0[kb]), [variants[k][1:] for k in mine], obj_v[mine])
        if cfg is not None and cfg not in seen:
            combined.append((ci, cfg))
    starts += [(ci, cfg) for ci, _, cfg in variants]
    sse, obj0 = np.concatenate([sse, sse_v]), np.concatenate([obj0, obj_v])
    if combined:
        sse_c, _, _ = problem.evaluate([c for _, c in combined])
        starts += combined
        sse, obj0 = np.concatenate([sse, sse_c]), np.concatenate([obj0, problem.objective(sse_c)])
    return sse, obj0


def fit(
    problem: Problem,
    candidates: list[tuple[tuple[str, ...], Config]],
    scales: list[Scales],
    iters: int = 120,
    lr: float = 0.08,
    keep: int = 3,
    fresh: bool = True,
) -> list[FitResult]:
    """Fit every candidate (effect set, warm-start values): a grid of starts scored forward only,
    then Adam on the best `keep` starts of each, jointly with each segment's initial velocities.
    With `fresh`, warm-started candidates also get grid starts of their own."""
    data = problem.data
    starts: list[tuple[int, Config]] = []
    for ci, (effects, warm) in enumerate(candidates):
        # warm starts (earlier rounds' values) and fresh ones: an earlier effect's value may have
        # compensated for the effect now added
        cfgs = initial_configs(effects, warm, data, scales)
        if fresh and warm and any(warm.values()):
            cfgs += initial_configs(effects, {}, data, scales, max_starts=16)
        starts += [(ci, cfg) for cfg in cfgs]
    sse, _, _ = problem.evaluate([c for _, c in starts])
    obj0 = problem.objective(sse)
    sse, obj0 = _add_coordinate_starts(problem, candidates, scales, starts, sse, obj0)
    chosen: list[tuple[int, Config]] = []
    chosen_sse = []
    for ci in range(len(candidates)):
        idx = sorted((k for k, (c, _) in enumerate(starts) if c == ci), key=lambda k: obj0[k])
        chosen += [starts[k] for k in idx[:keep]]
        chosen_sse += [sse[k] for k in idx[:keep]]
    seg_w = problem.objective_weights(np.array(chosen_sse))
    configs = [c for _, c in chosen]
    owners = [ci for ci, _ in chosen]
    plist = [params_of(candidates[ci][0], data, scales) for ci in owners]
    u = [_u_of(cfg, pl) for cfg, pl in zip(configs, plist, strict=True)]
    adams = [Adam(x.shape, lr) for x in u]
    x0 = np.zeros(problem.state_shape(len(configs)))
    adam_x = Adam(x0.shape, problem.state_step())
    rows_per = problem.n_rows(1)
    best = [(np.inf, None) for _ in configs]
    hist: list[list[float]] = [[] for _ in configs]
    lr_scale = np.ones(len(configs))
    for it in range(iters + 1):
        for k, (cfg, pl) in enumerate(zip(configs, plist, strict=True)):
            _set_u(cfg, pl, u[k], data, scales)
            u[k] = _u_of(cfg, pl)
        sse, grads, gx = problem.evaluate(configs, grad=it < iters, state=x0, seg_weights=seg_w)
        obj = problem.objective(sse)
        seg_w = np.where(np.isfinite(sse), problem.objective_weights(sse), seg_w)
        for k in range(len(configs)):
            hist[k].append(float(obj[k]))
            if obj[k] < best[k][0]:
                best[k] = (float(obj[k]), copy_config(configs[k]))
            elif not np.isfinite(obj[k]) and best[k][1] is not None:
                configs[k] = copy_config(best[k][1])
                u[k] = _u_of(configs[k], plist[k])
                lr_scale[k] *= 0.5
        if it == iters:
            break
        sched = 0.1 + 0.9 * 0.5 * (1 + np.cos(np.pi * it / max(iters - 1, 1)))
        for k, pl in enumerate(plist):
            if not len(pl) or not np.isfinite(obj[k]):
                continue
            u[k] = adams[k].step(u[k], _u_gradient(grads[k], configs[k], pl), it, lr_scale[k] * sched)
        ok = np.repeat(np.isfinite(obj), rows_per)[:, None, None]
        x0 = np.where(ok, problem.clip_state(adam_x.step(x0, gx, it)), 0.0)
    results = []
    for ci, (effects, _) in enumerate(candidates):
        ks = [k for k, o in enumerate(owners) if o == ci]
        kb = min(ks, key=lambda k: best[k][0])
        npar = len(params_of(effects, data, scales))
        results.append(FitResult(effects, best[kb][1] or configs[kb], best[kb][0], npar, hist[kb]))
    return results


POLISH_ITERS = 20
"""Adam iterations of each half of a polish round (offsets, then parameters)."""
POLISH_LR = 0.01
"""Adam step on log parameters in a polish round (the joint fit's lr is 0.2: it has to travel; a
polish starts near the optimum, and on the 16 backlash tuning cases 0.01 ends closer to the truth
than 0.03: parameters within 10 % 63 -> 64 of 70, no case worse by more than 0.1 point,
docs/sim2real/README.md section 3)."""
POLISH_STATE_SCALE = 0.25
"""Scale of Problem.state_step (the offsets' Adam step) in a polish round: at the full step the
offsets' own fit at the true parameters ends worse than none on tuning seed 868, at 0.25 better
(Options.state_step_scale)."""


def _polish_offsets(problem: Problem, configs: list[Config], x: np.ndarray) -> np.ndarray:
    """Each segment's initial-state offsets fitted at fixed parameters, from `x`; every row keeps the
    best offsets it reached (a segment's error depends on its own offsets only, the model fixed)."""
    adam = Adam(x.shape, problem.state_step() * POLISH_STATE_SCALE)
    C, B = len(configs), len(problem.block)
    seg = np.tile(problem.seg_of_row, C)
    cfg_of_row = np.repeat(np.arange(C), B)
    best_x, best = x.copy(), None
    for it in range(POLISH_ITERS + 1):
        sse, _, gx = problem.evaluate(configs, grad=it < POLISH_ITERS, state=x)
        if best is None:
            best = sse.copy()
        rows = (sse < best)[cfg_of_row, seg]
        best_x[rows] = x[rows]
        best = np.minimum(best, sse)
        if it == POLISH_ITERS:
            break
        w = problem.objective_weights(sse)[cfg_of_row, seg]
        x = problem.clip_state(adam.step(x, gx * w[:, None, None], it))
    return best_x


def _polish_params(problem: Problem, results: list[FitResult], scales, x: np.ndarray) -> list[FitResult]:
    """Adam on every fit's parameters at fixed offsets `x`; each keeps the best it reached."""
    data = problem.data
    configs = [copy_config(r.config) for r in results]
    plist = [params_of(r.effects, data, scales) for r in results]
    u = [_u_of(c, pl) for c, pl in zip(configs, plist, strict=True)]
    adams = [Adam(v.shape, POLISH_LR) for v in u]
    best = [(np.inf, None) for _ in configs]
    seg_w = None
    for it in range(POLISH_ITERS + 1):
        for k, (cfg, pl) in enumerate(zip(configs, plist, strict=True)):
            _set_u(cfg, pl, u[k], data, scales)
        if seg_w is None:  # the objective's gradient weighs each segment by its own error: forward first
            seg_w = problem.objective_weights(problem.evaluate(configs, state=x)[0])
        sse, grads, _ = problem.evaluate(configs, grad=it < POLISH_ITERS, state=x, seg_weights=seg_w)
        obj = problem.objective(sse)
        for k in range(len(configs)):
            if obj[k] < best[k][0]:
                best[k] = (float(obj[k]), copy_config(configs[k]))
        if it == POLISH_ITERS:
            break
        for k, pl in enumerate(plist):
            if not len(pl) or not np.isfinite(obj[k]):
                continue
            u[k] = adams[k].step(u[k], _u_gradient(grads[k], configs[k], pl), it)
        seg_w = np.where(np.isfinite(sse), problem.objective_weights(sse), seg_w)
    out = []
    for r, (obj_k, cfg) in zip(results, best, strict=True):
        done = cfg is not None and obj_k < r.fit_objective
        out.append(
            FitResult(
                r.effects,
                cfg if done else r.config,
                obj_k if done else r.fit_objective,
                r.n_params,
                r.history,
            )
        )
    return out


def polish_fits(problem: Problem, results: list[FitResult], scales, rounds: int) -> list[FitResult]:
    """Block-coordinate descent from each fit: the segments' offsets at fixed parameters, then the
    parameters at fixed offsets, `rounds` times. The joint Adam moves every offset by about its step
    at every iteration, whatever its gradient, so its parameters end where that jitter leaves them:
    on a 2-joint backlash case (tuning seed 868) the truth, offsets refitted, scores -10.04 on the fit
    segments and the fit -9.76, 12 % off in a rotor inertia; two rounds from the fit reach -10.05 and
    all four parameters within 4 % at a parameter step of 0.03, within 3 % at POLISH_LR 0.01
    (docs/sim2real/README.md, section 3; tests/sim2real/test_s2r_polish.py). Each fit keeps its
    parameters unless a round lowers its objective. The workflow polishes the named model once
    selection is done (selection.Selector.polish), not every fit it compares: polishing every full
    fit of the selection renamed one of 12 tuning cases (129 gained a spurious load friction)."""
    x = np.zeros(problem.state_shape(len(results)))
    for _ in range(rounds):
        x = _polish_offsets(problem, [r.config for r in results], x)
        results = _polish_params(problem, results, scales, x)
    return results
