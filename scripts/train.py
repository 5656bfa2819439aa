"""Train HeLoM's Controller (and, with --stage planner, the Planner on top of a frozen Controller).

    python scripts/train.py --device cpu                      # short real controller run (~10 min, 2 cores)
    python scripts/train.py --device cuda --num-envs 4096 --iterations 1500
    python scripts/train.py --device cuda --resume runs/controller/model_500.pt --iterations 500
    python scripts/train.py --stage planner --device cuda --controller assets/checkpoints/controller/policy.pt
    NCCL_NVLS_ENABLE=0 torchrun --nproc_per_node=4 scripts/train.py --distributed --device cuda \
        --num-envs 16384                                   # 4 GPUs, 4096 envs each

Writes TensorBoard logs, checkpoints (with the resolved config as JSON beside each), a training-curve
PNG and the exported policy (TorchScript + JSON sidecar) under --log-dir.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.sim.actuator_options import (  # noqa: E402
    ActuatorModel,
    add_actuator_model_args,
    check_actuator_model_args,
)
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
    add_actuator_model_args(p, "controller stage: ")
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
    p.add_argument(
        "--env",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a field of the stage's env config (ControllerEnvConfig, PlannerEnvConfig) by dotted "
        "path, value as JSON (e.g. --env rewards.sigma_xy=0.1, --env friction_combine=average); repeatable; "
        "saved in the run's config",
    )
    p.add_argument(
        "--snapshots",
        action="store_true",
        help="also export the policy (TorchScript + sidecar) at every checkpoint into <log-dir>/snapshots/"
        "it_<N>/, to evaluate how tracking improved with training time",
    )
    p.add_argument(
        "--distributed",
        action="store_true",
        help="one rank of a torchrun job (NCCL on cuda:<LOCAL_RANK>, gloo on cpu); --num-envs is the total "
        "over all ranks, rank 0 alone writes --log-dir",
    )
    a = p.parse_args(argv)
    check_actuator_model_args(p, a)
    if a.stage != "controller" and (a.standin is not None or a.actuator_net is not None):
        p.error("--standin / --actuator-net are options of the controller stage")
    return a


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
    if a.distributed:
        return main_distributed(a, device, num_envs, iterations, log_dir)
    if a.stage == "controller":
        runner, env = build_controller(device, num_envs, a, log_dir)
    else:
        from helom.envs.planner_train import build_planner  # imported lazily: needs the controller checkpoint

        runner, env = build_planner(device, num_envs, a, log_dir)
    if a.resume is not None:
        runner.load(a.resume, resume=True)
        print(f"resumed from {a.resume} at iteration {runner.iteration}")
    print(f"training {a.stage}: {num_envs} envs on {device}, {iterations} iterations -> {log_dir}")
    on_chunk = snapshot_exporter(runner, log_dir / "snapshots") if a.snapshots else None
    learn(runner, iterations, a.max_minutes, a.save_interval, on_chunk=on_chunk)
    paths = runner.export(log_dir / "export")
    print("exported:", ", ".join(str(p) for p in paths.values()))
    print(f"training curves: {log_dir / 'training_curves.png'}")


def main_distributed(
    a: argparse.Namespace, device: str, num_envs: int, iterations: int, log_dir: Path
) -> None:
    """`main` as one rank of a torchrun job (see helom/rl/distributed.py for what is synchronized)."""
    import warp as wp

    from helom.rl.distributed import attach, init_distributed, load_training_state, rank_seed, teardown

    try:
        ctx = init_distributed(device)
    except RuntimeError as e:
        sys.exit(f"error: {e}")
    ok = False
    try:
        if num_envs % ctx.world_size:
            sys.exit(f"error: --num-envs {num_envs} is not divisible by the {ctx.world_size} ranks")
        if device != "cpu":
            device = f"cuda:{ctx.local_rank}"
            wp.set_device(device)
        local_envs = num_envs // ctx.world_size
        # Rank-dependent seed: the ranks simulate different worlds and draw different action noise.
        ra = argparse.Namespace(**{**vars(a), "seed": rank_seed(a.seed, ctx.rank)})
        if a.stage == "controller":
            runner, _ = build_controller(device, local_envs, ra, log_dir)
        else:
            from helom.envs.planner_train import build_planner

            runner, _ = build_planner(device, local_envs, ra, log_dir)
        if a.resume is not None:
            if ctx.is_main:
                runner.load(a.resume, resume=True)
            else:
                load_training_state(runner, a.resume)
        attach(runner, ctx)  # after the resume: rank 0's networks and lr win
        if ctx.is_main:
            if a.resume is not None:
                print(f"resumed from {a.resume} at iteration {runner.iteration}")
            print(
                f"training {a.stage}: {num_envs} envs on {ctx.world_size} ranks ({ctx.backend}, "
                f"{local_envs} each), {iterations} iterations -> {log_dir}"
            )
        learn(runner, iterations, a.max_minutes, a.save_interval, ctx)
        if ctx.is_main:
            paths = runner.export(log_dir / "export")
            print("exported:", ", ".join(str(p) for p in paths.values()))
            print(f"training curves: {log_dir / 'training_curves.png'}")
        ok = True
    finally:
        teardown(synchronize=ok)


def snapshot_exporter(runner, directory: Path):
    """Callable that exports the current policy to directory/it_<N>/ with the training wall time so far."""
    t0 = time.monotonic()

    def export() -> None:
        out = directory / f"it_{runner.iteration}"
        runner.export(out, onnx=False)
        info = {
            "iteration": runner.iteration,
            "env_steps": runner.total_env_steps,
            "wall_s": time.monotonic() - t0,
        }
        (out / "snapshot.json").write_text(json.dumps(info))

    return export


def learn(runner, iterations: int, max_minutes: float | None, chunk: int, ctx=None, on_chunk=None) -> None:
    """Run `iterations` PPO iterations, in chunks so that a wall-time budget ends with a checkpoint.

    ctx: the DistributedContext of a multi-rank run; rank 0's clock decides the stop for all ranks.
    on_chunk: called after every chunk (e.g. to export a policy snapshot)."""
    if max_minutes is None and on_chunk is None:
        runner.learn(iterations)
        return
    t0, done = time.monotonic(), 0
    while done < iterations:
        n = min(chunk, iterations - done)
        runner.learn(n)
        done += n
        if on_chunk is not None:
            on_chunk()
        if max_minutes is None:
            continue
        spent = (time.monotonic() - t0) / 60
        per_chunk = spent / (done / chunk)
        stop = spent + per_chunk > max_minutes
        if ctx is not None:
            stop = ctx.agree(stop)
        if stop:
            print(f"stopping after {done} iterations: {spent:.1f} of {max_minutes} minutes used")
            break


def build_controller(device: str, num_envs: int, a: argparse.Namespace, log_dir: Path):
    from helom.envs.controller import ControllerEnv, ControllerEnvConfig
    from helom.rl.config import apply_overrides, controller_config
    from helom.rl.runner import OnPolicyRunner

    try:
        actuators = ActuatorModel.from_args(a)  # checked before the (slow) env build
    except ValueError as e:
        sys.exit(f"error: {e}")
    env_cfg = ControllerEnvConfig(num_envs=num_envs, device=device, seed=a.seed)
    try:
        env_cfg = apply_overrides(env_cfg, a.env, what="--env")
    except ValueError as e:
        sys.exit(f"error: {e}")
    env = ControllerEnv(env_cfg)
    env_record = dataclasses.asdict(env_cfg)
    try:
        env_record.update(actuators.attach(env.sim))
    except ValueError as e:
        sys.exit(f"error: {e}")
    cfg = controller_config(
        seed=a.seed,
        save_interval=a.save_interval,
        num_steps_per_env=a.steps_per_env,
        progress_bar=not a.no_progress,
    )
    runner = OnPolicyRunner(env, cfg, log_dir=log_dir, env_cfg=env_record)
    return runner, env


if __name__ == "__main__":
    main()
