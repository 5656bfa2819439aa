"""`python scripts/make_figures.py`: every part independently, then a made / skipped / failed summary.

A part that cannot be made with this checkout (no planner checkpoint, no GL, no recording) is
skipped with its reason and its old outputs are removed, so the folder never shows a figure the
last run did not make. A part that raises is reported as failed (traceback in summary.json) and
the others still run; the exit status is 1 only then (2 for bad arguments).
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
from pathlib import Path

from helom import REPO_ROOT
from helom.figures import controller_walk, fig3, fig4, fig5, sim2real, table1, table2
from helom.figures.checkpoints import CHECKPOINTS, CONTROLLER, RANDOM
from helom.figures.common import (
    CONTROLLER_ACNET_ALL,
    CONTROLLER_HYBRID,
    Context,
    Sizes,
    Skip,
    rel,
    sizes_for,
    write_json,
)

PARTS = {
    "table1": table1,
    "table2": table2,
    "fig3": fig3,
    "fig4": fig4,
    "fig5": fig5,
    "sim2real": sim2real,
    "controller": controller_walk,
}
DEFAULT_OUT = REPO_ROOT / "paper_figures"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="scripts/make_figures.py",
        description="Regenerate paper_figures/ (Tables I and II, Figs. 3-5, the sim-to-real gap plot, the "
        "controller walk) from the committed checkpoints.",
    )
    p.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N")
    p.add_argument("--quick", action="store_true", help="small sizes (Table I: 16 episodes on the CPU)")
    p.add_argument(
        "--only", nargs="+", choices=sorted(PARTS), default=None, metavar="NAME", help=f"{sorted(PARTS)}"
    )
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    p.add_argument("--seed", type=int, default=2024, help="seed of every evaluation / scenario")
    p.add_argument(
        "--controller",
        type=Path,
        default=None,
        help="exported controller policy.pt for every part (default: each planner's own, from its sidecar; "
        f"Table II's PD column and the controller walk: {rel(CONTROLLER)})",
    )
    p.add_argument(
        "--controller-hybrid",
        type=Path,
        default=CONTROLLER_HYBRID,
        help="Table II: hybrid (actuator net on the walking legs) controller policy.pt",
    )
    p.add_argument(
        "--controller-acnet-all",
        type=Path,
        default=CONTROLLER_ACNET_ALL,
        help="Table II: actuator-net-only controller policy.pt",
    )
    p.add_argument("--checkpoints", type=Path, default=CHECKPOINTS, help="root of planner*/policy.pt")
    p.add_argument(
        "--planner",
        default=None,
        help="planner for Figs. 3-5 (and Table I's HeLoM row): PATH, or 'random' for an untrained "
        "network (set-up check only; never used for Table I). Default: <checkpoints>/planner/policy.pt",
    )
    p.add_argument("--bam-log", type=Path, default=None, help="BAM JSON for the sim-to-real plot")
    p.add_argument(
        "--size",
        nargs="+",
        action="extend",
        default=[],
        metavar="KEY=VALUE",
        help=f"override a size: {list(Sizes.__annotations__)}",
    )
    p.add_argument("--no-progress", action="store_true")
    return p.parse_args(argv)


def _sizes(a: argparse.Namespace, device: str) -> Sizes:
    s = sizes_for(a.quick, device)
    for item in a.size:
        key, _, val = item.partition("=")
        if key not in Sizes.__annotations__ or not val:
            raise SystemExit(
                f"error: --size {item}: expected KEY=VALUE with KEY in {list(Sizes.__annotations__)}"
            )
        cur = getattr(s, key)
        try:
            setattr(s, key, type(cur)(val))
        except ValueError:
            raise SystemExit(f"error: --size {item}: {key} takes a {type(cur).__name__}") from None
    return s


def _clear(out: Path, name: str) -> None:
    for p in out.glob(f"{name}*"):
        if p.is_file():
            p.unlink()


def main(argv: list[str] | None = None) -> int:
    raw = list(sys.argv[1:] if argv is None else argv)
    a = parse_args(raw)
    import warp as wp

    wp.config.quiet = True
    from helom.sim.device import DeviceError, resolve_device

    try:
        device = resolve_device(a.device)
    except DeviceError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    controller = a.controller or CONTROLLER
    if not controller.is_file():
        print(f"error: --controller {controller}: no such policy file", file=sys.stderr)
        return 2
    if a.planner not in (None, RANDOM) and not Path(a.planner).exists():
        print(f"error: --planner {a.planner}: no such file or folder", file=sys.stderr)
        return 2
    import torch

    if device == "cpu":
        torch.set_num_threads(1)  # Warp's CPU device is single-threaded; keep the shared cores free
    ctx = Context(
        out=a.out.resolve(),
        device=device,
        quick=a.quick,
        seed=a.seed,
        sizes=_sizes(a, device),
        controller=controller.resolve(),
        controller_given=a.controller is not None,
        controller_hybrid=a.controller_hybrid.resolve(),
        controller_acnet_all=a.controller_acnet_all.resolve(),
        checkpoints=a.checkpoints.resolve(),
        planner=a.planner,
        bam_log=a.bam_log,
        argv=raw,
        progress=not a.no_progress,
    )
    ctx.out.mkdir(parents=True, exist_ok=True)
    names = a.only or list(PARTS)
    print(f"make_figures: {names} -> {rel(ctx.out)} on {device}{' (quick)' if a.quick else ''}", flush=True)
    results: dict[str, dict] = {}
    for name in names:
        mod = PARTS[name]
        t0 = time.perf_counter()
        print(f"[{name}] {mod.__doc__.strip().splitlines()[0]}", flush=True)
        try:
            res = mod.make(ctx)
            results[name] = {"status": "made", **res}
        except Skip as e:
            _clear(ctx.out, mod.NAME)
            results[name] = {"status": "skipped", "reason": str(e)}
            write_json(
                ctx.out / f"{mod.NAME}.json",
                ctx.provenance({}, figure=mod.NAME, status="skipped", reason=str(e)),
            )
        except Exception as e:  # one part's bug must not cost the others
            traceback.print_exc()
            results[name] = {
                "status": "failed",
                "reason": f"{type(e).__name__}: {e}",
                "traceback": traceback.format_exc().splitlines()[-12:],
            }
        results[name]["seconds"] = round(time.perf_counter() - t0, 1)
        r = results[name]
        print(
            f"[{name}] {r['status']} in {r['seconds']} s: {r.get('note') or r.get('reason', '')}", flush=True
        )

    summary_path = ctx.out / "summary.json"
    summary = {}
    if summary_path.is_file():
        import json

        try:
            summary = json.loads(summary_path.read_text()).get("parts", {})
        except ValueError:
            summary = {}
    for name, r in results.items():
        summary[name] = {**r, "command": ctx.command}
    write_json(
        summary_path,
        {"parts": {k: summary[k] for k in PARTS if k in summary}, "last_command": ctx.command,
         "last_seconds": round(time.time() - ctx.started, 1)},
    )  # fmt: skip
    print("\nSummary")
    for name, r in results.items():
        why = r.get("note") if r["status"] == "made" else r.get("reason")
        print(f"  {name:10s} {r['status']:8s} {r['seconds']:7.1f} s  {why}")
    print(f"total {time.time() - ctx.started:.1f} s; {rel(summary_path)}")
    return 1 if any(r["status"] == "failed" for r in results.values()) else 0
