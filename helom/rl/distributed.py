"""Data-parallel training on torch.distributed: one process (rank) per GPU, or several on the CPU.

Launch with torchrun, which sets RANK / LOCAL_RANK / WORLD_SIZE / MASTER_ADDR / MASTER_PORT:

    NCCL_NVLS_ENABLE=0 torchrun --nproc_per_node=N scripts/train.py --device cuda --distributed ...
    torchrun --nproc_per_node=2 scripts/train.py --device cpu --distributed ...          # gloo

Every rank simulates its own share of the environments (its own env, seeded by `rank_seed`) and keeps a
full replica of the networks. What keeps the replicas identical:
  - parameters and buffers are broadcast from rank 0 once (`attach`), so all ranks start equal;
  - the gradients of the actor-critic and of the estimator are averaged over ranks before each
    optimizer step (after the average, clipping and Adam do the same float operations everywhere);
  - the KL that drives the adaptive learning rate is the mean over ranks, so every rank keeps the same lr;
  - the observation normalizers merge the batch moments of all ranks (exactly as if one process had seen
    every rank's samples), combined in rank order so that every rank computes the same bits.
Rank 0 alone writes TensorBoard, checkpoints, the training-curve PNG and the export; `Perf/steps_per_s`
and `Perf/total_env_steps` count the steps of all ranks. Train/*, Episode/*, Log/* and Loss/* are rank 0's
share (a uniform sample of the worlds). NVLink multicast (NVLS) stays off: `init_distributed` sets
NCCL_NVLS_ENABLE=0 unless the caller set it.
"""

from __future__ import annotations

import datetime
import os
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import torch
import torch.distributed as dist
from torch import nn

from .normalizer import EmpiricalNormalizer

TORCHRUN_VARS = ("RANK", "LOCAL_RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT")
SEED_STRIDE = 100_003
"""Rank r simulates with seed + r * SEED_STRIDE: far apart, so neighbouring user seeds never collide."""


def rank_seed(seed: int, rank: int) -> int:
    """Seed of rank `rank`'s env and RNG streams; rank 0 keeps `seed` (same worlds as a 1-process run)."""
    return int(seed) + int(rank) * SEED_STRIDE


def is_main() -> bool:
    """True on rank 0 of an initialized process group, and in a plain single-process run."""
    return not (dist.is_available() and dist.is_initialized()) or dist.get_rank() == 0


