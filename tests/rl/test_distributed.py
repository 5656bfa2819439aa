"""torch.distributed training on 2 CPU processes (gloo, 127.0.0.1 only): the replicas stay bit-identical,
the normalizers merge both ranks' samples, rank 0 alone writes files, step counts cover both ranks."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as mp
from toy_env import PointMassEnv, shrink

from helom.rl import CriticConfig, OnPolicyRunner, controller_config, planner_config
from helom.rl.distributed import attach, combine_moments, init_distributed, rank_seed, teardown
from helom.rl.normalizer import EmpiricalNormalizer

REPO = Path(__file__).resolve().parents[2]
WORLD, NUM_ENVS, STEPS, ITERS = 2, 8, 8, 3
LOOPBACK_ENV = {"MASTER_ADDR": "127.0.0.1", "GLOO_SOCKET_IFNAME": "lo", "OMP_NUM_THREADS": "1"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _runner(stage: str, seed: int, log_dir: Path) -> OnPolicyRunner:
    if stage == "controller":
        cfg = shrink(controller_config(seed=seed))
        env = PointMassEnv(NUM_ENVS, seed=seed, max_episode_length=12)
    else:
        cfg = shrink(planner_config([CriticConfig("tracking"), CriticConfig("effort")], seed=seed))
        env = PointMassEnv(NUM_ENVS, seed=seed, observe_velocity=True, reward_groups=2, max_episode_length=12)
    cfg.num_steps_per_env = STEPS
    cfg.save_interval = 2
    return OnPolicyRunner(env, cfg, log_dir=log_dir)


def _weights(runner: OnPolicyRunner) -> dict[str, torch.Tensor]:
    out = {f"ac.{k}": v.clone() for k, v in runner.alg.actor_critic.state_dict().items()}
    if runner.alg.estimator is not None:
        out.update({f"est.{k}": v.clone() for k, v in runner.alg.estimator.state_dict().items()})
    return out


def _worker(rank: int, port: int, out: str) -> None:
    """One rank (torch.multiprocessing.spawn target): train both stages on the toy env, save the results."""
    os.environ.update(LOOPBACK_ENV)
    os.environ.update(RANK=str(rank), LOCAL_RANK=str(rank), WORLD_SIZE=str(WORLD), MASTER_PORT=str(port))
    torch.set_num_threads(1)
    ctx = init_distributed("cpu", timeout_s=120)
    results, ok = {}, False
    try:
        for stage in ("controller", "planner"):
            runner = _runner(stage, rank_seed(0, rank), Path(out) / f"{stage}_logs_rank{rank}")
            initial = _weights(runner)
            attach(runner, ctx)
            metrics = runner.learn(ITERS)
            adam = runner.alg.optimizer.state_dict()["state"]
            results[stage] = {
                "initial": initial,
                "final": _weights(runner),
                "adam": [adam[i]["exp_avg_sq"].clone() for i in sorted(adam)],
                "lr": runner.alg.learning_rate,
                "metrics": metrics,
                "env_p": runner.env.p.clone(),
            }
        ok = True
    finally:
        teardown(synchronize=ok)
    torch.save(results, Path(out) / f"rank{rank}.pt")


def test_two_ranks_stay_identical_and_rank0_alone_writes(tmp_path):
    mp.spawn(_worker, args=(_free_port(), str(tmp_path)), nprocs=WORLD, join=True)
    r0, r1 = (torch.load(tmp_path / f"rank{r}.pt", weights_only=False) for r in range(WORLD))
    samples = ITERS * STEPS * NUM_ENVS * WORLD
    for stage in ("controller", "planner"):
        a, b = r0[stage], r1[stage]
        # Different seeds build different networks; the broadcast at attach() makes them one.
        assert any(not torch.equal(a["initial"][k], b["initial"][k]) for k in a["initial"])
        diff = [k for k in a["final"] if not torch.equal(a["final"][k], b["final"][k])]
        assert not diff, f"{stage}: ranks ended with different weights/buffers: {diff}"
        assert any(not torch.equal(a["initial"][k], a["final"][k]) for k in a["final"]), "nothing trained"
        assert all(torch.equal(x, y) for x, y in zip(a["adam"], b["adam"], strict=True))
        assert a["lr"] == b["lr"]
        # Normalizers: identical on both ranks (inside "final") and fed by both ranks' samples.
        norm_keys = [k for k in a["final"] if k.startswith("ac.normalizers.") and k.endswith(".count")]
        assert norm_keys
        for k in norm_keys:
            assert a["final"][k].item() == samples, k
        # Rank-dependent env seeds: the ranks simulated different worlds.
        assert not torch.equal(a["env_p"], b["env_p"])
        # Step counts cover both ranks, on both ranks.
        steps = [m["Perf/total_env_steps"] for m in a["metrics"]]
        assert steps == [float((i + 1) * STEPS * NUM_ENVS * WORLD) for i in range(ITERS)]
        assert [m["Perf/total_env_steps"] for m in b["metrics"]] == steps
        # Files: rank 0 only (it was given a log dir of its own, as was rank 1).
        assert not (tmp_path / f"{stage}_logs_rank1").exists()
        logs = tmp_path / f"{stage}_logs_rank0"
        assert {"model_2.pt", "model_3.pt", "model_3.json", "training_curves.png"} <= {
            p.name for p in logs.iterdir()
        }
        resolved = json.loads((logs / "model_3.json").read_text())
        assert resolved["total_env_steps"] == samples
        assert resolved["distributed"] == {"world_size": 2, "backend": "gloo", "total_num_envs": 16}


def test_combine_moments_equals_one_normalizer_on_all_samples():
    g = torch.Generator().manual_seed(0)
    batches = [torch.randn(n, 5, generator=g) * 3 + 1 for n in (7, 0, 12)]
    whole = EmpiricalNormalizer(5)
    whole.update(torch.randn(4, 5, generator=g))
    merged = EmpiricalNormalizer(5)
    merged.load_state_dict(whole.state_dict())
    whole.update(torch.cat(batches))
    parts = []
    for x in batches:
        n, mean, m2 = EmpiricalNormalizer.batch_moments(x)
        parts.append((torch.tensor(float(n), dtype=torch.float64), mean, m2))
    merged.update_moments(*combine_moments(parts))
    assert merged.count.item() == whole.count.item() == 23
    torch.testing.assert_close(merged._mean64, whole._mean64, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(merged._m2, whole._m2, rtol=1e-12, atol=1e-12)


def test_train_script_controller_on_two_ranks(tmp_path):
    """The real ControllerEnv (Warp CPU device), 2 ranks x 2 envs, 1 iteration, launched by torchrun."""
    log_dir = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--standalone",  # rendezvous on a port the launcher picks itself (no free-port race)
        f"--nproc-per-node={WORLD}",
        "scripts/train.py",
        "--distributed",
        "--device=cpu",
        "--num-envs=4",
        "--iterations=1",
        "--steps-per-env=8",
        "--no-progress",
        f"--log-dir={log_dir}",
    ]
    env = {**os.environ, **LOOPBACK_ENV}
    proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert proc.stdout.count("training controller: 4 envs on 2 ranks (gloo, 2 each)") == 1, proc.stdout
    assert proc.stdout.count("it 1/1") == 1, "only rank 0 prints"
    names = {p.name for p in log_dir.iterdir()}
    assert {"model_1.pt", "model_1.json", "training_curves.png", "export"} <= names
    assert len([n for n in names if n.startswith("events.out.tfevents")]) == 1, names
    assert (log_dir / "export" / "policy.pt").is_file()
    resolved = json.loads((log_dir / "model_1.json").read_text())
    assert resolved["total_env_steps"] == 1 * 8 * 4
    assert resolved["env"]["num_envs"] == 2 and resolved["distributed"]["world_size"] == 2


def test_train_script_distributed_needs_torchrun(monkeypatch):
    sys.path.insert(0, str(REPO))
    try:
        from scripts.train import main
    finally:
        sys.path.remove(str(REPO))
    for v in ("RANK", "LOCAL_RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT"):
        monkeypatch.delenv(v, raising=False)
    with pytest.raises(SystemExit, match="missing.*RANK.*torchrun --nproc_per_node"):
        main(["--distributed", "--device", "cpu"])
