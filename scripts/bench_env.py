"""Benchmark Controller-task collection: sim + observations + rewards + policy inference, env steps/s.

    python scripts/bench_env.py --device cuda --num-envs 4096 16384
The policy is an actor MLP of the training size ([512, 256, 128], ELU) with random weights.
"""

from __future__ import annotations

import argparse
import json
import time
from datetime import date

import torch
import warp as wp

from helom.envs.controller import ControllerEnv, ControllerEnvConfig


def bench(num_envs: int, device: str, steps: int) -> dict:
    env = ControllerEnv(ControllerEnvConfig(num_envs=num_envs, device=device))
    dims = env.obs_dims["policy"] + 19  # o_t^c + estimator outputs v_t (3) and z_t (16)
    layers, last = [], dims
    for h in (512, 256, 128):
        layers += [torch.nn.Linear(last, h), torch.nn.ELU()]
        last = h
    policy = torch.nn.Sequential(*layers, torch.nn.Linear(last, env.num_actions)).to(env.device)
    latent = torch.zeros(num_envs, 19, device=env.device)
    obs = env.reset()
    with torch.inference_mode():
        for _ in range(5):
            obs, *_ = env.step(policy(torch.cat([obs["policy"], latent], 1)) * 0.1)
        wp.synchronize_device(env.sim.device)
        t0 = time.perf_counter()
        for _ in range(steps):
            obs, rew, done, extras = env.step(policy(torch.cat([obs["policy"], latent], 1)) * 0.1)
        wp.synchronize_device(env.sim.device)
        dt = time.perf_counter() - t0
    env.sim.check_overflow()
    return {
        "num_envs": num_envs,
        "device": env.sim.device,
        "env_steps_per_s": num_envs * steps / dt,
        "physics_steps_per_s": num_envs * steps * env.sim.cfg.decimation / dt,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default="cpu")
    p.add_argument("--num-envs", type=int, nargs="+", default=[16])
    p.add_argument("--steps", type=int, default=None)
    p.add_argument("--out", default=None)
    a = p.parse_args()
    steps = a.steps or (20 if a.device == "cpu" else 200)
    for n in a.num_envs:
        r = bench(n, a.device, steps)
        r.update(date=date.today().isoformat(), torch=torch.__version__)
        if a.device != "cpu":
            r["gpu"] = torch.cuda.get_device_name(0)
        print(
            f"num_envs {n:6d}  env steps/s {r['env_steps_per_s']:12,.0f}  "
            f"physics steps/s {r['physics_steps_per_s']:12,.0f}"
        )
        if a.out:
            with open(a.out, "a") as f:
                f.write(json.dumps(r) + "\n")


if __name__ == "__main__":
    main()
