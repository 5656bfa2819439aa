"""Can a controller push the training objects at all? A check before spending GPU time on the Planner.

    python scripts/push_feasibility.py --controller assets/checkpoints/controller/policy.pt --device cpu

A scripted planner commands a constant forward velocity (`--vx`, front feet at their default) into an
object placed straight ahead (10 cm gap) for `--seconds`; it reports how far each object moved. The
objects span the paper's table: light and slippery (5 kg, mu 0.3 / ground 0.3), middle (8 kg, 0.6 / 0.8),
heavy and grippy (15 kg, 0.8 / 1.0), and an 8 kg cylinder; `--friction-combine` picks how MuJoCo forms
the object-ground coefficient from the two (PlannerEnvConfig.friction_combine). An object the
controller cannot move this way may still be pushable with the legs, but a Planner learns slowly on it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from helom.envs.planner import FRICTION_COMBINE  # noqa: E402
from helom.figures.push import Scenario, make_env, run_push  # noqa: E402

SCENARIOS = (
    Scenario("light", "5 kg, mu 0.3 / 0.3", mass=5.0, friction=0.3, ground_friction=0.3),
    Scenario("middle", "8 kg, mu 0.6 / 0.8", mass=8.0, friction=0.6, ground_friction=0.8),
    Scenario("heavy", "15 kg, mu 0.8 / 1.0", mass=15.0, friction=0.8, ground_friction=1.0),
    Scenario("cylinder", "8 kg cylinder, 0.6 / 0.8", shape="cylinder", size=(0.4, 0.4, 0.5), mass=8.0),
)


class ConstantCommand:
    """Planner stand-in: the same action every step (the command `cmd` through the env's mapping)."""

    def __init__(self, env, cmd: np.ndarray):
        self.action = torch.as_tensor((cmd - env.command_offset) / env.command_scale, dtype=torch.float32)

    def module(self, obs: torch.Tensor, history: torch.Tensor) -> torch.Tensor:
        return self.action.to(obs.device).expand(obs.shape[0], -1).clone()


def object_ground_friction(env) -> np.ndarray:
    """Per world, the sliding friction MuJoCo uses in the object-ground contacts now (mean over the
    contacts; NaN where the object does not touch the ground): the coefficient the push really met."""
    d = env.inner.sim.d
    n = int(d.nacon.numpy()[0])
    geom, world = d.contact.geom.numpy()[:n], d.contact.worldid.numpy()[:n]
    fric = d.contact.friction.numpy()[:n, 0]
    on_ground = np.isin(geom, env.object_geoms).any(1) & (geom == env.ground_geom).any(1)
    out = np.full(env.num_envs, np.nan)
    for w in range(env.num_envs):
        sel = on_ground & (world == w)
        if sel.any():
            out[w] = float(fric[sel].mean())
    return out


def run(controller: str, device: str, vx: float, seconds: float, combine: str, seed: int = 0) -> list[dict]:
    from helom.envs.planner_train import load_frozen_policy

    env = make_env(
        load_frozen_policy(controller, device, "controller"),
        len(SCENARIOS),
        device,
        seed,
        friction_combine=combine,
    )
    cmd = env.command_default.copy()
    cmd[0] = vx
    if not env.command_low[0] <= vx <= env.command_high[0]:
        raise SystemExit(
            f"push_feasibility: --vx {vx} outside the controller's range {env.command_high[0]} m/s"
        )
    recs = run_push(env, ConstantCommand(env, cmd), list(SCENARIOS), seconds, progress_bar=False)
    mus = object_ground_friction(env)
    rows = []
    for s, r, mu in zip(SCENARIOS, recs, mus, strict=True):
        obj, base = r.object_xy, r.base_xy
        rows.append(
            {
                "object": s.name,
                "what": s.title,
                "mass_kg": s.mass,
                "object_friction": s.friction,
                "ground_friction": s.ground_friction,
                "contact_friction": None if np.isnan(mu) else float(mu),
                "object_moved_m": float(np.linalg.norm(obj[-1] - obj[0])),
                "robot_moved_m": float(np.linalg.norm(base[-1] - base[0])),
                # signed, along the command (+x of the world: the robot starts facing +x)
                "robot_forward_m": float(base[-1][0] - base[0][0]),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--controller", default=str(ROOT / "assets/checkpoints/controller/policy.pt"))
    p.add_argument("--device", default="cpu")
    p.add_argument("--vx", type=float, default=0.4, help="commanded forward velocity (m/s)")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--friction-combine", choices=FRICTION_COMBINE, nargs="+", default=list(FRICTION_COMBINE))
    p.add_argument("--out", type=Path, help="JSON of the rows")
    a = p.parse_args(argv)
    if a.seconds <= 0:
        raise SystemExit(f"push_feasibility: --seconds must be > 0, got {a.seconds}")
    results = {}
    head = ("combine", "object", "what", "contact mu", "object moved", "robot moved")
    print("{:8s} {:9s} {:26s} {:>10s} {:>12s} {:>11s}".format(*head))
    for combine in a.friction_combine:
        results[combine] = run(a.controller, a.device, a.vx, a.seconds, combine)
        for r in results[combine]:
            mu = float("nan") if r["contact_friction"] is None else r["contact_friction"]
            print(
                f"{combine:8s} {r['object']:9s} {r['what']:26s} {mu:10.2f} "
                f"{r['object_moved_m']:10.3f} m {r['robot_moved_m']:9.3f} m"
            )
    if a.out is not None:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        cfg = {"controller": a.controller, "vx": a.vx, "seconds": a.seconds, "device": a.device}
        a.out.write_text(json.dumps({"config": cfg, "rows": results}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
