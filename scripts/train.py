"""Train HeLoM's Controller (and, with --stage planner, the Planner on top of a frozen Controller).

    python scripts/train.py --device cpu                      # short real controller run (~10 min, 2 cores)
    python scripts/train.py --device cuda --num-envs 4096 --iterations 1500
    python scripts/train.py --device cuda --resume runs/controller/model_500.pt --iterations 500
    python scripts/train.py --stage planner --device cuda --controller assets/checkpoints/ctrl_axes_p/export
    python scripts/train.py --stage planner --controller ... --preset no_curriculum   # a Table I ablation
    python scripts/train.py --set runner.ppo.learning_rate=3e-4 --set env.rewards.sigma_xy=0.05
    python scripts/train.py --device cuda --resume ... \
        --actuator-net assets/actuator_nets/standin/actuator_net.npz
        # stage 2 (hybrid; = --set actuator.model=actuator_net --set actuator.actuator_net=...)
    NCCL_NVLS_ENABLE=0 torchrun --nproc_per_node=4 scripts/train.py --distributed --device cuda \
        --num-envs 16384                                   # 4 GPUs, 4096 envs each

Every setting is a field of the stage's config tree (helom/train/config.py: ControllerTrainConfig,
PlannerTrainConfig), where its default lives; --set PATH=VALUE sets any field by dotted path, the
named flags below are shorthands for the common ones and have no defaults of their own. Order: presets,
then the named flags, then --set / --env in the order given.

Writes TensorBoard logs, checkpoints (with the resolved learner and env config as JSON beside each),
the whole tree as train_config.json, a training-curve PNG and the exported policy (TorchScript + JSON
sidecar) under --log-dir.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.sim.actuator_options import (  # noqa: E402
    actuator_assignments,
    add_actuator_model_args,
    check_actuator_model_args,
)
from helom.sim.device import DeviceError  # noqa: E402
from helom.train.presets import ABLATIONS, PRESETS  # noqa: E402

FLAGS = {  # flag dest -> field of the tree it sets
    "device": "device",
    "num_envs": "num_envs",
    "iterations": "iterations",
    "seed": "seed",
    "max_minutes": "max_minutes",
    "save_interval": "runner.save_interval",
    "steps_per_env": "runner.num_steps_per_env",
    "controller": "controller",
}
SWITCHES = {"no_progress": "runner.progress_bar=false", "snapshots": "snapshots=true"}
ABLATION_FLAGS = ABLATIONS
"""Old flags (--no-curriculum, ...), aliases of the Table I ablation presets of the same name."""


class _Prefixed(argparse.Action):
    """Appends PREFIX + value to dest: --env KEY=VALUE is --set env.KEY=VALUE, in argument order."""

    def __call__(self, parser, namespace, values, option_string=None):
        items = list(getattr(namespace, self.dest) or [])
        items.append(self.const + values)
        setattr(namespace, self.dest, items)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--stage", choices=("controller", "planner"), default="controller")
    p.add_argument("--device", help="device: cpu, cuda or cuda:N")
    p.add_argument("--num-envs", type=int, help="num_envs: parallel environments (cpu 48, cuda 4096)")
    p.add_argument("--iterations", type=int, help="iterations: PPO iterations (cpu 120, cuda 1500)")
    p.add_argument("--seed", type=int, help="seed: of the env streams and the runner")
    p.add_argument("--save-interval", type=int, help="runner.save_interval: checkpoint every N iterations")
    p.add_argument("--steps-per-env", type=int, help="runner.num_steps_per_env: rollout length")
    p.add_argument(
        "--max-minutes",
        type=float,
        help="max_minutes: stop (with a checkpoint) once this much wall time has passed, even before "
        "--iterations",
    )
    p.add_argument(
        "--no-progress", action="store_true", help="runner.progress_bar=false (console lines only)"
    )
    p.add_argument(
        "--snapshots",
        action="store_true",
        help="snapshots=true: also export the policy (TorchScript + sidecar) at every checkpoint into "
        "<log-dir>/snapshots/it_<N>/, to evaluate how tracking improved with training time",
    )
    p.add_argument(
        "--controller", type=Path, help="planner stage, controller: the frozen controller checkpoint"
    )
    p.add_argument(
        "--preset",
        action="append",
        default=[],
        choices=list(PRESETS),
        help="a named preset (helom/train/presets.py): "
        + "; ".join(f"{n} ({q.stage}): {q.doc}" for n, q in PRESETS.items()).replace("%", "%%"),  # argparse
    )
    for name in ABLATION_FLAGS:
        p.add_argument(f"--{name.replace('_', '-')}", action="store_true", help=f"--preset {name}")
    p.add_argument(
        "--set",
        dest="sets",
        action=_Prefixed,
        const="",
        metavar="PATH=VALUE",
        help="set a field of the stage's tree by dotted path, value as JSON (a bare word is a string), e.g. "
        "runner.save_interval=50, algorithm.learning_rate=3e-4 (= runner.ppo.learning_rate), "
        "env.rewards.sigma_xy=0.05; repeatable; saved with the run",
    )
    p.add_argument(
        "--env",
        dest="sets",
        action=_Prefixed,
        const="env.",
        metavar="FIELD=VALUE",
        help="--set env.FIELD=VALUE (a field of ControllerEnvConfig / PlannerEnvConfig)",
    )
    p.add_argument("--resume", type=Path, default=None, help="checkpoint to continue exactly from")
    p.add_argument("--log-dir", type=Path, default=None, help="default runs/<stage>")
    add_actuator_model_args(p, "controller stage: ")
    p.add_argument(
        "--distributed",
        action="store_true",
        help="one rank of a torchrun job (NCCL on cuda:<LOCAL_RANK>, gloo on cpu); --num-envs is the total "
        "over all ranks, rank 0 alone writes --log-dir",
    )
    a = p.parse_args(argv)
    a.sets = a.sets or []
    check_actuator_model_args(p, a)
    if a.stage != "controller" and (a.standin is not None or a.actuator_net is not None):
        p.error("--standin / --actuator-net are options of the controller stage")
    if a.stage != "planner" and a.controller is not None:
        p.error("--controller is an option of the planner stage")
    return a


def train_config_from_args(a: argparse.Namespace):
    """The stage's tree with the arguments' presets, named flags and --set / --env applied (unresolved).

    Raises ValueError naming the field for a bad path, value or preset."""
    from helom.train.config import set_fields, train_config

    presets = [*a.preset, *(name for name in ABLATION_FLAGS if getattr(a, name))]
    cfg = train_config(a.stage, presets)
    given = {dest: getattr(a, dest) for dest in FLAGS if getattr(a, dest) is not None}
    flags = [f"{FLAGS[dest]}={json.dumps(_plain(value))}" for dest, value in given.items()]
    flags += [item for dest, item in SWITCHES.items() if getattr(a, dest)]
    cfg = set_fields(cfg, flags, what="flag")
    cfg = set_fields(cfg, actuator_assignments(a), what="--actuator-net" if a.actuator_net else "--standin")
    return set_fields(cfg, a.sets, what="--set")


def _plain(value):
    return str(value) if isinstance(value, Path) else value


def main(argv: list[str] | None = None) -> None:
    a = parse_args(argv)
    try:
        cfg = train_config_from_args(a).resolved()
    except (ValueError, DeviceError) as e:
        sys.exit(f"error: {e}")
    log_dir = a.log_dir or Path("runs") / cfg.stage
    if a.resume is not None and not a.resume.is_file():
        sys.exit(f"error: --resume {a.resume}: no such checkpoint file")
    if a.distributed:
        return main_distributed(a, cfg, log_dir)
    from helom.train.build import build
    from helom.train.loop import save_train_config, train

    try:
        runner, _ = build(cfg, log_dir)
    except (ValueError, FileNotFoundError) as e:  # a bad field, a missing or wrong-stage --controller
        sys.exit(f"error: {e}")
    if a.resume is not None:
        runner.load(a.resume, resume=True)
        print(f"resumed from {a.resume} at iteration {runner.iteration}")
    save_train_config(cfg, log_dir)
    print(
        f"training {cfg.stage}: {cfg.num_envs} envs on {cfg.device}, {cfg.iterations} iterations -> {log_dir}"
    )
    train(runner, cfg, log_dir)
    paths = runner.export(log_dir / "export")
    print("exported:", ", ".join(str(p) for p in paths.values()))
    print(f"training curves: {log_dir / 'training_curves.png'}")


def main_distributed(a: argparse.Namespace, cfg, log_dir: Path) -> None:
    """`main` as one rank of a torchrun job (see helom/rl/distributed.py for what is synchronized)."""
    import warp as wp

    from helom.rl.distributed import attach, init_distributed, load_training_state, rank_seed, teardown
    from helom.train.build import build
    from helom.train.loop import save_train_config, train

    try:
        ctx = init_distributed(cfg.device)
    except RuntimeError as e:
        sys.exit(f"error: {e}")
    ok = False
    try:
        if cfg.num_envs % ctx.world_size:
            sys.exit(f"error: --num-envs {cfg.num_envs} is not divisible by the {ctx.world_size} ranks")
        device = cfg.device
        if device != "cpu":
            device = f"cuda:{ctx.local_rank}"
            wp.set_device(device)
        local_envs = cfg.num_envs // ctx.world_size
        # Rank-dependent seed: the ranks simulate different worlds and draw different action noise.
        local = dataclasses.replace(
            cfg, device=device, num_envs=local_envs, seed=rank_seed(cfg.seed, ctx.rank)
        ).resolved()
        runner, _ = build(local, log_dir)
        if a.resume is not None:
            if ctx.is_main:
                runner.load(a.resume, resume=True)
            else:
                load_training_state(runner, a.resume)
        attach(runner, ctx)  # after the resume: rank 0's networks and lr win
        if ctx.is_main:
            if a.resume is not None:
                print(f"resumed from {a.resume} at iteration {runner.iteration}")
            save_train_config(cfg, log_dir)
            print(
                f"training {cfg.stage}: {cfg.num_envs} envs on {ctx.world_size} ranks ({ctx.backend}, "
                f"{local_envs} each), {cfg.iterations} iterations -> {log_dir}"
            )
        train(runner, local, log_dir, ctx)
        if ctx.is_main:
            paths = runner.export(log_dir / "export")
            print("exported:", ", ".join(str(p) for p in paths.values()))
            print(f"training curves: {log_dir / 'training_curves.png'}")
        ok = True
    finally:
        teardown(synchronize=ok)


if __name__ == "__main__":
    main()
