"""Sim-to-real benchmark: random hidden-effect cases (helom/sim2real/benchmark.py) through the workflow.

    python scripts/sim2real_benchmark.py --seeds heldout --out docs/sim2real/benchmark
    python scripts/sim2real_benchmark.py --seeds 0-19 --out /tmp/tune        # tuning seeds

Results go to OUT/results.jsonl, one line per case (a rerun skips the seeds already there), and
OUT/README.md (targets, per-family counts, confusion matrix, every case). The held-out seeds
(benchmark.HELDOUT_SEEDS) are the reported set: never tune on them.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.sim2real.benchmark import HELDOUT_SEEDS  # noqa: E402
from helom.sim2real.benchmark_score import load, rescore_case, run_case, summary_md  # noqa: E402
from helom.sim2real.workflow import (  # noqa: E402
    FIT_STEP_OPTIONS,
    OptionError,
    Options,
    add_fit_step_arguments,
    check_options,
)


def parse_seeds(text: str) -> list[int]:
    """'heldout' or 'A-B,C,...' -> seeds; ValueError naming --seeds and the bad part."""
    if text == "heldout":
        return list(HELDOUT_SEEDS)
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        try:
            lo, hi = int(a), int(b) if b else int(a)
        except ValueError:
            raise ValueError(f"--seeds {text!r}: {part!r} is not a seed or a range A-B") from None
        if hi < lo:
            raise ValueError(f"--seeds {text!r}: the range {part!r} is empty")
        out += list(range(lo, hi + 1))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="heldout", help="'heldout' or a list like 0-9,15")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--work", type=Path, default=None, help="case folders (default: a temporary folder)")
    ap.add_argument("--keep", action="store_true", help="keep every case's recordings and report")
    ap.add_argument("--summary-only", action="store_true", help="rewrite README.md from results.jsonl")
    ap.add_argument(
        "--rescore",
        action="store_true",
        help="score the cases kept in --work again (new scores of old runs) into OUT/results.jsonl",
    )
    ap.add_argument(
        "--pair-top",
        type=int,
        default=Options().pair_top,
        help="the selection's pair step (docs/sim2real/README.md section 2; 0: off): a round with "
        "no passing single tries every pair of its this many best singles",
    )
    d = Options()
    ap.add_argument(
        "--segment", type=float, default=d.segment, help="fitting segment length, s (default: per case)"
    )
    ap.add_argument(
        "--max-segments", type=int, default=d.max_segments, help="most fit (and validation) segments"
    )
    ap.add_argument("--val-split", type=int, default=d.val_split, help="parts per validation segment")
    add_fit_step_arguments(ap)
    ap.add_argument(
        "--final-refit",
        action=argparse.BooleanOptionalAction,
        default=d.final_refit,
        help="refit the named set on every training segment (Options.final_refit)",
    )
    a = ap.parse_args(argv)
    opts = Options(
        plots=False,
        pair_top=a.pair_top,
        segment=a.segment,
        max_segments=a.max_segments,
        val_split=a.val_split,
        final_refit=a.final_refit,
        **{name: getattr(a, name) for name in FIT_STEP_OPTIONS},
    )
    try:
        check_options(opts)
    except OptionError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        seeds = parse_seeds(a.seeds)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    held = set(seeds) <= set(HELDOUT_SEEDS)
    if not held and set(seeds) & set(HELDOUT_SEEDS):
        print("error: mixing held-out and tuning seeds", file=sys.stderr)
        return 2
    a.out.mkdir(parents=True, exist_ok=True)
    res_path = a.out / "results.jsonl"
    done = {r["seed"] for r in load(res_path)}
    work = a.work or Path(tempfile.mkdtemp(prefix="helom_s2r_bench_"))
    if a.rescore:
        if a.work is None:
            print("error: --rescore needs --work (the folder of the kept cases)", file=sys.stderr)
            return 2
        old = {r["seed"]: r for r in load(res_path)}
        lines = []
        for s in seeds:
            if not (a.work / f"case_{s}" / "out" / "report.json").is_file():
                continue
            r = rescore_case(s, a.work)
            r["seconds"] = old.get(s, {}).get("seconds", 0.0)
            lines.append(json.dumps(r))
        keep = [json.dumps(r) for s, r in old.items() if s not in set(seeds)]
        res_path.write_text("".join(x + "\n" for x in keep + lines))
        done = set(seeds)
    if not a.summary_only and not a.rescore:
        for s in seeds:
            if s in done:
                continue
            r = run_case(s, work, opts, keep=a.keep)
            with res_path.open("a") as f:
                f.write(json.dumps(r) + "\n")
            err = f" {r['error']}" if "error" in r else ""
            print(
                f"seed {s} {r['family']}: hidden {r['truth']} named {r['named']} exact {r['exact']} "
                f"cut {100 * r.get('cut', 0):.0f} % ({r['seconds']:.0f} s){err}",
                flush=True,
            )
    results = [r for r in load(res_path) if r["seed"] in set(seeds)]
    note = (
        f"Held-out seeds {min(HELDOUT_SEEDS)}-{max(HELDOUT_SEEDS)} (helom.sim2real.benchmark.HELDOUT_SEEDS): "
        "never used for tuning."
        if held
        else f"Tuning seeds {a.seeds}."
    )
    cmd = f"python scripts/sim2real_benchmark.py --seeds {a.seeds} --out {a.out}"
    for flag, value, default in (
        ("--pair-top", a.pair_top, d.pair_top),
        ("--segment", a.segment, d.segment),
        ("--max-segments", a.max_segments, d.max_segments),
        ("--val-split", a.val_split, d.val_split),
        ("--state-step-scale", a.state_step_scale, d.state_step_scale),
        ("--polish-rounds", a.polish_rounds, d.polish_rounds),
    ):
        cmd += f" {flag} {value}" if value != default else ""
    if a.final_refit != d.final_refit:
        cmd += " --final-refit" if a.final_refit else " --no-final-refit"
    note += f" {len(results)} of {len(seeds)} cases run. Command: `{cmd}`."
    (a.out / "README.md").write_text(summary_md(results, "Sim-to-real benchmark", note))
    return 0


if __name__ == "__main__":
    sys.exit(main())
