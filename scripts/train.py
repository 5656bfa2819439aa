"""Train HeLoM's Controller (and, with --stage planner, the Planner on top of a frozen Controller).

    python scripts/train.py --device cpu                      # short real controller run (~10 min, 2 cores)
    python scripts/train.py --device cuda --num-envs 4096 --iterations 1500
    python scripts/train.py --device cuda --resume runs/controller/model_500.pt --iterations 500
    python scripts/train.py --stage planner --device cuda --controller assets/checkpoints/controller/model.pt

Writes TensorBoard logs, checkpoints (with the resolved config as JSON beside each), a training-curve
PNG and the exported policy (TorchScript + JSON sidecar) under --log-dir.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.sim.device import DeviceError, resolve_device  # noqa: E402

DEFAULTS = {  # (num_envs, iterations) by device kind: CPU runs are smoke/quickstart sized
    "cpu": (48, 120),
    "cuda": (4096, 1500),
}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--stage", choices=("controller", "planner"), default="controller")
    p.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N")
    p.add_argument("--num-envs", type=int, default=None, help="parallel environments (cpu 48, cuda 4096)")
    p.add_argument("--iterations", type=int, default=None, help="PPO iterations (cpu 120, cuda 1500)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--resume", type=Path, default=None, help="checkpoint to continue exactly from")
    p.add_argument("--log-dir", type=Path, default=None, help="default runs/<stage>")
    p.add_argument("--save-interval", type=int, default=50)
    p.add_argument("--steps-per-env", type=int, default=24)
    p.add_argument("--no-progress", action="store_true", help="no tqdm bar (console lines only)")
    p.add_argument(
        "--max-minutes",
        type=float,
        default=None,
        help="stop (with a checkpoint) once this much wall time has passed, even before --iterations",
    )
    p.add_argument(
        "--controller", type=Path, default=None, help="planner stage: frozen controller checkpoint"
    )
    p.add_argument("--no-curriculum", action="store_true", help="planner ablation: w/o curriculum")
    p.add_argument(
        "--no-turn-reward", action="store_true", help="planner ablation: w/o r_obj_turn (key reward)"
    )
    p.add_argument(
        "--no-phase-weights", action="store_true", help="planner ablation: w/o lambda_turn, lambda_push"
    )
    p.add_argument("--no-smoothness", action="store_true", help="planner ablation: w/o L2C2 smoothness loss")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    a = parse_args(argv)
    try:
        device = resolve_device(a.device)
    except DeviceError as e:
        sys.exit(f"error: {e}")
    kind = "cpu" if device == "cpu" else "cuda"
    num_envs = a.num_envs or DEFAULTS[kind][0]
    iterations = a.iterations if a.iterations is not None else DEFAULTS[kind][1]
    log_dir = a.log_dir or Path("runs") / a.stage
    if a.resume is not None and not a.resume.is_file():
        sys.exit(f"error: --resume {a.resume}: no such checkpoint file")
    if a.stage == "controller":
        runner, env = build_controller(device, num_envs, a, log_dir)
    else:
        from helom.envs.planner_train import build_planner  # imported lazily: needs the controller checkpoint

        runner, env = build_planner(device, num_envs, a, log_dir)
    if a.resume is not None:
        runner.load(a.resume, resume=True)
        print(f"resumed from {a.resume} at iteration {runner.iteration}")
    print(f"training {a.stage}: {num_envs} envs on {device}, {iterations} iterations -> {log_dir}")
    learn(runner, iterations, a.max_minutes, a.save_interval)
    paths = runner.export(log_dir / "export")
    print("exported:", ", ".join(str(p) for p in paths.values()))
    print(f"training curves: {log_dir / 'training_curves.png'}")


def learn(runner, iterations: int, max_minutes: float | None, chunk: int) -> None:
    """Run `iterations` PPO iterations, in chunks so that a wall-time budget ends with a checkpoint."""
    if max_minutes is None:
        runner.learn(iterations)
        return
    t0, done = time.monotonic(), 0
    while done < iterations:
        n = min(chunk, iterations - done)
        runner.learn(n)
        done += n
        spent = (time.monotonic() - t0) / 60
        per_chunk = spent / (done / chunk)
        if spent + per_chunk > max_minutes:
            print(f"stopping after {done} iterations: {spent:.1f} of {max_minutes} minutes used")
            break


def build_controller(device: str, num_envs: int, a: argparse.Namespace, log_dir: Path):
    from helom.envs.controller import ControllerEnv, ControllerEnvConfig
    from helom.rl.config import controller_config
    from helom.rl.runner import OnPolicyRunner

    env_cfg = ControllerEnvConfig(num_envs=num_envs, device=device, seed=a.seed)
    env = ControllerEnv(env_cfg)
    cfg = controller_config(
        seed=a.seed,
        save_interval=a.save_interval,
        num_steps_per_env=a.steps_per_env,
        progress_bar=not a.no_progress,
    )
    runner = OnPolicyRunner(env, cfg, log_dir=log_dir, env_cfg=dataclasses.asdict(env_cfg))
    return runner, env


if __name__ == "__main__":
    main()
