"""Naming effects: which library effects does the data support? (the workflow's "name" step)

The criterion, in order:
1. Forward selection on held-out segments. Training recordings are cut into segments (two natural
   periods of servo + load, 0.5-2 s); alternate segments fit and validate. Each round fits every
   effect not yet named on top of the current set (and the current set again, as the fair baseline).
   An effect is added if it lowers the geometric-mean validation-segment MSE by >= rel_min (10 %)
   with p <= alpha (0.01; one-sided paired t-test on the per-segment log MSE ratios; screen_alpha,
   0.05, when step 2 follows: recordings of several operating points, where step 2 confirms every
   named effect at alpha) and keeps
   whole-recording replays of the training data no worse than the current model's (long_tolerance 0;
   floating-base logs skip this: their whole-recording replay drifts whatever the model);
   among those, the lowest validation MSE x (1 + penalty x parameters) wins. Pair step: when no single
   effect passes a round, every pair of the round's pair_top (3) best singles by validation
   improvement is fitted on top of the current set and judged by the same criterion against the current
   model (>= rel_min, the same p threshold, the same penalised score, the same whole-recording check; the
   reference also refitted from those singles' fits, if that validates better); a passing
   pair is added as one step (interacting effects, e.g. a stiffer servo and its damping, may help only
   together). Swap / drop steps follow (an effect found early may stand in for one found later).
   Selection stops at the noise floor, at max_effects, or when neither a single nor a pair passes.
2. Held-out operating points. If the training recordings span several operating points (nominal
   models, i.e. servo gains; else signal types, i.e. speeds), every named effect must also pay off on
   operating points its fit has not seen: for each point, the set with and without the effect is
   refitted on the other points and scored on all of that point's segments; an effect stays only if
   removing it worsens the pooled held-out-point segment MSE by >= rel_min with p <= alpha (same
   test). The weakest failing effect is dropped and the rest re-tested, until all pass. Forward
   selection then resumes from what stays with the dropped effects out of the library (resume, on):
   a round picks one of its passing candidates, and the one it picked may have hidden another that
   holds on unseen points; whatever it adds is tested the same way, until nothing is dropped.
3. The named set must explain >= explain_min (50 %) of the nominal validation error above the floor
   eps2 (sigma^2) that every validation score carries (the geometric mean of segment MSE + eps2: a
   perfect model scores eps2, so the share is measured of val_nominal - eps2); else nothing is named
   and the workflow falls back to the actuator network.
Then, the names decided, the named set's parameters are polished on the fit segments (Selector.polish,
fit.polish_fits: segment offsets and parameters in turn, Options.polish_rounds) and the polished ones
reported if they lower the fit objective and keep the whole-recording check.
Effects are non-overlapping by construction (effects.py), so a flexible one cannot stand in for
another's parameters; an effect that is identifiable only on some data (servo_damping: servo-off
samples, effects.SERVO_OFF_MIN) is a candidate only on such data (effects.offered).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from helom.sim2real.dataset import Config, Segment, cfg_effects, restrict
from helom.sim2real.effects import EFFECT_NAMES, offered
from helom.sim2real.fit import FitResult, copy_config
from helom.sim2real.segments import auto_segment, operating_points, split_segments, spread


@dataclass
class Engine:
    """The fitting simulator a selection runs on: the Warp chain simulator (gradients by wp.Tape) or
    MuJoCo itself (mjfit.py, floating-base logs)."""

    name: str
    data: Any  # has .recs, .joint_names, .scales(ids), .segments(ids, length)
    problem: Callable[[list[Segment], float], Any]
    fit: Callable[..., list[FitResult]]  # (problem, candidates, scales, iters=, lr=)
    refine: Callable[[Any, list[Config]], tuple[np.ndarray, np.ndarray]]
    # (problem, results, scales, rounds): fit.polish_fits; None where the engine has no polish
    polish: Callable[..., list[FitResult]] | None = None


def significance(seg_a: np.ndarray, seg_b: np.ndarray, eps2: float) -> tuple[float, float]:
    """(relative improvement of B over A in geometric-mean segment MSE, one-sided p-value of a
    paired t-test on the per-segment log ratios)."""
    lr = np.log((seg_a + eps2) / (seg_b + eps2))
    rel = 1.0 - float(np.exp(-np.mean(lr))) if np.isfinite(lr).all() else -np.inf
    lr = lr[np.isfinite(lr)]
    if len(lr) < 3 or np.allclose(lr, lr[0]):
        return float(rel), (0.0 if len(lr) >= 3 and lr[0] > 0 else 1.0)
    p = stats.ttest_1samp(lr, 0.0, alternative="greater").pvalue
    return float(rel), float(p)


def _no_effects() -> FitResult:
    """The nominal model as a fitted set: where forward selection starts (or resumes from nothing)."""
    return FitResult((), {}, np.nan, 0, [])


class Selector:
    """Forward selection with swaps on held-out segments, then the held-out operating-point test."""

    def __init__(self, engine: Engine, opts, sigma: float, log=print):
        self.engine, self.opts, self.log = engine, opts, log
        data = engine.data
        self.ids = list(range(len(data.recs)))
        self.scales = data.scales(self.ids)
        self.seg_len = opts.segment or auto_segment(self.scales)
        segs = data.segments(self.ids, self.seg_len)
        self.fit_s = spread([s for k, s in enumerate(segs) if k % 2 == 0], opts.max_segments)
        val = spread([s for k, s in enumerate(segs) if k % 2 == 1], opts.max_segments)
        self.val_whole = val
        self.val_s = split_segments(val, opts.val_split)
        if len(self.val_s) < 3:
            raise ValueError(
                f"only {len(self.val_s)} validation segments of {self.seg_len:.2g} s: "
                "give longer or more recordings"
            )
        self.eps2 = max(sigma, 1e-6) ** 2
        # forward selection screens at screen_alpha when the held-out operating-point test (step 2,
        # at alpha) confirms what it names: an effect confined to a few validation segments
        # cannot reach p <= alpha there, however large (a paired t-test's t is about sqrt(k) for k
        # consistently improved segments among many unchanged ones)
        self.axis, self.point_labels = operating_points([r.rec for r in data.recs])
        self.alpha_forward = opts.alpha if self.axis is None else max(opts.alpha, opts.screen_alpha)
        self.long_tol = np.inf if engine.name == "mujoco" else opts.long_tolerance
        self.pf = engine.problem(self.fit_s, opts.burn_in)
        self.pv = engine.problem(self.val_s, opts.burn_in)
        # whole training recordings from their first sample: the long-horizon check of every step
        self.p_long = engine.problem([Segment(i, 0, len(r.rec.t)) for i, r in enumerate(data.recs)], 0.0)
        for p in (self.pf, self.pv, self.p_long):
            p.eps2 = self.eps2
        self.candidates: list[dict] = []
        self._baseline = False
        self.rounds: list[dict] = []
        self.round1: list[FitResult] = []
        self.library: list[str] = []
        self.not_offered: dict[str, str] = {}
        # config of every set forward selection held (a set the held-out-point test falls back to is
        # refitted from it too: a config fitted beside the dropped effect can be biased by it)
        self.accepted: dict[tuple[str, ...], Config] = {}
        self.kept_fit: FitResult | None = None  # the refit of the set step 2 fell back to

    def gm(self, sse: np.ndarray) -> np.ndarray:
        """Geometric-mean validation segment MSE (+ eps2) per config."""
        return np.exp(self.pv.objective(sse))

    def long_mse(self, cfg: Config) -> float:
        return float(np.exp(self.p_long.objective(self.p_long.evaluate([cfg])[0])[0]))

    def _fit(self, problem, cands):
        """Every candidate screened by a short fit; the `finalists` best (penalised fit objective)
        and a refitted baseline (first candidate, `baseline`) refined by a full one, warm-started."""
        o = self.opts
        if len(cands) <= o.finalists + 1 or o.screen_iters >= o.iters:
            return self.engine.fit(problem, cands, self.scales, iters=o.iters, lr=o.lr)
        quick = self.engine.fit(problem, cands, self.scales, iters=o.screen_iters, lr=o.lr, keep=2)
        rank = sorted(
            range(len(cands)), key=lambda k: quick[k].fit_objective + np.log1p(o.penalty * quick[k].n_params)
        )
        final = sorted(set(rank[: o.finalists]) | ({0} if self._baseline else set()))
        full = self.engine.fit(
            problem,
            [(cands[k][0], quick[k].config) for k in final],
            self.scales,
            iters=o.iters,
            lr=o.lr,
            keep=1,
            fresh=False,
        )
        out = list(quick)
        for k, r in zip(final, full, strict=True):
            if r.fit_objective <= quick[k].fit_objective:
                out[k] = r
        return out

    def _score(self, results: list[FitResult], seg_ref: np.ndarray, rnd: int, step: str, added: list[str]):
        sse_v, _ = self.engine.refine(self.pv, [r.config for r in results])
        seg_v, val = self.pv.segment_mse(sse_v), self.gm(sse_v)
        o = self.opts
        entries = []
        for k, r in enumerate(results):
            rel, p = significance(seg_ref, seg_v[k], self.eps2)
            entries.append(
                {
                    "round": rnd,
                    "step": step,
                    "effects": list(r.effects),
                    "added": added[k],
                    "params": cfg_effects(r.config, list(r.effects)),
                    "n_params": r.n_params,
                    "fit_rmse": float(np.sqrt(np.exp(r.fit_objective))),
                    "val_rmse": float(np.sqrt(val[k])),
                    "val_score": float(val[k]) * (1 + o.penalty * r.n_params),
                    "val_improvement": rel,
                    "p_value": p,
                    "significant": bool(rel >= o.rel_min and p <= self.alpha_forward and np.isfinite(val[k])),
                }
            )
        return entries, seg_v, val

    def _pairs(self, current, results, entries, rnd, seg_cur):
        """The pair step of a round in which no single effect passes: the round's `pair_top` best
        singles by validation improvement, every pair of them fitted on top of the current set (warm
        start: both singles' fitted values, plus fresh grid starts) and scored against the current
        model by the same criterion. Returns (results, entries, segment MSEs, validation MSEs) or None."""
        o = self.opts
        ok = [k for k, e in enumerate(entries) if np.isfinite(e["val_improvement"])]
        top = sorted(ok, key=lambda k: -entries[k]["val_improvement"])[: o.pair_top]
        if len(top) < 2:
            return None
        cands, added = [], []
        for i, a in enumerate(top):
            for b in top[i + 1 :]:
                ea, eb = entries[a]["added"], entries[b]["added"]
                warm = copy_config(results[a].config)
                for j, c in results[b].config.items():
                    if eb in c:
                        warm.setdefault(j, {})[eb] = dict(c[eb])
                cands.append((current + (ea, eb), warm))
                added.append(f"{ea} + {eb}")
        t0 = time.time()
        # the fair reference: the current set refitted from each of these singles' fits too (a pair's
        # fit may find a better optimum of the current effects from them; that is no credit to the
        # pair). It only judges the pairs: with none passing, the current model stays as it was.
        if current:
            starts = [(current, restrict(results[k].config, current)) for k in top]
            base = self.engine.fit(self.pf, starts, self.scales, iters=o.iters, lr=o.lr, keep=1, fresh=False)
            sse_b, _ = self.engine.refine(self.pv, [b.config for b in base])
            val_b = self.gm(sse_b)
            kb = int(np.argmin(val_b))
            if val_b[kb] < float(np.exp(np.mean(np.log(seg_cur + self.eps2)))):
                seg_cur = self.pv.segment_mse(sse_b)[kb]
        self._baseline = False
        res = self._fit(self.pf, cands)
        ent, seg_v, val = self._score(res, seg_cur, rnd, "add pair", added)
        e = min(ent, key=lambda e: e["val_score"])
        self.log(
            f"round {rnd}: no single effect passes; best pair +{e['added']} val rmse {e['val_rmse']:.4g} "
            f"(improvement {100 * e['val_improvement']:.1f} %, p {e['p_value']:.2g}) "
            f"[{time.time() - t0:.1f} s]"
        )
        return res, ent, seg_v, val

    def forward(
        self, start: FitResult | None = None, banned: tuple[str, ...] = ()
    ) -> tuple[tuple[str, ...], Config, float, float]:
        """Step 1; returns (effects, config, nominal validation MSE, final validation MSE). `start`:
        resume from this fitted set (after step 2 dropped an effect) with the `banned` effects left
        out of the library; rounds are numbered on from the earlier pass."""
        o, log = self.opts, self.log
        if start is None:
            library = [e for e in EFFECT_NAMES if e in o.effects] if o.effects else list(EFFECT_NAMES)
            # identifiability: servo_damping only with servo-off training samples (effects.offered)
            library, self.not_offered = offered(library, [r.rec for r in self.engine.data.recs])
            for e, why in self.not_offered.items():
                log(f"{e} is not a candidate: {why}")
            self.library = library
            self.long_nominal = self.long_mse({})
            start = _no_effects()
        # the start set's validation (the nominal model's on the first pass: kept for every pass)
        current, cur_cfg, n_cur = tuple(start.effects), start.config, start.n_params
        sse_s, _ = self.engine.refine(self.pv, [cur_cfg])
        seg_cur, cur_val = self.pv.segment_mse(sse_s)[0], float(self.gm(sse_s)[0])
        if not current:
            self.val_nominal = cur_val
        val_nominal = self.val_nominal
        cur_long = self.long_mse(cur_cfg) if current else self.long_nominal
        cur_score = cur_val * (1 + o.penalty * n_cur)
        library = [e for e in self.library if e not in banned]
        sigma = np.sqrt(self.eps2)
        rnd0 = max((r["round"] for r in self.rounds), default=0)
        for rnd in range(rnd0 + 1, rnd0 + o.max_effects + 1):
            if current and np.sqrt(cur_val) <= o.stop_ratio * sigma:
                log(f"round {rnd}: validation RMSE {np.sqrt(cur_val):.3g} is at the noise floor: stop")
                break
            cands = [(current + (e,), cur_cfg) for e in library if e not in current]
            if not cands or len(current) >= o.max_effects:
                break
            if current:  # the current set, refitted as long as the additions: the fair baseline
                cands = [(current, cur_cfg)] + cands
            t0 = time.time()
            self._baseline = bool(current)
            results = self._fit(self.pf, cands)
            if current:
                base, results, cands = results[0], results[1:], cands[1:]
                sse_b, _ = self.engine.refine(self.pv, [base.config])
                val_b = float(self.gm(sse_b)[0])
                if val_b < cur_val:
                    cur_cfg, seg_cur, cur_val = base.config, self.pv.segment_mse(sse_b)[0], val_b
                    cur_score = val_b * (1 + o.penalty * base.n_params)
            entries, seg_v, val = self._score(results, seg_cur, rnd, "add", [c[0][-1] for c in cands])
            self.candidates += entries
            if rnd == 1:
                self.round1 = results
            sig = [k for k, e in enumerate(entries) if e["significant"]]
            best_any = min(range(len(entries)), key=lambda k: entries[k]["val_score"])
            if not sig and o.pair_top >= 2 and len(current) + 2 <= o.max_effects:
                # interacting effects: no single one may pass although two together do
                pairs = self._pairs(current, results, entries, rnd, seg_cur)
                if pairs is not None:
                    res_p, ent_p, seg_p, val_p = pairs
                    self.candidates += ent_p
                    n0 = len(entries)
                    results, entries = list(results) + res_p, entries + ent_p
                    seg_v, val = np.concatenate([seg_v, seg_p]), np.concatenate([val, val_p])
                    sig = [n0 + k for k, e in enumerate(ent_p) if e["significant"]]
            if not sig:
                e = entries[best_any]
                log(
                    f"round {rnd}: best +{e['added']} val rmse {e['val_rmse']:.4g} (improvement "
                    f"{100 * e['val_improvement']:.1f} %, p {e['p_value']:.2g}): not significant, stop "
                    f"[{time.time() - t0:.1f} s]"
                )
                self.rounds.append({"round": rnd, "best": e["added"], "accepted": False})
                break
            # the best significant candidate that also keeps whole-recording replays of the training
            # data: short segments with fitted initial states can favour models that drift over long runs
            kb = None
            for k in sorted(sig, key=lambda k: entries[k]["val_score"]):
                entries[k]["train_long_rmse"] = float(np.sqrt(self.long_mse(results[k].config)))
                if entries[k]["train_long_rmse"] ** 2 <= cur_long * (1 + self.long_tol):
                    kb = k
                    break
            if kb is None:
                log(f"round {rnd}: significant candidates all worsen whole-recording replays: stop")
                self.rounds.append({"round": rnd, "best": entries[best_any]["added"], "accepted": False})
                break
            e = entries[kb]
            log(
                f"round {rnd}: +{e['added']} val rmse {e['val_rmse']:.4g} (improvement "
                f"{100 * e['val_improvement']:.1f} %, p {e['p_value']:.2g}) accepted "
                f"[{time.time() - t0:.1f} s]"
            )
            self.rounds.append({"round": rnd, "best": e["added"], "accepted": True})
            current, cur_cfg, seg_cur = results[kb].effects, results[kb].config, seg_v[kb]
            self.accepted[tuple(sorted(current))] = cur_cfg
            cur_val, cur_score, cur_long = float(val[kb]), e["val_score"], e["train_long_rmse"] ** 2
            for _ in range(2 if len(current) >= 2 else 0):
                # swap / drop step: an earlier choice may only have stood in for an effect found later
                swaps, added = [], []
                for old in current:
                    rest = {j: {k: v for k, v in c.items() if k != old} for j, c in cur_cfg.items()}
                    swaps.append((tuple(x for x in current if x != old), rest))
                    added.append(f"drop {old}")
                    for f in library:
                        if f not in current:
                            swaps.append((tuple(f if x == old else x for x in current), rest))
                            added.append(f"{f} for {old}")
                self._baseline = False
                res_s = self._fit(self.pf, swaps)
                ent_s, seg_s, val_sw = self._score(res_s, seg_cur, rnd, "swap", added)
                self.candidates += ent_s
                ks = min(range(len(ent_s)), key=lambda k: ent_s[k]["val_score"])
                if ent_s[ks]["val_score"] >= cur_score:
                    break
                ent_s[ks]["train_long_rmse"] = float(np.sqrt(self.long_mse(res_s[ks].config)))
                if ent_s[ks]["train_long_rmse"] ** 2 > cur_long * (1 + self.long_tol):
                    break
                log(f"round {rnd}: {ent_s[ks]['added']} (val rmse {ent_s[ks]['val_rmse']:.4g})")
                self.rounds.append({"round": rnd, "swap": ent_s[ks]["added"]})
                current, cur_cfg, seg_cur = res_s[ks].effects, res_s[ks].config, seg_s[ks]
                self.accepted[tuple(sorted(current))] = cur_cfg
                cur_val, cur_score = float(val_sw[ks]), ent_s[ks]["val_score"]
                cur_long = ent_s[ks]["train_long_rmse"] ** 2
                if len(current) < 2:
                    break
        self.cur_long = cur_long
        return current, cur_cfg, val_nominal, cur_val

    def heldout_points(self, current: tuple[str, ...], cfg: Config) -> tuple[tuple[str, ...], Config, dict]:
        """Step 2 (module docstring); returns the surviving effects, their config (refitted on all fit
        segments if an effect was dropped) and the report of the test."""
        o, data = self.opts, self.engine.data
        axis, labels = self.axis, self.point_labels
        report = {"axis": axis, "points": sorted(set(labels)), "tests": []}
        if axis is None or not current:
            report["skipped"] = "one operating point" if axis is None else "nothing to test"
            return current, cfg, report
        points = sorted(set(labels))
        folds = []
        for g in points:
            tr = [i for i in self.ids if labels[i] != g]
            te = [i for i in self.ids if labels[i] == g]
            pf = self.engine.problem(spread(data.segments(tr, self.seg_len), o.max_segments), o.burn_in)
            held = split_segments(spread(data.segments(te, self.seg_len), o.max_segments), o.val_split)
            pv = self.engine.problem(held, o.burn_in)
            pf.eps2 = pv.eps2 = self.eps2
            folds.append((g, pf, pv))
        cache: dict[tuple[str, ...], np.ndarray] = {}

        def heldout_mse(effects: tuple[str, ...]) -> np.ndarray:
            """Pooled per-segment MSE of `effects` on every point, fitted on the others."""
            key = tuple(sorted(effects))
            if key not in cache:
                out = []
                for _, pf, pv in folds:
                    if effects:
                        r = self.engine.fit(
                            pf,
                            [(effects, restrict(cfg, effects))],
                            self.scales,
                            iters=o.iters,
                            lr=o.lr,
                            keep=1,
                            fresh=False,
                        )
                        c = r[0].config
                    else:
                        c = {}
                    sse, _ = self.engine.refine(pv, [c])
                    out.append(pv.segment_mse(sse)[0])
                cache[key] = np.concatenate(out)
            return cache[key]

        kept = tuple(current)
        while kept:
            full = heldout_mse(kept)
            tests = []
            for e in kept:
                rest = tuple(x for x in kept if x != e)
                rel, p = significance(heldout_mse(rest), full, self.eps2)
                tests.append(
                    {
                        "effect": e,
                        "without": list(rest),
                        "improvement": rel,
                        "p_value": p,
                        "passes": bool(rel >= o.rel_min and p <= o.alpha),
                    }
                )
            report["tests"].append(
                {"set": list(kept), "rmse": float(np.sqrt(np.mean(full))), "effects": tests}
            )
            failing = [t for t in tests if not t["passes"]]
            if not failing:
                break
            worst = min(failing, key=lambda t: (t["improvement"], -t["p_value"]))
            self.log(
                f"held-out {axis}s: {worst['effect']} does not pay off on unseen points "
                f"(improvement {100 * worst['improvement']:.1f} %, p {worst['p_value']:.2g}): dropped"
            )
            kept = tuple(x for x in kept if x != worst["effect"])
        report["kept"] = list(kept)
        if kept != tuple(current) and kept:
            starts = [(kept, restrict(cfg, kept))]
            held = self.accepted.get(tuple(sorted(kept)))
            if held is not None:
                starts.append((kept, copy_config(held)))
            r = self.engine.fit(self.pf, starts, self.scales, iters=o.iters, lr=o.lr, keep=1, fresh=False)
            self.kept_fit = min(r, key=lambda x: x.fit_objective)
            cfg = self.kept_fit.config
            self.cur_long = self.long_mse(cfg)
        elif not kept:
            cfg = {}
            self.kept_fit = None
            self.cur_long = self.long_nominal
        return kept, cfg, report

    def run(self) -> dict:
        o = self.opts
        named, cur_cfg, val_nominal, _ = self.forward()
        tried = list(named)
        current, cur_cfg, points = self.heldout_points(named, cur_cfg)
        banned: tuple[str, ...] = ()
        points["resumed"] = []
        while o.resume:
            # an effect step 2 dropped may have been chosen over one that holds on unseen points
            # (a round picks one of its passing candidates): select on from what stays, without it
            dropped = tuple(e for e in named if e not in current)
            if not dropped:
                break
            banned += dropped
            self.log(f"forward selection resumes from {list(current) or 'nothing'} without {list(banned)}")
            start = self.kept_fit if current else _no_effects()
            named, cfg_new, _, _ = self.forward(start, banned)
            points["resumed"].append({"from": list(current), "without": list(banned), "named": list(named)})
            if set(named) == set(current):
                cur_cfg = cfg_new  # nothing more passes: what stayed, as forward selection refitted it
                break
            tried += [e for e in named if e not in tried]
            current, cur_cfg, more = self.heldout_points(named, cfg_new)
            points["tests"] += more.get("tests", [])
            points["kept"] = more.get("kept", list(current))
        val_final = float(self.gm(self.engine.refine(self.pv, [cur_cfg])[0])[0]) if current else val_nominal
        refit = self.final_refit(current, cur_cfg) if current and o.final_refit else None
        if refit is not None and refit["kept"]:
            cur_cfg, self.cur_long = refit["config"], refit["long_after"]
        # of the error above eps2: measured of the whole score, a perfect model would explain at most
        # 1 - eps2 / val_nominal, 50 % of a gap at twice the noise floor (docs/sim2real/README.md, 3.)
        excess = val_nominal - self.eps2
        explained = 1.0 - (val_final - self.eps2) / excess if excess > 0 else 0.0
        explains_well = bool(current) and explained >= o.explain_min
        polished = None
        if explains_well and o.polish_rounds and self.engine.polish is not None:
            polished = self.polish(current, cur_cfg)
            if polished["kept"]:
                cur_cfg, self.cur_long = polished["config"], polished["long_after"]
        return {
            "named": list(current) if explains_well else [],
            "config": copy_config(cur_cfg) if explains_well else {},
            "tried": tried,
            "val_nominal": val_nominal,
            "val_final": val_final,
            "explained": explained,
            "explains_well": explains_well,
            "operating_points": points,
            "final_refit": None if refit is None else {k: v for k, v in refit.items() if k != "config"},
            "polish": None if polished is None else {k: v for k, v in polished.items() if k != "config"},
        }

    def polish(self, effects: tuple[str, ...], cfg: Config) -> dict:
        """The named model's parameters polished on the fit segments (engine.polish: offsets and
        parameters in turn, Options.polish_rounds), after every decision: the names stay what
        selection chose, the reported parameters get a better optimum of the same objective. Kept if
        the fit objective (segment offsets refitted, engine.refine) is lower and the whole-recording
        replays of the training data are no worse (the check every selection step passes)."""
        o = self.opts
        before = float(self.pf.objective(self.engine.refine(self.pf, [cfg])[0])[0])
        start = FitResult(effects, copy_config(cfg), np.inf, 0)
        cfg_p = self.engine.polish(self.pf, [start], self.scales, o.polish_rounds)[0].config
        after = float(self.pf.objective(self.engine.refine(self.pf, [cfg_p])[0])[0])
        long_b, long_a = self.long_mse(cfg), self.long_mse(cfg_p)
        kept = bool(after < before and np.isfinite(long_a) and long_a <= long_b * (1 + self.long_tol))
        self.log(
            f"polish of {list(effects)} ({o.polish_rounds} rounds): fit objective {before:.4f} -> "
            f"{after:.4f}, whole-recording MSE {long_b:.3g} -> {long_a:.3g} "
            f"({'kept' if kept else 'not kept'})"
        )
        return {
            "config": cfg_p,
            "kept": kept,
            "fit_before": before,
            "fit_after": after,
            "long_before": long_b,
            "long_after": long_a,
        }

    def final_refit(self, effects: tuple[str, ...], cfg: Config) -> dict:
        """The named set refitted on the fit and the (whole) validation segments together, from
        `cfg`; kept only if its whole-recording replays of the training data are no worse than
        `cfg`'s (the check every selection step passes). The decision stays the held-out one: the
        validation score reported (val_final) is the selected fit's."""
        o = self.opts
        problem = self.engine.problem(self.fit_s + self.val_whole, o.burn_in)
        problem.eps2 = self.eps2
        r = self.engine.fit(
            problem, [(effects, copy_config(cfg))], self.scales, iters=o.iters, lr=o.lr, keep=1, fresh=False
        )[0]
        before, after = self.long_mse(cfg), self.long_mse(r.config)
        kept = bool(np.isfinite(after) and (after <= before or self.long_tol == np.inf))
        self.log(
            f"final refit of {list(effects)} on every training segment: whole-recording MSE "
            f"{before:.3g} -> {after:.3g} ({'kept' if kept else 'not kept'})"
        )
        return {"config": r.config, "kept": kept, "long_before": before, "long_after": after}
