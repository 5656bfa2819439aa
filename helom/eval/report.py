"""One call for either back end, the printed table and the error-vs-command figure of tracking results.

A result (the JSON `scripts/eval_tracking.py --out` writes) is
    {"format", "policy", "seconds", "hold", "settle", "seed", "backend", ...back-end facts...,
     "rows": the paper's 7 rows, "per_axis_rows": 18 rows, "axes": {axis: bins}, "draws", "falls"}
and, for backend "both", the plain-MuJoCo result of the same rows under "mujoco".
"""

from __future__ import annotations

from pathlib import Path

from helom.eval.rows import AXES, PAPER_ROWS, PER_AXIS_ROWS
from helom.eval.stats import Progress, all_rows

FORMAT = "helom.tracking/2"
"""Result format: /2 has per-axis rows, falls and per-axis bins (/1: the paper's rows only)."""
BACKENDS = ("sim", "mujoco", "both")


def evaluate(
    policy: str | Path,
    backend: str = "sim",
    *,
    device: str = "cpu",
    num_envs: int = 17,
    seconds: float = 20.0,
    hold: float = 5.0,
    settle: float = 1.0,
    seed: int = 123,
    domain_rand: bool = True,
    actuators=None,
    episodes: int = 4,
    progress: Progress | None = None,
) -> dict:
    """Tracking result of `policy` in the mujoco_warp env ("sim"), through helom.deploy in plain MuJoCo
    ("mujoco", `episodes` per draw, nominal model), or both (the MuJoCo result under "mujoco")."""
    if backend not in BACKENDS:
        raise ValueError(f"helom/eval/report.py: backend {backend!r} is not one of {BACKENDS}")
    from helom.envs.roles import require_file_role

    require_file_role(policy, "controller")  # a planner's policy.pt fails here, naming the field
    head = {"format": FORMAT, "policy": str(policy), "seconds": seconds, "hold": hold, "settle": settle}
    head["seed"] = seed
    timing = {"seconds": seconds, "hold": hold, "settle": settle, "seed": seed, "progress": progress}
    mujoco = None
    if backend in ("mujoco", "both"):
        from helom.eval.deployed import evaluate_mujoco

        mujoco = {**head, **evaluate_mujoco(policy, episodes=episodes, **timing)}
        if backend == "mujoco":
            return mujoco
    from helom.eval.tracking import evaluate_sim

    sim = evaluate_sim(
        policy, device=device, num_envs=num_envs, domain_rand=domain_rand, actuators=actuators, **timing
    )
    return {**head, **sim, **({"mujoco": mujoco} if mujoco is not None else {})}


def backends(result: dict) -> list[dict]:
    """The result and its nested plain-MuJoCo result, if any."""
    return [result, *([result["mujoco"]] if "mujoco" in result else [])]


def cell(r: dict) -> str:
    """mean |e| [min e, max e] of a row, as Table II prints it."""
    if not r["samples"]:
        return "no samples"
    return f"{r['mean_abs']:.3f} [{r['min']:.3f}, {r['max']:.3f}]"


def _name(res: dict) -> str:
    return "plain MuJoCo" if res["backend"] == "mujoco" else "sim"


def print_table(result: dict) -> None:
    """The rows, each back end's mean|e| [min e, max e] and falls beside the paper's HeLoM value."""
    res = backends(result)
    head = f"{'Metric':30} {'Range':22}"
    for r in res:
        head += f" {_name(r) + ' mean|e| [min e, max e]':34} {'falls':>5}"
    print(head + "  paper HeLoM")
    rows = [all_rows(r) for r in res]
    for i, row in enumerate(PAPER_ROWS + PER_AXIS_ROWS):
        if i == len(PAPER_ROWS):
            print("-- per axis (the other velocity commands zero; target: the paper's pooled value)")
        line = f"{row.metric:30} {row.range:22}"
        for rr in rows:
            line += (
                f" {cell(rr[i]) + ' ' + ('ok' if rr[i]['meets_paper'] else 'MISS'):34} {rr[i]['falls']:5d}"
            )
        print(line + f"  {row.paper:.3f}")
    print("falls: " + ", ".join(f"{_name(r)} {r['falls']}" for r in res))


def plot_axes(result: dict, path: Path) -> Path:
    """One panel per axis (v_x, v_y, yaw alone, foot x, y, z): binned mean error and its 10-90 % band
    against the commanded value, each back end; dashed: +-the paper's HeLoM mean |e| over its range."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    targets = {}  # axis -> [(bounds, paper)] of its both-signs rows
    for row in PER_AXIS_ROWS + PAPER_ROWS:
        if row.axis and row.sign == "both" and (row.group == "per_axis" or row.axis.startswith("foot")):
            targets.setdefault(row.axis, []).append((row.bounds, row.paper))
    for ax, a in zip(axes.flat, AXES, strict=True):
        for res, color in zip(backends(result), ("tab:blue", "tab:orange"), strict=False):
            bins = res["axes"][a.key]["by_command"]
            mid = [(b["command_lo"] + b["command_hi"]) / 2 for b in bins]
            ax.fill_between(mid, [b["p10"] for b in bins], [b["p90"] for b in bins], alpha=0.2, color=color)
            ax.plot(mid, [b["mean"] for b in bins], "o-", color=color, label=f"{_name(res)} mean e")
        for (lo, hi), paper in targets.get(a.key, []):
            for s in (-1, 1):
                ax.hlines(s * paper, lo, hi, color="tab:red", ls="--", lw=0.8)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_title(a.label, fontsize=9)
        ax.set_xlabel(f"command{' offset' if a.mode == 'offset' else ''} ({a.unit})")
        ax.set_ylabel(f"e = command - measured ({a.unit})")
        ax.legend(fontsize=7)
    fig.suptitle("tracking error vs commanded value, one axis at a time (dashed: +-paper HeLoM mean|e|)")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