@dataclass
class DistributedContext:
    """This process's place in the job and the collectives the runner and PPO call."""

    rank: int
    local_rank: int
    world_size: int
    backend: str
    device: torch.device
    """Device of the tensors this rank's collectives use (cuda:<local_rank> for NCCL, cpu for gloo)."""

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    # --------------------------------------------------------------------------------- collectives
    def mean(self, x: torch.Tensor) -> torch.Tensor:
        """Scalar (or any tensor) all-reduced to its mean over ranks; a new tensor, `x` is untouched."""
        y = x.detach().clone()
        dist.all_reduce(y, op=dist.ReduceOp.SUM)
        return y.div_(self.world_size)

    @torch.no_grad()
    def average_gradients(self, params: Iterable[nn.Parameter]) -> None:
        """Replace each parameter's .grad by its mean over ranks (one all-reduce for all of them).

        A parameter without a gradient on this rank contributes zeros, so every rank issues the same
        collective and ends with the same gradients."""
        params = [p for p in params if p.requires_grad]
        if not params:
            return
        flat = torch.cat(
            [(p.grad if p.grad is not None else torch.zeros_like(p)).reshape(-1) for p in params]
        )
        dist.all_reduce(flat, op=dist.ReduceOp.SUM)
        flat.div_(self.world_size)
        offset = 0
        for p in params:
            g = flat[offset : offset + p.numel()].view_as(p)
            if p.grad is None:
                p.grad = g.clone()
            else:
                p.grad.copy_(g)
            offset += p.numel()

    @torch.no_grad()
    def broadcast_modules(self, *modules: nn.Module | None) -> None:
        """Overwrite every parameter and buffer with rank 0's (in place: optimizers keep their refs)."""
        for m in modules:
            if m is None:
                continue
            for t in [*m.parameters(), *m.buffers()]:
                dist.broadcast(t.data, src=0)

    def broadcast_float(self, x: float) -> float:
        """Rank 0's value of a Python float."""
        t = torch.tensor([x], dtype=torch.float64, device=self.device)
        dist.broadcast(t, src=0)
        return float(t.item())

    def agree(self, flag: bool) -> bool:
        """Rank 0's decision, for choices every rank must make alike (e.g. stop on a time budget)."""
        return self.broadcast_float(1.0 if flag else 0.0) != 0.0

    def gather_floats(self, values: list[float]) -> list[list[float]]:
        """[rank][i] of every rank's `values` (all ranks must pass the same number)."""
        t = torch.tensor(values, dtype=torch.float64, device=self.device)
        out = [torch.empty_like(t) for _ in range(self.world_size)]
        dist.all_gather(out, t)
        return [o.tolist() for o in out]

    def iteration_totals(self, steps: int, collection_time: float) -> tuple[int, float]:
        """(env steps summed over ranks, slowest rank's collection time) of one iteration."""
        rows = self.gather_floats([float(steps), collection_time])
        return int(sum(r[0] for r in rows)), max(r[1] for r in rows)

    @torch.no_grad()
    def update_normalizers(self, actor_critic: nn.Module, obs: dict[str, torch.Tensor]) -> None:
        """Distributed `ActorCritic.update_normalizers`: one all-gather of every key's batch moments."""
        if not getattr(actor_critic, "normalize_obs", False):
            return
        norms: dict[str, EmpiricalNormalizer] = dict(actor_critic.normalizers.items())
        keys = list(norms)
        local = []
        for k in keys:
            n, mean, m2 = EmpiricalNormalizer.batch_moments(obs[k].reshape(-1, norms[k].dim))
            local.append(
                torch.cat([torch.full((1,), float(n), dtype=torch.float64, device=mean.device), mean, m2])
            )
        flat = torch.cat(local).to(self.device)
        gathered = [torch.empty_like(flat) for _ in range(self.world_size)]
        dist.all_gather(gathered, flat)
        offset = 0
        for k in keys:
            d = norms[k].dim
            parts = [
                (g[offset], g[offset + 1 : offset + 1 + d], g[offset + 1 + d : offset + 1 + 2 * d])
                for g in gathered
            ]
            offset += 1 + 2 * d
            n, mean, m2 = combine_moments(parts)
            norms[k].update_moments(n, mean, m2)


