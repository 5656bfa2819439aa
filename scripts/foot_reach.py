"""Where a front foot's target is missed, and why: the robot's reach or the policy (issue 12).

    python scripts/foot_reach.py --policy assets/checkpoints/ctrl_axes_p/export/policy.pt --axis y \
        --offsets -0.3 -0.25 -0.2 -0.15 -0.1 0.1 0.2 0.25 --out /tmp/reach.json --plot /tmp/reach.png

Per target offset (base frame, from the sidecar's default target; the robot standing, every other
command at its default): `reach` is how close the leg's joints can put the foot within their limits
(0: reachable), `held` the controller's error in plain MuJoCo after --settle s of --seconds, and the
leg's PD target beside its joint angles (helom/eval/reach.py says how to read them).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.eval.reach import AXES, foot_reach  # noqa: E402
from helom.model.scene import SceneConfig, build_scene  # noqa: E402


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", type=Path, required=True, help="exported Controller (.pt beside its .json)")
    p.add_argument(
        "--foot", type=int, default=0, help="index into the sidecar's commanded_feet (0: left front)"
    )
    p.add_argument("--axis", choices=list(AXES), default="y")
    p.add_argument("--offsets", type=float, nargs="+", default=[-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3])
    p.add_argument("--seconds", type=float, default=6.0, help="each held target's episode (s)")
    p.add_argument("--settle", type=float, default=3.0, help="averaged after this many seconds")
    p.add_argument("--out", type=Path, default=None, help="write the rows as JSON")
    p.add_argument("--plot", type=Path, default=None, help="write error vs offset as PNG")
    return p.parse_args(argv)


def plot(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    off = [r["offset"] for r in res["rows"]]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(off, [r["held_error"] for r in res["rows"]], "o-", label="controller, held (plain MuJoCo)")
    ax.plot(off, [r["reach_error"] for r in res["rows"]], "s--", label="leg's reach (joint limits)")
    ax.set_xlabel(f"target offset along base {res['axis']} (m)")
    ax.set_ylabel("distance to the target (m)")
    ax.set_title(f"{res['foot']}: {Path(res['policy']).parent.parent.name or res['policy']}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if not args.policy.is_file():
        raise SystemExit(f"--policy {args.policy}: no such file")
    mjm = build_scene(SceneConfig(with_object=False))
    res = foot_reach(
        mjm, args.policy, foot=args.foot, axis=args.axis, offsets=args.offsets, seconds=args.seconds,
        settle=args.settle,
    )  # fmt: skip
    print(
        f"{res['foot']}, target offsets along base {args.axis} (m); errors in m; "
        "PD effort kp*(target - q) per leg joint"
    )
    print(
        f"{'offset':>7} {'reach':>7} {'held':>7}  {'target - foot (x, y, z)':>24}  "
        "joint target / angle / effort"
    )
    for r in res["rows"]:
        joints = "  ".join(
            f"{n.split('_', 1)[-1]} {t:+.2f}/{q:+.2f}/{e:+.1f}"
            for n, t, q, e in zip(r["joints"], r["joint_target"], r["joint_pos"], r["pd_effort"], strict=True)
        )
        fell = "  FELL" if r["fell"] else ""
        short = " ".join(f"{t - p:+.4f}" for t, p in zip(r["target"], r["foot_pos"], strict=True))
        print(f"{r['offset']:+7.3f} {r['reach_error']:7.4f} {r['held_error']:7.4f}  {short}  {joints}{fell}")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=1))
        print(f"results: {args.out}")
    if args.plot is not None:
        plot(res, args.plot)
        print(f"plot: {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
