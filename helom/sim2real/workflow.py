"""The sim-to-real gap workflow: replay, find, name, add, show (issue 4, part 2).

- replay: plain MuJoCo, nominal model, recorded commands, from the first measured state;
- find: residual per joint and signal, by regime (regimes.py) and worst time windows;
- name: fit every library effect (fit.py) on training segments (whole-robot logs with tau: each
  joint under the measured load of the rest of the robot, load.py), score each on validation segments
  (alternate segments of the training data), greedy forward selection with a complexity penalty
  and a significance test (relative improvement >= rel_min and a one-sided paired t-test on
  per-segment log error ratios, p <= alpha); nothing is named on data the nominal model explains;
- add: updated MJCF per nominal model + actuator-parameter JSON (model_writer.py);
- show: MuJoCo replay of held-out data (other recordings, or each recording's last
  `holdout_frac`) with nominal and updated models, scored two ways: one replay of each held-out part
  from its first measured state, and `window`-second windows (multiple shooting), each replayed from
  the measured state at its start, pooled, with a paired test of nominal vs updated over the windows.
  A walking robot's replay drifts from the log within a second or two whatever its actuator model
  (contact dynamics amplify any difference), so for whole-robot logs the windowed score is the
  headline and the whole-recording replay a secondary number; bench logs keep the whole-recording
  headline (their replay does not drift away).
If the named effects explain less than half of the validation gap, no effect is named and the
learned actuator model (actuator_net.py) is trained and scored instead.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from scipy import stats

from helom.sim2real import actuator_net as an
from helom.sim2real.effects import EFFECT_NAMES, LIBRARY
from helom.sim2real.fit import Config, Dataset, FitResult, Problem, Segment, fit
from helom.sim2real.model_writer import updated_model, write_actuator_params, write_updated_model
from helom.sim2real.nominal import extract, velocity_estimate
from helom.sim2real.recording import Recording, load_recordings
from helom.sim2real.regimes import regime_masks, regime_table, worst_windows
from helom.sim2real.replay import replay_signals


@dataclass
class Options:
    holdout_frac: float = 0.3
    segment: float | None = None  # s, fitting segment length; None: 2 natural periods, 0.5-2 s
    burn_in: float = 0.05  # s at the start of each segment left out of the loss
    iters: int = 150
    lr: float = 0.2
    max_effects: int = 3
    long_tolerance: float = 0.1  # a step may worsen whole-recording replays of the training data this much
    stop_ratio: float = 1.6  # stop adding effects once validation RMSE is this close to the noise floor
    rel_min: float = 0.10
    alpha: float = 0.01
    penalty: float = 0.05  # relative score penalty per fitted parameter (parsimony among equals)
    explain_min: float = 0.5
    net_history: int = 3
    net_steps: int = 1500
    actuator_net: bool = False  # also train and score the actuator network when effects explain the gap
    plots: bool = True
    window: float = 0.5  # s, windowed held-out score: each window replayed from its measured start


MIN_WINDOW_SAMPLES = 5
"""A window must span at least this many samples: its first sample is the measured start state
(error 0 by construction), so a shorter window mostly scores its own initial condition."""


class OptionError(ValueError):
    """A bad option value: the message names the option (and its command-line flag)."""

    def __init__(self, name: str, value, problem: str):
        flag = "--" + name.replace("_", "-")
        super().__init__(f"option {name} ({flag}) = {value!r}: {problem}")


def check_options(opts: Options) -> None:
    """Option values that need no data, checked before anything is read or written."""
    w = opts.window
    if isinstance(w, bool) or not isinstance(w, int | float) or not np.isfinite(w) or w <= 0:
        raise OptionError("window", w, "expected a positive number of seconds")


@dataclass
class HeldOut:
    rec: Recording
    i0: int
    i1: int


def _check_window(held: list[HeldOut], window: float) -> None:
    """The window must hold MIN_WINDOW_SAMPLES samples of every held-out part it cuts (a part
    shorter than one window is one window, whatever its length)."""
    for h in held:
        t = h.rec.t[h.i0 : h.i1]
        if len(t) < 2 or t[-1] - t[0] < window:
            continue
        dt = float(np.median(np.diff(t)))
        if window < MIN_WINDOW_SAMPLES * dt * (1 - 1e-6):
            raise OptionError(
                "window",
                window,
                f"shorter than {MIN_WINDOW_SAMPLES} samples of {h.rec.name} (sample period {dt:.3g} s): "
                f"give at least {MIN_WINDOW_SAMPLES * dt:.3g} s",
            )


def windows(h: HeldOut, window: float) -> list[HeldOut]:
    """Consecutive windows of `window` s tiling the held-out part h. A last window shorter than half a
    window or than MIN_WINDOW_SAMPLES samples (a recording cut at a fall, or one not a multiple of
    the window) is merged into the one before; a part shorter than one window is a single window."""
    t = h.rec.t[h.i0 : h.i1]
    n_edges = int(np.floor((t[-1] - t[0]) / window + 1e-9)) + 1
    # the small margin keeps a sample that lies on an edge up to rounding in the window it starts
    starts = np.unique(np.searchsorted(t, t[0] + window * np.arange(n_edges) - 1e-6 * window))
    bounds = [h.i0 + int(a) for a in starts if a < len(t)] + [h.i1]
    out: list[HeldOut] = []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        short = b - a < MIN_WINDOW_SAMPLES or (b == h.i1 and h.rec.t[b - 1] - h.rec.t[a] < 0.5 * window)
        if out and short:
            out[-1] = HeldOut(h.rec, out[-1].i0, b)
        else:
            out.append(HeldOut(h.rec, a, b))
    return out


def noise_floor(recs: list[Recording]) -> float:
    """Sensor noise + quantisation RMS estimated from 4th differences of the measured position."""
    vals = []
    for r in recs:
        d4 = np.diff(r.q, n=4, axis=0)
        vals.append(np.mean(d4**2) / 70.0)
    return float(np.sqrt(np.mean(vals)))


def _split(recs: list[Recording], test: list[Recording] | None, frac: float):
    if test:
        return recs, [HeldOut(r, 0, len(r.t)) for r in test]
    train, held = [], []
    for r in recs:
        cut = r.t[0] + (1 - frac) * (r.t[-1] - r.t[0])
        i = int(np.searchsorted(r.t, cut))
        train.append(r.slice(0, i))
        held.append(HeldOut(r, i, len(r.t)))
    return train, held


def _auto_segment(scales) -> float:
    """Two natural periods of the nominal servo + link (2 pi sqrt(I / kp)), within 0.5-2 s: long
    enough that a segment tests the dynamics rather than its initial state."""
    periods = [2 * np.pi * np.sqrt(s.inertia / max(s.kp, 1e-12)) for s in scales]
    return float(np.clip(2 * np.median(periods), 0.5, 2.0))


def _segments_split(data: Dataset, seg: float) -> tuple[list, list]:
    segs = data.segments(list(range(len(data.recs))), seg)
    fit_s = [s for k, s in enumerate(segs) if k % 2 == 0]
    val_s = [s for k, s in enumerate(segs) if k % 2 == 1]
    return fit_s, val_s


def _per_segment(problem: Problem, sse: np.ndarray) -> np.ndarray:
    return sse / problem.weight_sum[None, :]


def _significance(seg_a: np.ndarray, seg_b: np.ndarray, eps2: float) -> tuple[float, float]:
    """(relative improvement of B over A in geometric-mean segment MSE, one-sided p-value of a
    paired t-test on the per-segment log ratios) on validation segments."""
    lr = np.log((seg_a + eps2) / (seg_b + eps2))
    rel = 1.0 - float(np.exp(-np.mean(lr))) if np.isfinite(lr).all() else -np.inf
    lr = lr[np.isfinite(lr)]
    if len(lr) < 3 or np.allclose(lr, lr[0]):
        return float(rel), (0.0 if len(lr) >= 3 and lr[0] > 0 else 1.0)
    p = stats.ttest_1samp(lr, 0.0, alternative="greater").pvalue
    return float(rel), float(p)


def _cfg_effects(cfg: Config, order: list[str]) -> list[dict]:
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


def _pooled_rmse(res: list[np.ndarray]) -> float:
    a = np.concatenate([r.ravel() for r in res])
    return float(np.sqrt(np.mean(a**2)))


class _Models:
    """Nominal and updated MuJoCo models per nominal MJCF (recordings may use several)."""

    def __init__(self, joint_names: list[str]):
        self.joint_names = joint_names
        self.nominal: dict[Path, mujoco.MjModel] = {}

    def get(self, path: Path, cfg: Config | None) -> mujoco.MjModel:
        if not cfg or not any(cfg.values()):
            if path not in self.nominal:
                self.nominal[path] = mujoco.MjModel.from_xml_path(str(path))
            return self.nominal[path]
        return updated_model(path, self.joint_names, cfg)


def _replay_one(m: mujoco.MjModel, h: HeldOut, torque_nets=None) -> dict:
    tm = None
    if torque_nets is not None:
        net, hdt = torque_nets
        v = velocity_estimate(h.rec.t, h.rec.q, h.rec.qd)
        tm = an.NetTorqueModel(net, hdt, m.opt.timestep, h.rec.q[h.i0], v[h.i0], h.rec.q_cmd[h.i0])
    return replay_signals(m, h.rec, h.i0, h.i1, torque_model=tm)


def _replay_all(models: _Models, held: list[HeldOut], cfg: Config | None, torque_nets=None) -> list[dict]:
    return [_replay_one(models.get(h.rec.model_path, cfg), h, torque_nets) for h in held]


def _replay_windows(
    models: _Models, wins: list[list[HeldOut]], cfg: Config | None, torque_nets=None
) -> list[np.ndarray]:
    """Residuals (simulated - measured q) of every window, each replayed from its own first sample's
    measured state (whole robot: base and other joints too, as replay_signals starts any replay);
    the model is built once per held-out part."""
    out = []
    for ws in wins:
        m = models.get(ws[0].rec.model_path, cfg)
        out += [_replay_one(m, w, torque_nets)["q"] - w.rec.q[w.i0 : w.i1] for w in ws]
    return out


def _window_mse(res: list[np.ndarray]) -> np.ndarray:
    return np.array([float(np.mean(r**2)) for r in res])


def windowed_score(
    wins: list[list[HeldOut]],
    res_nominal: list[np.ndarray],
    res_updated: list[np.ndarray],
    eps2: float,
    alpha: float,
) -> dict:
    """Pooled RMSE over all windows, nominal and updated, and the paired test over windows (as for
    the validation segments: geometric-mean window MSE improvement, one-sided p)."""
    mse_n, mse_u = _window_mse(res_nominal), _window_mse(res_updated)
    rel, p = _significance(mse_n, mse_u, eps2)
    flat = [w for ws in wins for w in ws]
    return {
        "windows": len(flat),
        "gap_before": _pooled_rmse(res_nominal),
        "gap_after": _pooled_rmse(res_updated),
        "improvement": rel,
        "p_value": p,
        "significant": bool(rel > 0 and p <= alpha),
        "per_window": [
            {
                "recording": w.rec.name,
                "samples": [w.i0, w.i1],
                "t": [float(w.rec.t[w.i0]), float(w.rec.t[w.i1 - 1])],
                "nominal_rmse": float(np.sqrt(a)),
                "updated_rmse": float(np.sqrt(b)),
            }
            for w, a, b in zip(flat, mse_n, mse_u, strict=True)
        ],
    }


def _headline(held: list[HeldOut], gap_before: float, gap_after: float, win: dict, window: float) -> dict:
    """The held-out gap the report leads with: windowed where any held-out part is a whole-robot log
    (its one-start replay drifts whatever the model), else the whole-recording replay."""
    if any(h.rec.whole_robot for h in held):
        return {
            "score": "windowed",
            "gap_before": win["gap_before"],
            "gap_after": win["gap_after"],
            "why": f"whole-robot logs: {window:g} s windows, each replayed from its measured state",
        }
    return {
        "score": "whole_recording",
        "gap_before": gap_before,
        "gap_after": gap_after,
        "why": "bench logs: each held-out part replayed from its first measured state",
    }


def run_workflow(
    paths: list[str | Path],
    out_dir: str | Path,
    test_paths: list[str | Path] | None = None,
    opts: Options | None = None,
    log=print,
) -> dict:
    """Run the workflow; writes DIR/report.json, report.md, plots, models/ and actuator_params.json."""
    opts = opts or Options()
    check_options(opts)
    t_start = time.time()
    recs = load_recordings(list(paths) + list(test_paths or []))  # all validated before any output
    test_recs = recs[len(paths) :] if test_paths else None
    recs = recs[: len(paths)]
    out_dir = Path(out_dir)
    joint_names = recs[0].joint_names
    train, held = _split(recs, test_recs, opts.holdout_frac)
    _check_window(held, opts.window)
    wins = [windows(h, opts.window) for h in held]
    models = _Models(joint_names)
    sigma = noise_floor(recs + (test_recs or []))

    # -- replay + find ------------------------------------------------------------------------
    nominal_train = _replay_all(models, [HeldOut(r, 0, len(r.t)) for r in train], None)
    nominal_held = _replay_all(models, held, None)
    find = _find(train, nominal_train, models)

    # -- name -----------------------------------------------------------------------------------
    data = Dataset(train)
    for note in data.notes:
        log(note)
    scales = data.scales(list(range(len(train))))
    seg_len = opts.segment or _auto_segment(scales)
    fit_s, val_s = _segments_split(data, seg_len)
    if len(val_s) < 3:
        raise ValueError(
            f"only {len(val_s)} validation segments of {seg_len:.2g} s: give longer or more recordings"
        )
    # whole training recordings from their first sample: the long-horizon check of every step
    p_long = Problem(data, [Segment(i, 0, len(r.rec.t)) for i, r in enumerate(data.recs)], 0.0)
    p_long.eps2 = max(sigma, 1e-6) ** 2
    long_mse = lambda cfg: float(np.exp(p_long.objective(p_long.evaluate([cfg])[0])[0]))  # noqa: E731
    pf, pv = Problem(data, fit_s, opts.burn_in), Problem(data, val_s, opts.burn_in)
    pf.eps2 = pv.eps2 = eps2 = max(sigma, 1e-6) ** 2
    gm = lambda sse: np.exp(pv.objective(sse))  # noqa: E731  geometric-mean segment MSE (+ eps2)
    sse0, _ = pv.refine([{}])
    seg_cur = _per_segment(pv, sse0)[0]
    val_nominal = float(gm(sse0)[0])
    current: tuple[str, ...] = ()
    cur_cfg: Config = {}
    candidates_report: list[dict] = []
    rounds: list[dict] = []
    round1: list[tuple[FitResult, float]] = []

    def score(results: list[FitResult], seg_ref: np.ndarray, rnd: int, step: str, added: list[str]):
        sse_v, _ = pv.refine([r.config for r in results])
        seg_v, val = _per_segment(pv, sse_v), gm(sse_v)
        entries = []
        for k, r in enumerate(results):
            rel, p = _significance(seg_ref, seg_v[k], eps2)
            entries.append(
                {
                    "round": rnd,
                    "step": step,
                    "effects": list(r.effects),
                    "added": added[k],
                    "params": _cfg_effects(r.config, list(r.effects)),
                    "n_params": r.n_params,
                    "fit_rmse": float(np.sqrt(np.exp(r.fit_objective))),
                    "val_rmse": float(np.sqrt(val[k])),
                    "val_score": float(val[k]) * (1 + opts.penalty * r.n_params),
                    "val_improvement": rel,
                    "p_value": p,
                    "significant": bool(rel >= opts.rel_min and p <= opts.alpha and np.isfinite(val[k])),
                }
            )
        return entries, seg_v, val

    cur_val, cur_score = val_nominal, val_nominal
    cur_long = long_mse({})
    for rnd in range(1, opts.max_effects + 1):
        if current and np.sqrt(cur_val) <= opts.stop_ratio * sigma:
            log(f"round {rnd}: validation RMSE {np.sqrt(cur_val):.3g} is at the noise floor: stop")
            break
        cands = [(current + (e,), cur_cfg) for e in EFFECT_NAMES if e not in current]
        if current:  # the current set, refitted as long as the additions: the fair baseline
            cands = [(current, cur_cfg)] + cands
        t0 = time.time()
        results = fit(pf, cands, scales, iters=opts.iters, lr=opts.lr)
        if current:
            base, results, cands = results[0], results[1:], cands[1:]
            sse_b, _ = pv.refine([base.config])
            val_b = float(gm(sse_b)[0])
            if val_b < cur_val:
                cur_cfg, seg_cur, cur_val = base.config, _per_segment(pv, sse_b)[0], val_b
                cur_score = val_b * (1 + opts.penalty * base.n_params)
        entries, seg_v, val = score(results, seg_cur, rnd, "add", [c[0][-1] for c in cands])
        candidates_report += entries
        if rnd == 1:
            round1 = [(r, float(v)) for r, v in zip(results, val, strict=True)]
        sig = [k for k, e in enumerate(entries) if e["significant"]]
        best_any = min(range(len(entries)), key=lambda k: entries[k]["val_score"])
        if not sig:
            e = entries[best_any]
            log(
                f"round {rnd}: best +{e['added']} val rmse {e['val_rmse']:.4g} (improvement "
                f"{100 * e['val_improvement']:.1f} %, p {e['p_value']:.2g}): not significant, stop "
                f"[{time.time() - t0:.1f} s]"
            )
            rounds.append({"round": rnd, "best": e["added"], "accepted": False})
            break
        # the best significant candidate that also improves whole-recording replays of the training
        # data: short segments with fitted initial states can favour models that drift over long runs
        kb = None
        for k in sorted(sig, key=lambda k: entries[k]["val_score"]):
            entries[k]["train_long_rmse"] = float(np.sqrt(long_mse(results[k].config)))
            if entries[k]["train_long_rmse"] ** 2 < cur_long * (1 + opts.long_tolerance):
                kb = k
                break
        if kb is None:
            log(f"round {rnd}: significant candidates all worsen whole-recording replays: stop")
            rounds.append({"round": rnd, "best": entries[best_any]["added"], "accepted": False})
            break
        e = entries[kb]
        log(
            f"round {rnd}: +{e['added']} val rmse {e['val_rmse']:.4g} (improvement "
            f"{100 * e['val_improvement']:.1f} %, p {e['p_value']:.2g}) accepted [{time.time() - t0:.1f} s]"
        )
        rounds.append({"round": rnd, "best": e["added"], "accepted": True})
        current, cur_cfg, seg_cur = results[kb].effects, results[kb].config, seg_v[kb]
        cur_val, cur_score, cur_long = float(val[kb]), e["val_score"], e["train_long_rmse"] ** 2
        for _ in range(2 if len(current) >= 2 else 0):
            # swap / drop step: an earlier choice may only have stood in for an effect found later
            swaps, added = [], []
            for old in current:
                rest = {j: {k: v for k, v in c.items() if k != old} for j, c in cur_cfg.items()}
                swaps.append((tuple(x for x in current if x != old), rest))
                added.append(f"drop {old}")
                for f in EFFECT_NAMES:
                    if f not in current:
                        swaps.append((tuple(f if x == old else x for x in current), rest))
                        added.append(f"{f} for {old}")
            res_s = fit(pf, swaps, scales, iters=opts.iters, lr=opts.lr)
            ent_s, seg_s, val_sw = score(res_s, seg_cur, rnd, "swap", added)
            candidates_report += ent_s
            ks = min(range(len(ent_s)), key=lambda k: ent_s[k]["val_score"])
            if ent_s[ks]["val_score"] >= cur_score:
                break
            ent_s[ks]["train_long_rmse"] = float(np.sqrt(long_mse(res_s[ks].config)))
            if ent_s[ks]["train_long_rmse"] ** 2 > cur_long * (1 + opts.long_tolerance):
                break
            log(f"round {rnd}: {ent_s[ks]['added']} (val rmse {ent_s[ks]['val_rmse']:.4g})")
            rounds.append({"round": rnd, "swap": ent_s[ks]["added"]})
            current, cur_cfg, seg_cur = res_s[ks].effects, res_s[ks].config, seg_s[ks]
            cur_val, cur_score = float(val_sw[ks]), ent_s[ks]["val_score"]
            cur_long = ent_s[ks]["train_long_rmse"] ** 2
            if len(current) < 2:
                break
    val_final = float(gm(pv.refine([cur_cfg])[0])[0]) if current else val_nominal
    explained = 1.0 - val_final / val_nominal if val_nominal > 0 else 0.0
    gap_significant = np.sqrt(val_nominal) > 3 * sigma
    explains_well = bool(current) and explained >= opts.explain_min
    named = list(current) if explains_well else []
    final_cfg = cur_cfg if explains_well else {}

    # -- add --------------------------------------------------------------------------------------
    out_dir.mkdir(parents=True, exist_ok=True)
    written, notes = {}, list(data.notes)
    if named:
        for p in sorted({r.model_path for r in recs + (test_recs or [])}):
            path, nts = write_updated_model(
                p, joint_names, final_cfg, out_dir / "models" / f"{p.stem}_updated.xml"
            )
            written[p] = path
            notes += nts
    write_actuator_params(out_dir / "actuator_params.json", joint_names, final_cfg, written)

    # -- show -------------------------------------------------------------------------------------
    meas = [h.rec.q[h.i0 : h.i1] for h in held]
    updated_held = _replay_all(models, held, final_cfg) if named else nominal_held
    gap_before = _pooled_rmse([s["q"] - m for s, m in zip(nominal_held, meas, strict=True)])
    gap_after = _pooled_rmse([s["q"] - m for s, m in zip(updated_held, meas, strict=True)])
    win_nominal = _replay_windows(models, wins, None)
    win_updated = _replay_windows(models, wins, final_cfg) if named else win_nominal
    windowed = dict(window=opts.window, **windowed_score(wins, win_nominal, win_updated, eps2, opts.alpha))
    headline = _headline(held, gap_before, gap_after, windowed, opts.window)
    for entry, (r, _) in zip(candidates_report[: len(round1)], round1, strict=True):
        sims = _replay_all(models, held, r.config)
        entry["heldout_rmse"] = _pooled_rmse([s["q"] - m for s, m in zip(sims, meas, strict=True)])
        entry["heldout_rmse_windowed"] = _pooled_rmse(_replay_windows(models, wins, r.config))
    held_regimes = _regimes_heldout(held, nominal_held, updated_held, models)

    fallback = net_eval = None
    if gap_significant and not explains_well:
        log("no library effect explains the gap well: training the actuator network instead")
    if opts.actuator_net or (gap_significant and not explains_well):
        net_eval = _actuator_net_eval(train, held, wins, models, meas, opts, out_dir)
        if gap_significant and not explains_well:
            fallback = net_eval

    report = {
        "recordings": [str(r.path) for r in recs],
        "heldout": [{"recording": str(h.rec.path), "samples": [h.i0, h.i1]} for h in held],
        "joint_names": joint_names,
        "effects": _cfg_effects(final_cfg, named),
        "heldout_gap": headline,
        "gap_before": gap_before,
        "gap_after": gap_after,
        "gap_unit": "rad, held-out joint-position RMSE, all joints pooled (MuJoCo replay)",
        "gap_score": "whole_recording: each held-out part replayed from its first measured state",
        "windowed": windowed,
        "noise_floor": sigma,
        "gap_significant": bool(gap_significant),
        "validation": {
            "nominal_rmse": float(np.sqrt(val_nominal)),
            "final_rmse": float(np.sqrt(val_final)),
            "explained": float(explained),
            "explains_well": explains_well,
            "tried_effects": list(current),
            "segments_fit": len(fit_s),
            "segments_val": len(val_s),
            "load_stream_recordings": sum(rd.load is not None for rd in data.recs),
            "segment_length": seg_len,
            "train_long_rmse_nominal": float(np.sqrt(long_mse({}))),
            "train_long_rmse_final": float(np.sqrt(cur_long)),
        },
        "candidates": candidates_report,
        "rounds": rounds,
        "find": find,
        "heldout_regimes": held_regimes,
        "updated_models": {str(k): str(v) for k, v in written.items()},
        "notes": notes,
        "fallback": fallback,
        "actuator_net": net_eval,
        "options": vars(opts),
        "seconds": time.time() - t_start,
    }
    from helom.sim2real.report import write_report

    write_report(report, out_dir, held, meas, nominal_held, updated_held, opts.plots)
    log(_summary(report))
    return report


def _summary(report: dict) -> str:
    """The run's last log line: the headline gap first, the other score labelled."""
    w, hl = report["windowed"], report["heldout_gap"]
    win = (
        f"{w['gap_before']:.4g} -> {w['gap_after']:.4g} rad "
        f"({w['windows']} windows of {w['window']:g} s, p {w['p_value']:.2g})"
    )
    whole = f"{report['gap_before']:.4g} -> {report['gap_after']:.4g} rad"
    if hl["score"] == "windowed":
        gaps = f"held-out gap {win}; whole-recording replay {whole}"
    else:
        gaps = f"gap {whole}; windowed {win}"
    return f"{gaps}; effects {[e['name'] for e in report['effects']] or 'none'}; {report['seconds']:.1f} s"


