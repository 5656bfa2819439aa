"""This project's side of the peer benchmark: the Go1 task on helom's stack (benchmarks/peer/protocol.py).

    PYTHONPATH=/tmp/site:$PWD python -m benchmarks.peer.helom_side --device cuda --num-envs 4096

Env: go1_env.Go1VelocityEnv (one CUDA graph per env step). Policy and training: helom.rl's
OnPolicyRunner with mjlab's Go1 PPO settings (the defaults of helom.rl.PPOConfig are the same numbers),
no estimator, one critic on the 72-D critic observation. Training is timed twice: with full-precision
float32 matmuls (what scripts/train.py uses) and with TF32 matmuls (what mjlab's train script sets).
"""

from __future__ import annotations

import argparse
import sys

import torch
import warp as wp

from benchmarks.peer import protocol as P
from benchmarks.peer.go1_env import Go1EnvConfig, Go1VelocityEnv
from helom.rl import CriticConfig, ModelConfig, OnPolicyRunner, PPOConfig, RunnerConfig
from helom.sim.graph import CapturedStep


def runner_config(seed: int) -> RunnerConfig:
    """mjlab's unitree_go1_ppo_runner_cfg() in helom.rl terms."""
    return RunnerConfig(
        seed=seed,
        num_steps_per_env=24,
        save_interval=10**9,
        progress_bar=False,
        log_every=1,
        experiment_name="go1_peer",
        ppo=PPOConfig(
            learning_rate=1e-3,
            schedule="adaptive",
            desired_kl=0.01,
            clip_param=0.2,
            gamma=0.99,
            lam=0.95,
            num_learning_epochs=5,
            num_mini_batches=4,
            value_loss_coef=1.0,
            use_clipped_value_loss=True,
            entropy_coef=0.01,
            max_grad_norm=1.0,
        ),
        model=ModelConfig(
            actor_obs_key="policy",
            actor_hidden_dims=[512, 256, 128],
            critic_hidden_dims=[512, 256, 128],
            activation="elu",
            init_noise_std=1.0,
            normalize_obs=True,
            critics=[CriticConfig(obs_key="critic")],
        ),
    )


def set_tf32(on: bool) -> None:
    torch.backends.cuda.matmul.allow_tf32 = on
    torch.backends.cudnn.allow_tf32 = on


def run(a: argparse.Namespace, forward_each_step: bool = True) -> dict:
    if a.device == "cpu":
        torch.set_num_threads(1)  # small networks on shared cores (helom/rl/README.md)
    cfg = Go1EnvConfig(num_envs=a.num_envs, device=a.device, seed=a.seed, forward_each_step=forward_each_step)
    env = Go1VelocityEnv(cfg)
    dev, n = env.sim.device, a.num_envs
    set_tf32(False)
    row: dict = {
        "stack": "helom",
        "task": P.TASK,
        "num_envs": n,
        "device": dev,
        "forward_each_step": forward_each_step,
        "versions": P.versions(["warp-lang", "mujoco", "mujoco-warp", "torch", "helom"]),
    }

    # physics only: decimation x mjw.step, as one captured graph per env step
    physics = CapturedStep("peer physics", dev, [env.sim.substeps])
    for _ in range(max(2, a.warmup_steps // 4)):
        physics()
    row["physics"] = P.rate(n, a.physics_steps, P.timed(dev, a.physics_steps, physics))
    row["physics"]["physics_steps_per_s"] = row["physics"]["env_steps_per_s"] * env.cfg.task.decimation

    runner = OnPolicyRunner(env, runner_config(a.seed))
    policy = runner.get_inference_policy()
    state = {"obs": env.reset()}

    def collect() -> None:
        with torch.inference_mode():
            state["obs"] = env.step(policy(state["obs"]))[0]

    for _ in range(a.warmup_steps):
        collect()
    row["collection"] = P.rate(n, a.collect_steps, P.timed(dev, a.collect_steps, collect))
    row["graph_mode"] = env.graph_mode

    if a.train_iterations > 0:
        for key, tf32 in (("training", False), ("training_tf32", True)):
            set_tf32(tf32)
            runner.alg.cfg.tf32 = tf32  # PPO.update sets the flag itself from PPOConfig.tf32
            runner.learn(a.train_warmup)
            P.sync(dev)
            steps0, m0 = runner.total_env_steps, len(runner.metrics)
            secs = P.timed(dev, 1, lambda: runner.learn(a.train_iterations))
            its = runner.metrics[m0:]
            row[key] = {
                "iterations": a.train_iterations,
                "env_steps": runner.total_env_steps - steps0,
                "seconds": secs,
                "env_steps_per_s": (runner.total_env_steps - steps0) / secs,
                "collection_seconds": sum(m["Perf/collection_time"] for m in its),
                "update_seconds": sum(m["Perf/learn_time"] for m in its),
                "tf32": tf32,
            }
        set_tf32(False)
    env.sim.check_overflow()
    wp.synchronize_device(dev)
    row["machine"] = P.machine(a.device)
    row["module_paths"] = P.module_paths(["warp", "mujoco", "mujoco_warp", "torch"])
    return row


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    P.add_arguments(p)
    p.add_argument("--no-forward", action="store_true", help="drop mjlab's mj_forward per env step")
    a = p.parse_args(argv)
    wp.config.quiet = True
    P.emit(run(a, forward_each_step=not a.no_forward), a.out)


if __name__ == "__main__":
    main(sys.argv[1:])
