"""Side-by-side benchmark against mjlab (issue 18): the same Go1 task on mjlab's stack and on this one.

    python scripts/bench_peer.py --device cuda --num-envs 4096 \
        --helom-site /tmp/site --mjlab-site /tmp/site_mjlab --out $OUT/peer.json --logs $OUT

Runs `benchmarks/peer/mjlab_side.py` and `benchmarks/peer/helom_side.py` in two processes, each with ONE
site directory on PYTHONPATH (mjlab pins mujoco / mujoco-warp 3.11, this project runs 4.0.1 / 4.0.0: the
stacks never share a process), the same sizes and the same measurement protocol
(benchmarks/peer/protocol.py). This script imports neither stack. Output: one JSON document with both
rows and the ratios helom / mjlab (env steps/s: physics only, collection, end-to-end training), and a
Markdown table on stdout. `--precompile` (default on CUDA) first runs both sides at a tiny size at the
same time, so that their Warp kernels compile in parallel before anything is timed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIDES = {"mjlab": "benchmarks.peer.mjlab_side", "helom": "benchmarks.peer.helom_side"}
PHASES = (("physics", "physics"), ("collection", "collection"), ("training", "training"))


def side_command(python: str, side: str, sizes: list[str], extra: list[str]) -> list[str]:
    return [python, "-m", SIDES[side], *sizes, *extra]


def side_env(site: str | None) -> dict[str, str]:
    """The child's environment: PYTHONPATH is exactly [site, repo root], never the caller's (which on the
    GPU machine holds /tmp/site, the other stack)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = os.pathsep.join([p for p in (site, str(ROOT)) if p])
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault(
        "MUJOCO_GL", "disable"
    )  # no GL context: nothing is rendered (and the GPU image may lack EGL)
    env.setdefault("GIT_PYTHON_REFRESH", "quiet")  # rsl_rl imports GitPython, which wants a git binary
    return env


def run_side(
    cmd: list[str], env: dict[str, str], timeout: float, log: Path | None
) -> tuple[dict | None, str]:
    """Run one side; return (its JSON row or None, an error message or '')."""
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)
        out, err, rc = p.stdout, p.stderr, p.returncode
    except subprocess.TimeoutExpired as e:
        out = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        err = (
            e.stderr.decode() if isinstance(e.stderr, bytes) else (e.stderr or "")
        ) + f"\n[timeout {timeout}s]"
        rc = -1
    wall = time.perf_counter() - t0
    if log is not None:
        log.parent.mkdir(parents=True, exist_ok=True)
        with log.open("a") as f:
            head = f"$ {' '.join(cmd)}\n# PYTHONPATH={env['PYTHONPATH']} rc={rc} wall={wall:.1f}s\n"
            f.write(f"{head}{out}\n{err}\n")
    row = None
    for line in reversed(out.splitlines()):
        if line.startswith("{"):
            try:
                row = json.loads(line)
                break
            except json.JSONDecodeError:
                continue
    if rc != 0 or row is None:
        tail = "\n".join((out + "\n" + err).strip().splitlines()[-25:])
        return None, f"rc={rc} after {wall:.0f}s; last lines:\n{tail}"
    row["wall_seconds"] = wall
    return row, ""


def ratios(h: dict, m: dict) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for key in ("physics", "collection", "training"):
        a, b = h.get(key), m.get(key)
        out[key] = a["env_steps_per_s"] / b["env_steps_per_s"] if a and b else None
    a = h.get("training_tf32")
    out["training_tf32"] = (
        a["env_steps_per_s"] / m["training"]["env_steps_per_s"] if a and m.get("training") else None
    )
    return out