def _load(rec: Recording, nom) -> np.ndarray:
    """Servo torque magnitude: logged, else the nominal PD torque (a load proxy)."""
    if rec.tau is not None:
        return np.abs(rec.tau)
    kp = np.array([j.kp for j in nom.joints])
    return np.abs(kp * (rec.q_cmd - rec.q))


def _find(train: list[Recording], sims: list[dict], models: _Models) -> dict:
    """Disagreement per joint and signal, by regime, on the training recordings (nominal replay)."""
    per_joint: dict[str, dict] = {}
    res_all, masks_all = [], {}
    windows = []
    for rec, sim in zip(train, sims, strict=True):
        nom = extract(models.get(rec.model_path, None), rec.joint_names)
        res = rec.q - sim["q"]
        masks = regime_masks(rec.t, rec.q, rec.q_cmd, rec.qd, _load(rec, nom))
        res_all.append(res)
        for k, v in masks.items():
            masks_all.setdefault(k, []).append(v)
        for w in worst_windows(rec.t - rec.t[0], res):
            windows.append(dict(w, recording=rec.name))
        for j, jn in enumerate(rec.joint_names):
            pj = per_joint.setdefault(jn, {"q": [], "qd": [], "tau": []})
            pj["q"].append(res[:, j])
            if rec.qd is not None:
                pj["qd"].append(rec.qd[:, j] - sim["qd"][:, j])
            if rec.tau is not None:
                pj["tau"].append(rec.tau[:, j] - sim["tau"][:, j])
    signals = {
        jn: {s: (float(np.sqrt(np.mean(np.concatenate(v) ** 2))) if v else None) for s, v in d.items()}
        for jn, d in per_joint.items()
    }
    res = np.concatenate(res_all)
    masks = {k: np.concatenate(v) for k, v in masks_all.items()}
    table = regime_table({"nominal": res}, masks)
    overall = table["all"]["nominal"] or 1e-12
    ranked = sorted(
        ((k, v["nominal"] / overall) for k, v in table.items() if k != "all" and v["nominal"] is not None),
        key=lambda x: -x[1],
    )
    windows.sort(key=lambda w: -w["rmse"])
    return {
        "rmse_by_signal": signals,
        "units": {"q": "rad", "qd": "rad/s", "tau": "Nm"},
        "regimes": table,
        "regimes_ranked": [{"regime": k, "ratio_to_overall": r} for k, r in ranked],
        "worst_windows": windows[:5],
    }


