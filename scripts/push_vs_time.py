"""Planner success against training, from a run's policy snapshots; picks the snapshot to report.

    python scripts/push_vs_time.py RUN/snapshots --out DIR [--episodes 1000 --disturb --device cuda]

RUN/snapshots/it_<N>/ hold policy.pt + policy.json + snapshot.json ({"iteration", "env_steps",
"wall_s"}), as `scripts/train.py --snapshots` writes them (every --save-interval iterations). Each
snapshot runs `--episodes` Table I episodes (helom.eval.push.evaluate_episodes, with the controller
its sidecar names) on the **validation seed** (helom.eval.push.VALIDATION_SEED, 7), never one of the
seeds Table I reports (2024, 2025, 2026), and with --disturb the same episodes with the Fig. 5
disturbance. The snapshot picked is the one with the highest validation score: the success rate, with
--disturb the mean of the undisturbed and the disturbed success rates (a continued run can keep its
undisturbed success and lose its recovery: assets/checkpoints/planner_tilt_penalty/continued_4080);
ties go to the later snapshot. Table I is then measured on the picked one with scripts/eval_push.py.

DIR gets eval_it_<N>.json per snapshot (kept: a rerun evaluates only what is missing or was made with
other settings), push_vs_time.json (every point and the pick), push_vs_time.png (success rates and
failure counts against iterations, the pick marked) and selected/ (a copy of the picked snapshot's
folder, so a GPU call brings it back beside the JSON).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.eval.push import REPORTED_SEEDS, TABLE_I, VALIDATION_SEED  # noqa: E402
from helom.train.loop import snapshot_dirs  # noqa: E402

FORMAT = 1
"""Version of eval_it_<N>.json; a file of another version is evaluated again."""


def settings(a: argparse.Namespace) -> dict:
    """What an evaluation file must have been made with to be reused."""
    return {
        "format": FORMAT,
        "episodes": a.episodes,
        "seed": a.seed,
        "episode_seconds": a.episode_seconds,
        "disturb": a.disturb,
        "num_envs": a.num_envs,
    }


def evaluate_snapshot(policy: Path, a: argparse.Namespace) -> dict:
    """Validation episodes of one snapshot (and the disturbed ones with --disturb)."""
    from helom.envs.planner import trained_controller
    from helom.envs.planner_train import load_frozen_policy
    from helom.eval.push import evaluate_episodes

    planner = load_frozen_policy(policy, a.device, "planner")
    source = trained_controller(planner)
    if source is None:
        sys.exit(f"error: {policy}: its sidecar names no controller that is here (env.controller.source)")
    controller = load_frozen_policy(source, a.device, "controller")
    common = dict(
        device=a.device, seed=a.seed, num_envs=a.num_envs, episode_seconds=a.episode_seconds, verbose=False
    )
    res = {"settings": settings(a), "controller": str(source)}
    res["plain"] = evaluate_episodes(planner, controller, a.episodes, **common)
    if a.disturb:
        res["disturbed"] = evaluate_episodes(planner, controller, a.episodes, disturb=True, **common)
    return res


def score(res: dict) -> float:
    """The validation score the pick maximises (module docstring)."""
    rates = [res[k]["success_rate"] for k in ("plain", "disturbed") if k in res]
    return sum(rates) / len(rates)


def point(info: dict, res: dict) -> dict:
    """One snapshot as push_vs_time.json keeps it."""
    out = {**info, "score": score(res)}
    for k in ("plain", "disturbed"):
        if k in res:
            r = res[k]
            out[k] = {
                "success_rate": r["success_rate"],
                "avg_time_s": r["avg_time_s"],
                "outcomes": r["outcomes"],
            }
    return out


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("snapshots", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--seed", type=int, default=VALIDATION_SEED, help="episodes seed (not a reported one)")
    p.add_argument("--episode-seconds", type=float, default=25.0)
    p.add_argument("--num-envs", type=int, default=None, help="worlds per batch (default: all at once)")
    p.add_argument("--disturb", action="store_true", help="also the Fig. 5 disturbance; the pick uses both")
    p.add_argument(
        "--every", type=int, default=1, help="only snapshots whose iteration is a multiple of this"
    )
    p.add_argument("--device", default="cpu")
    a = p.parse_args(argv)
    if a.episodes < 1 or a.every < 1:
        sys.exit("error: --episodes and --every must be >= 1")
    if a.seed in REPORTED_SEEDS:
        sys.exit(f"error: --seed {a.seed} is one of the seeds Table I reports: pick snapshots on another")
    try:
        dirs = [d for d in snapshot_dirs(a.snapshots) if int(d.name.split("_", 1)[1]) % a.every == 0]
    except FileNotFoundError as e:
        sys.exit(f"error: {e}")
    if not dirs:
        sys.exit(f"error: {a.snapshots}: no snapshot at a multiple of --every {a.every}")
    a.out.mkdir(parents=True, exist_ok=True)
    want, points = settings(a), []
    for d in dirs:
        info = json.loads((d / "snapshot.json").read_text())
        out = a.out / f"eval_{d.name}.json"
        res = json.loads(out.read_text()) if out.is_file() else None
        # resumable: a finished snapshot is not evaluated again
        if res is None or res.get("settings") != want:
            with torch.inference_mode():  # not torch.set_grad_enabled(False): main() runs inside tests too
                res = evaluate_snapshot(d / "policy.pt", a)
            out.write_text(json.dumps(res, indent=2) + "\n")
        points.append(point(info, res))
        pt = points[-1]
        dist = f", disturbed {pt['disturbed']['success_rate']:.1f} %" if "disturbed" in pt else ""
        print(f"{d.name}: validation success {pt['plain']['success_rate']:.1f} %{dist}", flush=True)
    best = max(range(len(points)), key=lambda i: (points[i]["score"], i))
    pick = dirs[best]
    sel = a.out / "selected"
    shutil.rmtree(sel, ignore_errors=True)
    shutil.copytree(pick, sel)
    summary = {
        "snapshots": str(a.snapshots),
        "settings": want,
        "criterion": "success rate" + (", mean of undisturbed and disturbed" if a.disturb else ""),
        "points": points,
        "selected": {
            "folder": pick.name,
            **{k: points[best][k] for k in ("iteration", "env_steps", "score")},
        },
    }
    (a.out / "push_vs_time.json").write_text(json.dumps(summary, indent=2) + "\n")
    plot(points, best, a.out / "push_vs_time.png", a.snapshots)
    print(f"picked {pick.name} (validation score {points[best]['score']:.1f} %): {sel}")
    return summary


def plot(points: list[dict], best: int, path: Path, title: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    its = [pt["iteration"] for pt in points]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.2))
    for k, style in (("plain", "-o"), ("disturbed", "--s")):
        if k in points[0]:
            ax.plot(its, [pt[k]["success_rate"] for pt in points], style, ms=3, label=f"success, {k}")
            for j, outcome in enumerate(("tilt", "timeout")):
                n = [pt[k]["outcomes"].get(outcome, 0) for pt in points]
                bx.plot(its, n, style, ms=3, color=f"C{j + 2}", label=f"{outcome}, {k}")
    ax.axhline(TABLE_I["helom"][1], color="k", lw=1, ls=":", label="paper HeLoM (Table I)")
    ax.axvline(its[best], color="C3", lw=1, label=f"picked: it {its[best]}")
    ax.set_ylabel("validation success (%)")
    bx.set_ylabel("episodes")
    bx.set_title("failures on the validation episodes", fontsize=9)
    ax.set_title(f"{title}: Table I episodes on the validation seed", fontsize=9)
    for x in (ax, bx):
        x.set_xlabel("iteration")
        x.grid(alpha=0.3)
        x.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
