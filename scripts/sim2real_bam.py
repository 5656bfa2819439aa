"""Real held-out data: the workflow against fixed BAM-family fits on the BAM pendulum benches.

    python scripts/convert_real_logs.py --out $REAL_NPZ
    python scripts/sim2real_bam.py $REAL_NPZ --out docs/sim2real/bam [--splits xl330_kp400 ...]

Splits: XL330 with one firmware kp held out (fit on the other two, test on all four trajectories at
the held-out kp), XL330 and STS3250 with one trajectory type held out (fit on the other three at every
kp, test on that one). For every split the workflow runs (its report in OUT/<split>/) and every model
of baselines.BAM_FAMILY is fitted on the same training data; all are scored by the MuJoCo replay of
the held-out recordings. Results: OUT/results.json (a rerun skips the (split, model) pairs already
there) and OUT/README.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.sim2real.baselines import BAM_FAMILY, fit_fixed, summary_params  # noqa: E402
from helom.sim2real.workflow import Options, run_workflow  # noqa: E402

TRAJ = ("sin_sin", "up_and_down", "lift_and_drop", "sin_time_square")
KPS = (100, 200, 400)


def splits(npz: Path) -> dict[str, tuple[list[Path], list[Path]]]:
    f = lambda pat: sorted(npz.glob(pat))  # noqa: E731
    out = {}
    for kp in KPS:
        out[f"xl330_kp{kp}"] = (
            [p for k in KPS if k != kp for p in f(f"xl330_*_kp{k}_*.npz")],
            f(f"xl330_*_kp{kp}_*.npz"),
        )
    for motor in ("xl330", "sts3250"):
        for tr in TRAJ:
            train = [p for t in TRAJ if t != tr for p in f(f"{motor}_{t}_kp*.npz")]
            out[f"{motor}_{tr}"] = (train, f(f"{motor}_{tr}_kp*.npz"))
    return out


def _rel(p: Path, root: Path) -> str:
    try:
        return str(p.resolve().relative_to(root))
    except ValueError:
        return p.name


def write_readme(out: Path, results: dict) -> None:
    L = [
        "# Real held-out data: workflow vs BAM-family fits",
        "",
        "Held-out joint-position RMSE (rad) of the MuJoCo replay of the held-out recordings, each from its",
        "first measured state. Every model is fitted on the split's training recordings by the workflow's",
        "fitting simulator; `workflow` is the model the workflow names (selection on held-out segments and",
        "held-out operating points). Command: `scripts/sim2real_bam.py` (this README is its output).",
        "",
    ]
    models = ["nominal", "workflow", *BAM_FAMILY]
    L.append("| split (fit -> held out) | " + " | ".join(models) + " | workflow names |")
    L.append("|---" * (len(models) + 2) + "|")
    for split, r in results.items():
        cells = []
        for mname in models:
            x = r.get(mname)
            cells.append("-" if x is None else f"{x['heldout_rmse']:.4g}")
        best = min((r[m]["heldout_rmse"], m) for m in models if m in r)[1] if r else ""
        cells = [f"**{c}**" if m == best else c for c, m in zip(cells, models, strict=True)]
        wf = r.get("workflow", {})
        L.append(f"| {split} | " + " | ".join(cells) + f" | {', '.join(wf.get('effects', [])) or 'none'} |")
    L += ["", "Fitted parameters (one pendulum joint):", ""]
    for split, r in results.items():
        L.append(
            f"- {split}: "
            + "; ".join(f"{m}: {summary_params(x['config'])}" for m, x in r.items() if m != "nominal")
        )
    (out / "README.md").write_text("\n".join(L) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "npz", type=Path, help="folder of converted BAM recordings (scripts/convert_real_logs.py)"
    )
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--splits", nargs="*", default=None)
    ap.add_argument("--iters", type=int, default=Options().iters)
    ap.add_argument(
        "--pair-top",
        type=int,
        default=Options().pair_top,
        help="the selection's pair step (docs/sim2real/README.md section 2; 0: off)",
    )
    a = ap.parse_args(argv)
    allsp = splits(a.npz)
    names = a.splits or list(allsp)
    unknown = sorted(set(names) - set(allsp))
    if unknown:
        print(f"error: --splits: unknown {unknown}; known: {list(allsp)}", file=sys.stderr)
        return 2
    empty = [n for n in names if not allsp[n][0] or not allsp[n][1]]
    if empty:  # nothing written: a wrong folder is not a run
        print(
            f"error: {a.npz}: no converted BAM recordings for {empty} (expected xl330_* / sts3250_* .npz "
            "files from scripts/convert_real_logs.py)",
            file=sys.stderr,
        )
        return 2
    a.out.mkdir(parents=True, exist_ok=True)
    res_path = a.out / "results.json"
    results = json.loads(res_path.read_text()) if res_path.is_file() else {}
    opts = Options(iters=a.iters, plots=True, pair_top=a.pair_top)
    root = Path(__file__).resolve().parents[1]
    for name in names:
        train, test = allsp[name]
        r = results.setdefault(name, {})
        r["files"] = {"train": [p.name for p in train], "test": [p.name for p in test]}
        if "nominal" not in r:
            r["nominal"] = fit_fixed(train, test, (), opts)
        if "workflow" not in r:
            rep = run_workflow(train, a.out / name, test, opts)
            r["workflow"] = {
                "effects": [e["name"] for e in rep["effects"]],
                "config": {rep["joint_names"][0]: {e["name"]: e["params"] for e in rep["effects"]}}
                if rep["effects"]
                else {},
                "heldout_rmse": rep["gap_after"],
                "heldout_rmse_windowed": rep["windowed"]["gap_after"],
                "report": _rel(a.out / name / "report.md", root),
                "seconds": rep["seconds"],
            }
        for mname, effects in BAM_FAMILY.items():
            if mname not in r:
                r[mname] = fit_fixed(train, test, effects, opts)
        res_path.write_text(json.dumps(results, indent=1, default=float))
        write_readme(a.out, {k: {m: v for m, v in x.items() if m != "files"} for k, x in results.items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
