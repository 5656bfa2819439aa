"""One training ledger line for the GPU call that just ended, from the run's train.log.

    python scripts/device/ledger.py RUN_DIR --since-line N --wall S --args "..." --out PACK/ledger_entry.json

`runs.sh` notes how many lines train.log had before the call (N) and the call's wall seconds (S);
this reads the iteration lines the call appended ("it I/M | reward ... | 123456 steps/s"), the run's
newest model_<I>.json (total env steps, steps per iteration) and writes one JSON object: date, device,
iterations and env steps at the start and end of the call, wall seconds, the last iteration's metrics
and the mean collection throughput. Locally the entry is appended to the committed run's ledger.jsonl
(`python scripts/device/ledger.py --append PACK/ledger_entry.json assets/checkpoints/NAME/ledger.jsonl`).
"""

import argparse
import datetime
import json
import re
import subprocess
import sys
from pathlib import Path

_IT = re.compile(r"^it (\d+)/(\d+) \| (.*)$")


def parse_iteration_line(line: str) -> dict[str, float | str] | None:
    """'it 5/10 | reward 0.1 | ... | 55555 steps/s' -> {'iteration': 5, 'reward': 0.1, ...}."""
    m = _IT.match(line.strip())
    if m is None:
        return None
    rec: dict[str, float | str] = {"iteration": int(m.group(1))}
    for part in m.group(3).split(" | "):
        words = part.split()
        if len(words) == 2 and words[1] == "steps/s":
            key, val = "steps_per_s", words[0]
        elif len(words) == 2:
            key, val = words
        else:
            continue
        try:
            rec[key] = float(val)
        except ValueError:
            rec[key] = val  # '-' when the metric was not logged that iteration
    return rec


def gpu_name() -> str:
    try:
        r = subprocess.run(
            ["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"],
            capture_output=True,
            text=True,
            timeout=20,
        )
        return r.stdout.strip().splitlines()[0] if r.returncode == 0 and r.stdout.strip() else "cpu"
    except (OSError, subprocess.TimeoutExpired):
        return "cpu"


def entry(run: Path, since_line: int, wall_s: float, args: str) -> dict:
    log = run / "train.log"
    lines = log.read_text().splitlines()[since_line:] if log.is_file() else []
    recs = [r for r in map(parse_iteration_line, lines) if r is not None]
    jsons = sorted(run.glob("model_*.json"), key=lambda p: int(re.sub(r"\D", "", p.stem) or 0))
    if not recs or not jsons:
        raise SystemExit(
            f"scripts/device/ledger.py: {log}: no iteration lines after line {since_line}, or no model_*.json"
        )
    meta = json.loads(jsons[-1].read_text())
    runner = meta.get("runner", {})
    per_it = int(runner.get("num_steps_per_env", 0)) * int(meta.get("env", {}).get("num_envs", 0) or 0)
    it0, it1 = int(recs[0]["iteration"]) - 1, int(meta["iteration"])
    steps1 = int(meta["total_env_steps"])
    rates = [r["steps_per_s"] for r in recs if isinstance(r.get("steps_per_s"), float)]
    updates = [r["update_s"] for r in recs if isinstance(r.get("update_s"), float)]  # logged since 2026-12-25
    last = {k: v for k, v in recs[-1].items() if k not in ("iteration", "steps_per_s", "update_s")}
    # episode metrics (episode return and length, the Planner's success and final errors) are logged
    # only on iterations where an episode ended ('-' elsewhere): each one's newest logged value
    for k, v in list(last.items()):
        if not isinstance(v, float):
            logged = [r[k] for r in recs if isinstance(r.get(k), float)]
            if logged:
                last[k] = logged[-1]
    return {
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%MZ"),
        "device": gpu_name(),
        "iteration_start": it0,
        "iteration_end": it1,
        "env_steps_start": steps1 - (it1 - it0) * per_it if per_it else None,
        "env_steps_end": steps1,
        "wall_s": round(wall_s, 1),
        "mean_steps_per_s": round(sum(rates) / len(rates)) if rates else None,
        # PPO update seconds per iteration (the first iteration's, which may carry a cold compile, left out)
        "mean_update_s": round(sum(updates[1:]) / len(updates[1:]), 4) if len(updates) > 1 else None,
        "metrics_last_iteration": last,
        "args": args,
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", type=Path, nargs="?", help="run folder (train.log, model_*.json)")
    p.add_argument("--since-line", type=int, default=0)
    p.add_argument("--wall", type=float, default=0.0)
    p.add_argument("--args", default="")
    p.add_argument("--out", type=Path)
    p.add_argument("--append", nargs=2, type=Path, metavar=("ENTRY", "LEDGER"), help="append ENTRY to LEDGER")
    a = p.parse_args(argv)
    if a.append:
        src, dst = a.append
        rec = json.loads(src.read_text())
        dst.parent.mkdir(parents=True, exist_ok=True)
        with dst.open("a") as f:
            f.write(json.dumps(rec, sort_keys=True) + "\n")
        print(f"{dst}: + {rec['date']} {rec['device']} it {rec['iteration_start']}->{rec['iteration_end']}")
        return
    if a.run is None or a.out is None:
        p.error("RUN and --out are required (or --append ENTRY LEDGER)")
    rec = entry(a.run, a.since_line, a.wall, a.args)
    a.out.write_text(json.dumps(rec, indent=1, sort_keys=True) + "\n")
    print(json.dumps(rec, sort_keys=True), file=sys.stdout)


if __name__ == "__main__":
    main()
