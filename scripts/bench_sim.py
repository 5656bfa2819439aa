"""Benchmark the batched simulator: physics steps/s and control steps/s (robot + object, PD at home).

python scripts/bench_sim.py --device cpu --nworld 16 64 256 --mujoco
python scripts/bench_sim.py --device cuda --nworld 1024 4096 16384
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import date

import mujoco
import torch
import warp as wp

from helom.sim.batched import BatchedSim, SimConfig


def bench_warp(nworld: int, device: str, steps: int, warmup: int = 3) -> dict:
    sim = BatchedSim(SimConfig(nworld=nworld, device=device))
    for _ in range(warmup):  # compiles kernels and captures the CUDA graph
        sim.step()
    wp.synchronize_device(sim.device)
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    wp.synchronize_device(sim.device)
    dt = time.perf_counter() - t0
    sim.check_overflow()
    nacon = int(wp.to_torch(sim.d.nacon)[0])
    return {
        "backend": "mujoco_warp",
        "device": sim.device,
        "nworld": nworld,
        "control_steps_per_s": nworld * steps / dt,
        "physics_steps_per_s": nworld * steps * sim.cfg.decimation / dt,
        "contacts_per_world": nacon / nworld,
        "base_height_mean": float(sim.t.qpos[:, 2].mean()),
    }


def bench_mujoco(steps: int) -> dict:
    sim = BatchedSim(SimConfig(nworld=1, device="cpu"))  # only for the identical model
    m = sim.mjm
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, sim.home_key)
    n = steps * sim.cfg.decimation
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    dt = time.perf_counter() - t0
    return {
        "backend": "mujoco (C, 1 thread)",
        "device": "cpu",
        "nworld": 1,
        "physics_steps_per_s": n / dt,
        "control_steps_per_s": steps / dt,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default="cpu")
    p.add_argument("--nworld", type=int, nargs="+", default=[16, 64])
    p.add_argument("--steps", type=int, default=None, help="control steps timed (default: 50 cpu, 500 gpu)")
    p.add_argument("--mujoco", action="store_true", help="also time plain MuJoCo on one core")
    p.add_argument("--out", default=None, help="append results as JSON lines to this file")
    a = p.parse_args()
    wp.config.quiet = True
    steps = a.steps or (50 if a.device == "cpu" else 500)
    rows = [bench_warp(n, a.device, steps) for n in a.nworld]
    if a.mujoco:
        rows.append(bench_mujoco(2000))
    meta = {
        "date": date.today().isoformat(),
        "host": platform.node(),
        "torch": torch.__version__,
        "warp": wp.__version__,
        "mujoco": mujoco.__version__,
    }
    if a.device != "cpu":
        meta["gpu"] = torch.cuda.get_device_name(0)
    print(f"{'backend':22} {'device':8} {'nworld':>7} {'physics steps/s':>16} {'control steps/s':>16}")
    for r in rows:
        print(
            f"{r['backend']:22} {r['device']:8} {r['nworld']:7d} {r['physics_steps_per_s']:16,.0f} "
            f"{r['control_steps_per_s']:16,.0f}"
        )
    if a.out:
        with open(a.out, "a") as f:
            for r in rows:
                f.write(json.dumps({**meta, **r}) + "\n")


if __name__ == "__main__":
    main()
