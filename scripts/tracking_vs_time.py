"""Controller tracking (Table II rows) against training wall time, from a run's policy snapshots.

    python scripts/tracking_vs_time.py RUN/snapshots --out DIR [--num-envs 16 --seconds 20]
RUN/snapshots/it_<N>/ hold policy.pt + policy.json + snapshot.json ({"iteration", "env_steps",
"wall_s"}), as `scripts/train.py --snapshots` writes them. Each snapshot is evaluated with
`scripts/eval_tracking.py` (same commands, same seed); DIR gets tracking_vs_time.json (every row of
every snapshot, and the first snapshot that meets all seven paper targets, or null) and
tracking_vs_time.png (mean |e| / paper target per row against minutes of training).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import eval_tracking  # noqa: E402


def snapshot_dirs(root: Path) -> list[Path]:
    dirs = [d for d in root.glob("it_*") if (d / "policy.pt").is_file() and (d / "snapshot.json").is_file()]
    if not dirs:
        sys.exit(f"error: {root}: no it_<N>/ folders with policy.pt and snapshot.json")
    return sorted(dirs, key=lambda d: int(d.name.split("_", 1)[1]))


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("snapshots", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--device", default="cpu")
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    points = []
    for d in snapshot_dirs(a.snapshots):
        info = json.loads((d / "snapshot.json").read_text())
        out = a.out / f"eval_{d.name}.json"
        if not out.is_file():  # resumable: a finished snapshot is not evaluated again
            print(f"== {d.name} ({info['wall_s'] / 60:.1f} min of training)")
            eval_tracking.main(
                ["--policy", str(d / "policy.pt"), "--device", a.device, "--num-envs", str(a.num_envs),
                 "--seconds", str(a.seconds), "--out", str(out)]
            )  # fmt: skip
        rows = json.loads(out.read_text())["rows"]
        points.append({**info, "rows": rows, "meets_all": all(r["meets_paper"] for r in rows)})
    first = next((pt for pt in points if pt["meets_all"]), None)
    summary = {
        "snapshots": str(a.snapshots),
        "num_envs": a.num_envs,
        "seconds": a.seconds,
        "points": points,
        "first_meeting_all": None
        if first is None
        else {k: first[k] for k in ("iteration", "env_steps", "wall_s")},
    }
    (a.out / "tracking_vs_time.json").write_text(json.dumps(summary, indent=2))
    plot(points, a.out / "tracking_vs_time.png")
    if first is None:
        print("no snapshot meets all seven targets")
    else:
        print(
            f"all seven targets first met at iteration {first['iteration']} ({first['wall_s'] / 60:.1f} min)"
        )


def plot(points: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    minutes = [pt["wall_s"] / 60 for pt in points]
    for i, row in enumerate(points[0]["rows"]):
        ratio = [pt["rows"][i]["mean_abs"] / pt["rows"][i]["paper_mean_abs"] for pt in points]
        ax.plot(minutes, ratio, marker="o", label=f"{row['metric']} {row['range']}")
    ax.axhline(1.0, color="k", lw=1, ls="--", label="paper HeLoM (target)")
    ax.set_xlabel("training wall time (min)")
    ax.set_ylabel("mean |e| / paper value")
    ax.set_yscale("log")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
