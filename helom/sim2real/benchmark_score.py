"""Scoring benchmark cases (benchmark.py) and the summary: every case's result, the targets, the
confusion matrix (true effect x named effect).

Targets (issue 15): >= 95 % of cases named exactly (the hidden set, no extra names), held-out RMSE
cut >= 70 % on every case where something is named, nothing named on clean data, fitted parameters
within 10 % of the truth.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import numpy as np

from helom.sim2real.benchmark import EFFECTS, Case, draw_case

CUT_MIN, EXACT_MIN, PARAM_TOL = 0.70, 0.95, 0.10
CONFUSION_NOTE = (
    "One entry per true effect of each case (one per clean case): a true effect that was named is on "
    "the diagonal; one that was not is matched with a name that is not true (a confusion), else counted "
    "under 'nothing' (missed); names left over are in the last row."
)


def run_case(seed: int, work: Path, opts=None, keep: bool = False, log=lambda *_: None) -> dict:
    """Draw, run the workflow on, and score case `seed`; the case folder is removed unless `keep`."""
    from helom.sim2real.workflow import Options, run_workflow

    work = Path(work) / f"case_{seed}"
    t0 = time.time()
    case = draw_case(seed, work / "data")
    opts = opts or Options(plots=False)
    try:
        rep = run_workflow(case.train, work / "out", case.test, opts, log=log)
        res = score_with_truth(case, rep, work / "data_truth", opts.window)
    except Exception as e:  # a crash is a result too: it fails the case
        res = dict(_base(case), error=f"{type(e).__name__}: {e}", exact=False, named=[])
    res["seconds"] = time.time() - t0
    if not keep:
        shutil.rmtree(work, ignore_errors=True)
    return res


def score_with_truth(case: Case, rep: dict, truth_dir: Path, window: float) -> dict:
    """score() plus what the truth model itself achieves: its held-out gap under the headline's
    replay (`truth_gap`, `truth_cut`) and under the windowed replay (`truth_cut_windowed`)."""
    res = score(case, rep)
    kind = rep["heldout_gap"]["score"]
    res["truth_gap"] = truth_gap(case, truth_dir, kind, window)
    res["truth_cut"] = _cut(res["gap_before"], res["truth_gap"])
    if res["gap_windowed_before"] is not None:
        # a windowed headline (whole-robot logs) already replayed the truth on the same windows
        tw = res["truth_gap"] if kind == "windowed" else truth_gap(case, truth_dir, "windowed", window)
        res["truth_cut_windowed"] = _cut(res["gap_windowed_before"], tw)
    return res


def rescore_case(seed: int, work: Path, window: float = 0.5) -> dict:
    """Score a case kept by run_case(keep=True) again from its files (truth.json, report.json): new
    scores of old runs without rerunning the workflow."""
    work = Path(work) / f"case_{seed}"
    case = Case(**json.loads((work / "data" / "truth.json").read_text()))
    rep = json.loads((work / "out" / "report.json").read_text())
    return score_with_truth(case, rep, work / "data_truth", window)


def _cut(before: float, after: float) -> float:
    return 1.0 - after / before if before > 0 else 0.0


def outcome(r: dict) -> str:
    """The case's outcome category: 'clean' (nothing hidden, nothing named), 'cut' (named exactly,
    held-out cut >= CUT_MIN), 'truth cannot cut' (named exactly, cut short, and the truth model's own
    cut is short too: the score, not the naming, limits it), 'sensitive' (named exactly, cut short
    though the truth cuts it, but the windowed cut, each window replayed from its measured state, is
    >= CUT_MIN: a small parameter error grows into a large whole-recording trajectory error),
    'not cut' (named exactly, none of these), 'misnamed' (anything else)."""
    if "error" in r or not r.get("exact"):
        return "misnamed"
    if not r["truth"]:
        return "clean"
    if r.get("cut", 0.0) >= CUT_MIN:
        return "cut"
    if r.get("truth_cut") is not None and r["truth_cut"] < CUT_MIN:
        return "truth cannot cut"
    if (r.get("cut_windowed") or 0.0) >= CUT_MIN:
        return "sensitive"
    return "not cut"


OUTCOMES = ("cut", "truth cannot cut", "sensitive", "not cut", "misnamed", "clean")


def truth_gap(case: Case, truth_dir: Path, score_kind: str, window: float) -> float:
    """The held-out gap of the truth model itself (the same replay and score as the workflow's
    headline): what the true parameters achieve from the measured states, noise and all."""
    import mujoco

    from helom.sim2real import show
    from helom.sim2real.recording import load_recording

    res = []
    for p in case.test:
        rec = load_recording(p)
        m = mujoco.MjModel.from_xml_path(str(truth_dir / f"truth_g{rec.meta['gain']:g}.xml"))
        h = show.HeldOut(rec, 0, len(rec.t))
        parts = show.windows(h, window) if score_kind == "windowed" else [h]
        res += [show.replay_one(m, w)["q"] - rec.q[w.i0 : w.i1] for w in parts]
    return show.pooled_rmse(res)


def _base(case: Case) -> dict:
    return {
        "seed": case.seed,
        "family": case.family,
        "truth": case.names,
        "control_dt": case.control_dt,
        "noise": case.noise,
        "bits": case.bits,
        "qd_logged": case.qd_logged,
        "gains_train": case.gains_train,
        "gains_test": case.gains_test,
        "visibility": case.visibility,
    }


def score(case: Case, rep: dict) -> dict:
    named = [e["name"] for e in rep["effects"]]
    hl = rep["heldout_gap"]
    before, after = hl["gap_before"], hl["gap_after"]
    params = []
    cfg = {e["name"]: e["params"] for e in rep["effects"]}
    unbound = rep.get("unbound_limits") or {}  # limits.py: what the report gives as a lower bound
    for j, effs in case.effects.items():
        for e, ps in effs.items():
            if e not in cfg:
                continue
            for p, truth in ps.items():
                # a parameter two named effects share is reported once, under its owner (backlash's
                # rotor_inertia under series_elasticity when both are named: effects.py)
                owner = cfg[e] if p in cfg[e] else next((c for c in cfg.values() if p in c), None)
                if owner is None:
                    raise KeyError(
                        f"benchmark_score.score: {e}.{p} is in neither the report's {e} nor any other effect"
                    )
                fitted = owner[p] if not isinstance(owner[p], dict) else owner[p][j]
                params.append(
                    {
                        "joint": j,
                        "effect": e,
                        "param": p,
                        "truth": truth,
                        "fitted": fitted,
                        "rel_error": abs(fitted - truth) / max(abs(truth), 1e-12),
                    }
                )
                if e == "torque_limit" and j in unbound:
                    bound = unbound[j]["largest_torque"]
                    params[-1].update(lower_bound=bound, bound_holds=bool(truth >= (1 - PARAM_TOL) * bound))
    win = rep.get("windowed") or {}
    wb, wa = win.get("gap_before"), win.get("gap_after")
    return dict(
        _base(case),
        named=named,
        exact=sorted(named) == sorted(case.names),
        gap_before=before,
        gap_after=after,
        cut=_cut(before, after),
        gap_windowed_before=wb,
        gap_windowed_after=wa,
        cut_windowed=None if wb is None else _cut(wb, wa),
        score=hl["score"],
        noise_floor=rep["noise_floor"],
        params=params,
        max_param_error=max((p["rel_error"] for p in params), default=None),
        fitting_simulator=rep.get("fitting_simulator"),
        operating_points=rep.get("operating_points", {}).get("tests", [])
        and [{t["effect"]: t["passes"] for t in x["effects"]} for x in rep["operating_points"]["tests"]],
    )


def load(path: Path) -> list[dict]:
    path = Path(path)
    if not path.is_file():
        return []
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()]


def confusion(results: list[dict]) -> tuple[list[str], list[str], np.ndarray]:
    """(rows: true effects + 'none (clean / extra)', cols: named effects + 'nothing', counts), one
    entry per true effect of every case (one per clean case) and one per extra name. A true effect that
    was named counts on the diagonal; the true effects that were not named are matched, in the
    library's order, with the names that are not true (a confusion), else counted as 'nothing'
    (missed); names left over count in the 'none (clean / extra)' row. So a two-effect case named
    exactly adds 2 to the diagonal and nothing off it (a cross-product count would put the pair's
    correct names off the diagonal too)."""
    rows = list(EFFECTS) + ["none (clean / extra)"]
    cols = list(EFFECTS) + ["nothing"]
    C = np.zeros((len(rows), len(cols)), int)
    order = {e: k for k, e in enumerate(EFFECTS)}
    for r in results:
        truth, named = set(r["truth"]), set(r["named"])
        for t in truth & named:
            C[rows.index(t), cols.index(t)] += 1
        missed = sorted(truth - named, key=order.get)
        extra = sorted(named - truth, key=order.get)
        for k, t in enumerate(missed):
            C[rows.index(t), cols.index(extra[k]) if k < len(extra) else -1] += 1
        for n in extra[len(missed) :]:
            C[-1, cols.index(n)] += 1
        if not truth and not named:
            C[-1, -1] += 1
    return rows, cols, C


def _distinct(results: list[dict]) -> list[float]:
    """Relative errors of the distinct fitted parameters of the exactly named cases (a parameter row
    without its effect, name and values counts as its own)."""
    out = []
    for r in results:
        if r["exact"]:
            seen = {}
            for k, p in enumerate(r.get("params", [])):
                key = tuple(p.get(f) for f in ("effect", "param", "truth", "fitted"))
                seen[key if any(x is not None for x in key) else k] = p["rel_error"]
            out += list(seen.values())
    return out


def targets(results: list[dict]) -> dict:
    n = len(results)
    exact = sum(r["exact"] for r in results)
    named = [r for r in results if r["named"]]
    cut_ok = [r for r in named if r.get("cut", 0) >= CUT_MIN]
    clean = [r for r in results if not r["truth"]]
    params = [p for r in results if r["exact"] for p in r.get("params", [])]
    return {
        "cases": n,
        "exact": exact,
        "exact_rate": exact / n if n else 0.0,
        "named_cases": len(named),
        "cut_ok": len(cut_ok),
        "clean_cases": len(clean),
        "clean_named_nothing": sum(not r["named"] for r in clean),
        "params": len(params),
        "params_within_10pct": sum(p["rel_error"] <= PARAM_TOL for p in params),
        # misses the report gives as a lower bound (a limit that never binds in training), the bound held
        "params_missed_bound_holds": sum(
            p["rel_error"] > PARAM_TOL and p.get("bound_holds", False) for p in params
        ),
        # one fitted value per case, effect and parameter where joints share it (whole-robot logs: joints
        # with identical actuators share their parameters, which the per-joint count repeats 4-6 times)
        "params_distinct": len(distinct := _distinct(results)),
        "params_distinct_within_10pct": sum(e <= PARAM_TOL for e in distinct),
        "errors": sum("error" in r for r in results),
        "outcomes": {o: sum(outcome(r) == o for r in results) for o in OUTCOMES},
    }


def _pct(r: dict, x: float | None) -> str:
    return "-" if x is None or not r["truth"] else f"{100 * x:.0f} %"


def _case_row(r: dict) -> str:
    hidden, named = ", ".join(r["truth"]) or "-", ", ".join(r.get("named", [])) or "-"
    if "error" in r:
        crash = f"crashed: {r['error'][:80]}"
        return f"| {r['seed']} | {r['family']} | {hidden} | {crash} | no | - | - | - | - | - | misnamed | - |"
    pe = r.get("max_param_error")
    pe = "-" if pe is None else f"{100 * pe:.1f} %"
    exact = "yes" if r["exact"] else "**no**"
    gap = f"{r['gap_before']:.3g} -> {r['gap_after']:.3g}"
    tc = r.get("truth_cut")
    tc = "-" if tc is None or not r["truth"] else f"{100 * tc:.0f} %"
    win = f"{_pct(r, r.get('cut_windowed'))} ({_pct(r, r.get('truth_cut_windowed'))})"
    return (
        f"| {r['seed']} | {r['family']} | {hidden} | {named} | {exact} | {gap} | {100 * r['cut']:.0f} % | "
        f"{tc} | {pe} | {win} | {outcome(r)} | {r.get('seconds', 0):.0f} |"
    )


def summary_md(results: list[dict], title: str, seeds_note: str) -> str:
    tg = targets(results)
    L = [f"# {title}", "", seeds_note, ""]
    ok = lambda b: "met" if b else "**not met**"  # noqa: E731
    exact = f"{tg['exact']} / {tg['cases']} ({100 * tg['exact_rate']:.0f} %)"
    L += [
        "| target | result | |",
        "|---|---|---|",
        f"| >= 95 % of cases named exactly | {exact} | {ok(tg['exact_rate'] >= EXACT_MIN)} |",
        f"| held-out RMSE cut >= 70 % on each named case | {tg['cut_ok']} / {tg['named_cases']} | "
        f"{ok(tg['cut_ok'] == tg['named_cases'])} |",
        f"| nothing named on clean data | {tg['clean_named_nothing']} / {tg['clean_cases']} | "
        f"{ok(tg['clean_named_nothing'] == tg['clean_cases'])} |",
        f"| parameters within 10 % (exactly named cases) | {tg['params_within_10pct']} / {tg['params']} | "
        f"{ok(tg['params_within_10pct'] == tg['params'])} |",
        "",
        "Parameters counted once where joints share them (whole-robot logs): "
        f"{tg['params_distinct_within_10pct']} / {tg['params_distinct']} within 10 %."
        + (
            f" Of the misses, {tg['params_missed_bound_holds']} are torque limits that never bind in the "
            "training replays, which the report gives as a lower bound (helom/sim2real/limits.py) that the "
            "truth meets (within 10 %)."
            if any("lower_bound" in p for r in results for p in r.get("params", []))
            else ""  # results scored before limits.py: they hold no bounds to count
        ),
        "",
    ]
    oc = ", ".join(f"{o} {n}" for o, n in tg["outcomes"].items())
    L += [
        f"Outcomes (a breakdown beside the targets, whose definitions are unchanged): {oc}. 'truth cannot "
        "cut': named exactly, cut < 70 % and the truth model's own cut < 70 %; 'sensitive': named "
        "exactly, cut < 70 % though the truth cuts it, windowed cut (0.5 s windows replayed from the "
        "measured state) >= 70 %.",
        "",
    ]
    if tg["errors"]:
        L += [f"Cases that crashed: {tg['errors']} (counted as failures).", ""]
    L += [
        "`cut` is 1 - held-out gap after / before (the report's headline: whole recordings for fixed-base "
        "plants, 0.5 s windows for whole-robot logs); `truth cut` is what the truth model itself achieves "
        "under the same replay and score (noise, quantisation and unknown initial rotor states limit it).",
        "",
        "| family | cases | exact | cut >= 70 % (named) |",
        "|---|---|---|---|",
    ]
    for f in sorted({r["family"] for r in results}):
        rs = [r for r in results if r["family"] == f]
        nm = [r for r in rs if r["named"]]
        cut = sum(r.get("cut", 0) >= CUT_MIN for r in nm)
        L.append(f"| {f} | {len(rs)} | {sum(r['exact'] for r in rs)} | {cut} / {len(nm)} |")
    rows, cols, C = confusion(results)
    L += ["", "## Confusion matrix (true effect x named effect)", "", CONFUSION_NOTE, ""]
    short = {
        c: c.replace("_friction", "_fr")
        .replace("series_elasticity", "series_el")
        .replace("viscous_damping", "viscous")
        for c in cols
    }
    L.append("| true \\ named | " + " | ".join(short[c] for c in cols) + " |")
    L.append("|---" * (len(cols) + 1) + "|")
    for i, r in enumerate(rows):
        if C[i].sum() == 0:
            continue
        L.append(f"| {r} | " + " | ".join(str(x) if x else "." for x in C[i]) + " |")
    L += ["", "## Every case", ""]
    L.append(
        "| seed | family | hidden | named | exact | held-out gap before -> after (rad) | cut | truth cut | "
        "worst param error | windowed cut (truth) | outcome | s |"
    )
    L.append("|---" * 12 + "|")
    L += [_case_row(r) for r in sorted(results, key=lambda r: r["seed"])]
    return "\n".join(L) + "\n"
