"""Controller tracking (Table II rows, per axis) against training wall time, from a run's policy snapshots.

    python scripts/tracking_vs_time.py RUN/snapshots --out DIR [--num-envs 17 --seconds 20 --no-domain-rand]

RUN/snapshots/it_<N>/ hold policy.pt + policy.json + snapshot.json ({"iteration", "env_steps",
"wall_s"}), as `scripts/train.py --snapshots` writes them. Each snapshot is evaluated with helom.eval
(as `scripts/eval_tracking.py`: same commands, same seed; --backend mujoco or both through helom.deploy
in plain MuJoCo); DIR gets eval_it_<N>.json per snapshot (kept: a rerun evaluates only what is missing
or was evaluated with other settings), tracking_vs_time.json (every row of every snapshot, and the first
snapshot that meets every target, or null) and tracking_vs_time.png (mean |e| / paper target against
minutes of training: one panel per axis with its sign rows, the paper's rows, falls).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.eval.report import FORMAT, backends, evaluate  # noqa: E402
from helom.eval.stats import all_rows  # noqa: E402
from helom.train.loop import snapshot_dirs  # noqa: E402

PANELS = (  # (title, row filter)
    ("v_x alone", lambda r: r["group"] == "per_axis" and r["axis"] == "vx"),
    ("v_y alone", lambda r: r["group"] == "per_axis" and r["axis"] == "vy"),
    ("yaw alone", lambda r: r["group"] == "per_axis" and r["axis"] == "wz"),
    ("paper's rows (pooled linear velocity, yaw, feet)", lambda r: r["group"] == "paper"),
)


def settings(a: argparse.Namespace) -> dict:
    """What an evaluation file must have been made with to be reused."""
    return {
        "format": FORMAT,
        "backend": a.backend,
        "num_envs": a.num_envs if a.backend != "mujoco" else None,
        "seconds": a.seconds,
        "hold": a.hold,
        "settle": a.settle,
        "seed": a.seed,
        "domain_randomization": not a.no_domain_rand if a.backend != "mujoco" else False,
        "episodes": a.episodes if a.backend != "sim" else None,
    }


def _made_with(res: dict) -> dict:
    mujoco = res.get("mujoco", res if res.get("backend") == "mujoco" else None)
    both = res.get("backend") == "sim" and "mujoco" in res
    return {
        "format": res.get("format"),
        "backend": "both" if both else res.get("backend"),
        "num_envs": res.get("num_envs"),
        "seconds": res.get("seconds"),
        "hold": res.get("hold"),
        "settle": res.get("settle"),
        "seed": res.get("seed"),
        "domain_randomization": res.get("domain_randomization"),
        "episodes": None if mujoco is None else mujoco.get("episodes_per_draw"),
    }


def targets_met(res: dict) -> bool:
    """Every row (the paper's and per axis) within the paper's HeLoM value, in every back end, no falls."""
    return all(all(r["meets_paper"] for r in all_rows(b)) and not b.get("falls") for b in backends(res))


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("snapshots", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--backend", choices=("sim", "mujoco", "both"), default="sim")
    p.add_argument("--num-envs", type=int, default=17, help="sim worlds (17 command draws)")
    p.add_argument("--episodes", type=int, default=2, help="plain-MuJoCo episodes per draw")
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--hold", type=float, default=5.0)
    p.add_argument("--settle", type=float, default=1.0)
    p.add_argument("--seed", type=int, default=123)
    p.add_argument("--no-domain-rand", action="store_true", help="nominal simulator (issue 12's target)")
    p.add_argument("--device", default="cpu")
    a = p.parse_args(argv)
    want = settings(a)
    try:
        dirs = snapshot_dirs(a.snapshots)
    except FileNotFoundError as e:
        sys.exit(f"error: {e}")
    a.out.mkdir(parents=True, exist_ok=True)  # after the input checks: a bad call writes nothing
    points = []
    for d in dirs:
        info = json.loads((d / "snapshot.json").read_text())
        out = a.out / f"eval_{d.name}.json"
        res = json.loads(out.read_text()) if out.is_file() else None
        if res is None or _made_with(res) != want:  # resumable: a finished snapshot is not evaluated again
            print(f"== {d.name} ({info['wall_s'] / 60:.1f} min of training)")
            res = evaluate(
                d / "policy.pt",
                a.backend,
                device=a.device,
                num_envs=a.num_envs,
                seconds=a.seconds,
                hold=a.hold,
                settle=a.settle,
                seed=a.seed,
                domain_rand=not a.no_domain_rand,
                episodes=a.episodes,
            )
            out.write_text(json.dumps(res, indent=2) + "\n")
        points.append(
            {
                **info,
                **{f"{b['backend']}_rows": [_point_row(r) for r in all_rows(b)] for b in backends(res)},
                **{f"{b['backend']}_falls": b["falls"] for b in backends(res)},
                "meets_all": targets_met(res),
            }
        )
    first = next((pt for pt in points if pt["meets_all"]), None)
    summary = {
        "snapshots": str(a.snapshots),
        "settings": want,
        "points": points,
        "first_meeting_all": None
        if first is None
        else {k: first[k] for k in ("iteration", "env_steps", "wall_s")},
    }
    (a.out / "tracking_vs_time.json").write_text(json.dumps(summary, indent=2) + "\n")
    plot(points, a.out / "tracking_vs_time.png")
    if first is None:
        print("no snapshot meets every target")
    else:
        print(f"every target first met at iteration {first['iteration']} ({first['wall_s'] / 60:.1f} min)")
    return summary


def _point_row(r: dict) -> dict:
    """A row as tracking_vs_time.json keeps it (older results: the paper's rows, without key or group)."""
    keep = ("key", "axis", "sign", "metric", "range", "mean_abs", "min", "max", "samples", "falls")
    out = {k: r.get(k) for k in keep}
    return {**out, "group": r.get("group", "paper"), "paper_mean_abs": r["paper_mean_abs"],
            "meets_paper": r["meets_paper"]}  # fmt: skip


def _key(r: dict) -> str:
    return r.get("key") or f"{r['metric']} {r['range']}"


def plot(points: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(15, 8))
    minutes = [pt["wall_s"] / 60 for pt in points]
    names = [k[: -len("_rows")] for k in points[0] if k.endswith("_rows")]
    styles = {"sim": "-", "mujoco": "--"}
    lines = " (solid: sim, dashed: plain MuJoCo)" if len(names) > 1 else ""
    for ax, (title, keep) in zip(axes.flat, PANELS, strict=False):
        for name in names:
            for i, r in enumerate(x for x in points[0][f"{name}_rows"] if keep(x)):
                ratio = []
                for pt in points:
                    match = {_key(x): x for x in pt[f"{name}_rows"]}.get(_key(r))
                    ok = match is not None and match["mean_abs"] is not None
                    ratio.append(match["mean_abs"] / match["paper_mean_abs"] if ok else float("nan"))
                label = r["range"] if r["group"] == "per_axis" else f"{r['metric']} {r['range']}"
                ax.plot(minutes, ratio, styles.get(name, "-"), color=f"C{i}", marker="o", ms=3,
                        label=label if name == names[0] else None)  # fmt: skip
        ax.axhline(1.0, color="k", lw=1, ls=":", label="paper HeLoM (target)")
        ax.set_title(title + lines, fontsize=9)
        ax.set_xlabel("training wall time (min)")
        ax.set_ylabel("mean |e| / paper value")
        ax.set_yscale("log")
        ax.legend(fontsize=6)
        ax.grid(alpha=0.3)
    ax = axes.flat[len(PANELS)]
    for name in names:
        ax.plot(
            minutes, [pt[f"{name}_falls"] for pt in points], styles.get(name, "-"), marker="o", label=name
        )
    ax.set_title("falls (terminations that are not time-outs), all rows", fontsize=9)
    ax.set_xlabel("training wall time (min)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(PANELS) + 1 :]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