def combine_moments(
    parts: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]],
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(count, mean, sum of squared deviations) of the union of batches, Chan's pairwise rule in list order.

    The order is fixed (rank order), so every rank gets bit-identical results from the same inputs."""
    n, mean, m2 = parts[0]
    n, mean, m2 = n.clone(), mean.clone(), m2.clone()
    for n_b, mean_b, m2_b in parts[1:]:
        tot = n + n_b
        safe = tot.clamp(min=1.0)  # both empty: stays (0, mean, m2) without a host sync
        delta = mean_b - mean
        mean = mean + delta * (n_b / safe)
        m2 = m2 + m2_b + delta**2 * (n * n_b / safe)
        n = tot
    return n, mean, m2


# ------------------------------------------------------------------------------------ process group
def init_distributed(device: str = "cpu", timeout_s: float = 1800.0) -> DistributedContext:
    """Join the process group torchrun set up: NCCL when `device` is a CUDA device, else gloo.

    device: "cpu" or "cuda"/"cuda:N" (the index is replaced by LOCAL_RANK: one GPU per rank).
    Raises RuntimeError naming the missing variables when not started by torchrun."""
    missing = [v for v in TORCHRUN_VARS if v not in os.environ]
    if missing:
        raise RuntimeError(
            f"--distributed needs the environment torchrun sets; missing {missing}. Launch with "
            "`torchrun --nproc_per_node=N scripts/train.py ... --distributed`"
        )
    rank, local_rank = int(os.environ["RANK"]), int(os.environ["LOCAL_RANK"])
    world_size = int(os.environ["WORLD_SIZE"])
    timeout = datetime.timedelta(seconds=timeout_s)
    if str(device).startswith("cuda"):
        n = torch.cuda.device_count()
        if local_rank >= n:
            raise RuntimeError(
                f"LOCAL_RANK {local_rank} has no GPU: this host shows {n} CUDA device(s); "
                "use --nproc_per_node <= the number of GPUs"
            )
        # NVLink multicast off: set before NCCL creates its communicators.
        os.environ.setdefault("NCCL_NVLS_ENABLE", "0")
        torch.cuda.set_device(local_rank)
        dev = torch.device("cuda", local_rank)
        dist.init_process_group("nccl", rank=rank, world_size=world_size, timeout=timeout, device_id=dev)
        backend = "nccl"
    else:
        dev = torch.device("cpu")
        dist.init_process_group("gloo", rank=rank, world_size=world_size, timeout=timeout)
        backend = "gloo"
    return DistributedContext(rank, local_rank, world_size, backend, dev)


def teardown(synchronize: bool = True) -> None:
    """Leave the process group (no-op when none was joined).

    synchronize: wait at a barrier first, so that no rank closes its connections while another is still
    finishing (rank 0 writes checkpoints and exports after the last collective; a peer that destroys its
    gloo group meanwhile can abort with "terminate called without an active exception"). Pass False on an
    error path, where the other ranks may never reach the barrier."""
    if not (dist.is_available() and dist.is_initialized()):
        return
    if synchronize:
        dist.barrier()
    dist.destroy_process_group()


# ------------------------------------------------------------------------------------------- runner
def attach(runner: Any, ctx: DistributedContext) -> None:
    """Make `runner` (an OnPolicyRunner) one rank of the job.

    Checks that every rank has the same number of envs (the gradient and KL means weight ranks equally),
    broadcasts rank 0's networks, normalizers and learning rate, and turns files and console output off
    on the other ranks. Call after building (and, on resume, loading) the runner and before `learn()`."""
    rows = ctx.gather_floats([float(runner.num_envs)])
    counts = [int(r[0]) for r in rows]
    if len(set(counts)) != 1:
        raise ValueError(f"distributed: every rank must simulate the same number of envs, got {counts}")
    alg = runner.alg
    ctx.broadcast_modules(alg.actor_critic, alg.estimator)
    alg.learning_rate = ctx.broadcast_float(alg.learning_rate)  # the setter updates the optimizer's groups
    runner.distributed = ctx
    alg.distributed = ctx
    if not ctx.is_main:
        runner.log_dir = None
        runner.cfg.progress_bar = False
        runner.cfg.log_every = 0


def load_training_state(runner: Any, path: str | os.PathLike) -> None:
    """Resume on a rank other than 0 from rank 0's checkpoint: networks, normalizers, optimizers, lr,
    iteration and step count. The env state and RNG streams in the file are rank 0's, so this rank keeps
    its own (its worlds restart: a multi-rank resume is not bit-exact)."""
    from .checkpoint_io import CheckpointError, load_checkpoint, unpack_metrics
    from .runner import CHECKPOINT_FORMAT

    ckpt = load_checkpoint(path, f"a {CHECKPOINT_FORMAT} training checkpoint")  # weights_only=True
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path}: not a {CHECKPOINT_FORMAT} checkpoint (no matching 'format' key)")
    runner.alg.load_state_dict(ckpt["alg"], load_optimizer=True)
    runner.iteration = int(ckpt["iteration"])
    runner.total_env_steps = int(ckpt["total_env_steps"])
    runner.metrics = unpack_metrics(ckpt.get("metrics"))