def _regimes_heldout(held, nominal_held, updated_held, models) -> dict:
    res_n, res_u, masks_all = [], [], {}
    for h, sn, su in zip(held, nominal_held, updated_held, strict=True):
        r = h.rec.slice(h.i0, h.i1)
        nom = extract(models.get(r.model_path, None), r.joint_names)
        res_n.append(r.q - sn["q"])
        res_u.append(r.q - su["q"])
        for k, v in regime_masks(r.t, r.q, r.q_cmd, r.qd, _load(r, nom)).items():
            masks_all.setdefault(k, []).append(v)
    masks = {k: np.concatenate(v) for k, v in masks_all.items()}
    return regime_table({"nominal": np.concatenate(res_n), "updated": np.concatenate(res_u)}, masks)


def _actuator_net_eval(train, held, wins, models, meas, opts: Options, out_dir: Path) -> dict:
    """Part 4: the actuator network trained on the training data, scored on the held-out data."""
    import torch

    hdt = float(np.median([r.control_dt for r in train]))
    hist = opts.net_history
    tr = an.torque_dataset(train, hist, hdt)
    net = an.train(tr, hist, steps=opts.net_steps)
    an.save(net, out_dir / "actuator_net.npz", train[0].joint_names, hdt)
    err = {"ideal_pd": [], "fitted_pd": [], "actuator_net": []}
    for h in held:
        te = an.torque_dataset([h.rec.slice(h.i0, h.i1)], hist, hdt)
        nom = extract(models.get(h.rec.model_path, None), h.rec.joint_names)
        gains = [np.array([getattr(j, k) for j in nom.joints]) for k in ("kp", "kvp", "kvv")]
        with torch.no_grad():
            pred = net(torch.from_numpy(te.x)).numpy()
        err["ideal_pd"].append(an.pd_torque(te, *gains) - te.tau)
        err["fitted_pd"].append(an.fitted_pd(tr, te) - te.tau)
        err["actuator_net"].append(pred - te.tau)
    sims = _replay_all(models, held, None, torque_nets=(net, hdt))
    gap_net = _pooled_rmse([s["q"] - m for s, m in zip(sims, meas, strict=True)])
    gap_net_win = _pooled_rmse(_replay_windows(models, wins, None, torque_nets=(net, hdt)))
    return {
        "model": "actuator_net",
        "torque_source": tr.source,
        "heldout_torque_rmse": {k: _pooled_rmse(v) for k, v in err.items()},
        "gap_after_actuator_net": gap_net,
        "gap_after_actuator_net_windowed": gap_net_win,
        "weights": str(out_dir / "actuator_net.npz"),
    }


def effect_names() -> list[str]:
    return list(LIBRARY)