def table(rows: dict[str, dict], r: dict | None, errors: dict[str, str] | None = None) -> str:
    def cell(row: dict | None, key: str) -> str:
        v = (row or {}).get(key)
        return f"{v['env_steps_per_s']:,.0f}" if v else "-"

    lines = [
        "| stack | versions | physics only | collection | training (fp32) | training (TF32) |",
        "| --- | --- | ---: | ---: | ---: | ---: |",
    ]
    for name in ("mjlab", "helom"):
        row = rows.get(name)
        if row is None:
            lines.append(f"| {name} | {'failed' if name in (errors or {}) else 'not run'} | - | - | - | - |")
            continue
        v = row.get("versions", {})
        ver = ", ".join(f"{k} {x}" for k, x in v.items() if x)
        fp32 = cell(row, "training") if name == "helom" else "-"
        tf32 = cell(row, "training_tf32") if name == "helom" else cell(row, "training")
        lines.append(
            f"| {name} | {ver} | {cell(row, 'physics')} | {cell(row, 'collection')} | {fp32} | {tf32} |"
        )
    if r:
        f = {k: (f"{x:.2f}x" if x else "-") for k, x in r.items()}
        cells = " | ".join(f[k] for k in ("physics", "collection", "training", "training_tf32"))
        lines.append(f"| helom / mjlab | | {cells} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default="cuda")
    p.add_argument("--num-envs", type=int, default=4096)
    p.add_argument("--physics-steps", type=int, default=100)
    p.add_argument("--collect-steps", type=int, default=200)
    p.add_argument("--warmup-steps", type=int, default=20)
    p.add_argument("--train-iterations", type=int, default=10)
    p.add_argument("--train-warmup", type=int, default=2)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--sides", default="mjlab,helom", help="comma list, run in this order")
    p.add_argument(
        "--helom-site", default=None, help="site dir of this project's stack (None: the python's own)"
    )
    p.add_argument(
        "--mjlab-site", default=None, help="site dir of mjlab's stack (scripts/device/stage_peer.sh)"
    )
    p.add_argument("--helom-python", default=sys.executable)
    p.add_argument("--mjlab-python", default=sys.executable)
    p.add_argument("--helom-args", default="", help="extra arguments for helom_side.py (e.g. --no-forward)")
    p.add_argument("--precompile", choices=["auto", "on", "off"], default="auto", help="auto: on for CUDA")
    p.add_argument("--timeout", type=float, default=240.0, help="seconds per timed side at most")
    p.add_argument("--precompile-timeout", type=float, default=300.0)
    p.add_argument(
        "--deadline",
        type=float,
        default=480.0,
        help="seconds for everything: the sides' timeouts shrink to fit (a GPU call stops at 600 s)",
    )
    p.add_argument("--out", type=Path, default=None, help="the JSON document")
    p.add_argument("--logs", type=Path, default=None, help="folder for peer_<side>.log (full output)")
    a = p.parse_args(argv)

    sides = [s for s in a.sides.split(",") if s]
    unknown = [s for s in sides if s not in SIDES]
    if unknown:
        p.error(f"--sides: unknown {unknown}; choose from {sorted(SIDES)}")
    if "mjlab" in sides and not a.mjlab_site:
        p.error("--mjlab-site is required for the mjlab side (scripts/device/stage_peer.sh builds one)")
    python = {"mjlab": a.mjlab_python, "helom": a.helom_python}
    site = {"mjlab": a.mjlab_site, "helom": a.helom_site}
    extra = {"mjlab": [], "helom": a.helom_args.split()}
    log = {s: (a.logs / f"peer_{s}.log" if a.logs else None) for s in sides}
    for f in log.values():
        if f is not None and f.exists():
            f.unlink()
    sizes = [
        *("--device", a.device, "--num-envs", str(a.num_envs), "--seed", str(a.seed)),
        *("--physics-steps", str(a.physics_steps), "--collect-steps", str(a.collect_steps)),
        *("--warmup-steps", str(a.warmup_steps), "--train-iterations", str(a.train_iterations)),
        *("--train-warmup", str(a.train_warmup)),
    ]
    doc: dict = {
        "task": "Mjlab-Velocity-Flat-Unitree-Go1",
        "arguments": vars(a) | {"out": str(a.out)},
        "rows": {},
    }
    doc["arguments"]["logs"] = str(a.logs)
    errors: dict[str, str] = {}

    start = time.perf_counter()

    def budget(cap: float, parts: int) -> float:
        """A timeout that leaves the remaining parts their share of the deadline."""
        left = a.deadline - (time.perf_counter() - start)
        return max(10.0, min(cap, left / max(parts, 1)))

    precompile = a.precompile == "on" or (a.precompile == "auto" and a.device.startswith("cuda"))
    if precompile:
        tiny = ["--device", a.device, "--num-envs", "64", "--physics-steps", "2", "--collect-steps", "2"]
        tiny += ["--warmup-steps", "4", "--train-iterations", "1", "--train-warmup", "0"]
        results: dict[str, tuple] = {}

        def pre(s: str) -> None:
            results[s] = run_side(
                side_command(python[s], s, tiny, extra[s]), side_env(site[s]), a.precompile_timeout, log[s]
            )

        t0 = time.perf_counter()
        threads = [threading.Thread(target=pre, args=(s,)) for s in sides]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        doc["precompile_seconds"] = time.perf_counter() - t0
        for s in sides:
            if results[s][0] is None:
                errors[s] = "precompile: " + results[s][1]
        print(f"precompile: {doc['precompile_seconds']:.0f}s, failed: {sorted(errors) or 'none'}", flush=True)

    todo = [s for s in sides if s not in errors]
    for i, s in enumerate(todo):
        timeout = budget(a.timeout, len(todo) - i)
        print(f"running {s} (timeout {timeout:.0f}s) ...", flush=True)
        row, err = run_side(side_command(python[s], s, sizes, extra[s]), side_env(site[s]), timeout, log[s])
        if row is None:
            errors[s] = err
            print(f"{s} FAILED: {err}", flush=True)
        else:
            doc["rows"][s] = row
            print(
                f"{s}: " + ", ".join(f"{k} {row[k]['env_steps_per_s']:,.0f}" for k, _ in PHASES if k in row)
            )
    if errors:
        doc["errors"] = errors
    rows = doc["rows"]
    if "helom" in rows and "mjlab" in rows:
        doc["ratio_helom_over_mjlab"] = ratios(rows["helom"], rows["mjlab"])
        r = doc["ratio_helom_over_mjlab"]
        doc["goal_1_5x"] = {k: (r[k] or 0.0) >= 1.5 for k in ("collection", "training", "training_tf32")}
    doc["table_markdown"] = table(rows, doc.get("ratio_helom_over_mjlab"), errors)
    print(doc["table_markdown"])
    text = json.dumps(doc, indent=2)
    if a.out is not None:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(text + "\n")
    else:
        print(text)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
