"""Where the PPO update's time goes (issue 13): one training run's networks and PPO settings, a rollout of
its size filled with synthetic data, the update timed as it is and with one change at a time.

    python scripts/bench_update.py assets/checkpoints/planner_no_phase_weights/model_light.pt \
        --device cuda --num-envs 16384 --profile --out $OUT/bench_update

The planner's update is 44 % of a 16384-env iteration on an H200 (0.48 s against 0.61 s of collection,
planner_no_phase_weights' ledger of 2026-12-25, docs/PERFORMANCE.md). No simulator is needed to time it:
the update reads only the rollout storage, so the storage is filled through PPO's own act() /
process_env_step() with random observations, rewards and dones, and `PPO.update()` is timed (device
synchronized at both ends) after `--warmup` untimed updates. The networks, normalizers, optimizer state,
learning rate and every PPO / L2C2 setting are the checkpoint's (its `config` and `alg`), so the shapes
and the work are the run's.

Variants (each a fresh copy of the checkpoint's PPO, one change each; `--variants` picks):
  baseline       as training runs it (since 2026-12-25: the learning rate on the device, fused Adam)
  host_lr        PPOConfig.lr_on_device off: rsl_rl's Python-float rate set from kl.item() after every
                 mini-batch, unfused Adam (the update before; what the host sync costs)
  bf16           the update under torch.autocast(bfloat16) (matrix products and activations in bf16)
  graph          PPOConfig.cuda_graph on (CUDA): each mini-batch step one replayed CUDA graph
                 (helom/rl/update_graph.py); the row's update_mode says whether it ran as one
  fixed_lr       schedule "fixed": no KL read back to the host per mini-batch (what that sync costs)
  no_l2c2        L2C2 off: the share of the smoothness loss's extra forward passes
  no_tf32        PPOConfig.tf32 off (CUDA): what TF32 buys
A variant is a measurement, not a setting: fixed_lr and no_l2c2 change the method, bf16 its numerics.
`--profile` adds torch.profiler's 25 most expensive operators of one baseline update (profile.txt).
Writes `--out`/bench_update.json (one row per variant: seconds per update, per mini-batch, share of
the baseline) and prints a table.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import json
import statistics
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from helom.rl import PPO, ActorCritic, RunnerConfig, config_from_dict  # noqa: E402
from helom.rl.checkpoint_io import CheckpointError, load_checkpoint, model_obs_dims  # noqa: E402

VARIANTS = ("baseline", "host_lr", "graph", "bf16", "fixed_lr", "no_l2c2", "no_tf32")


def load_run(path: Path) -> tuple[RunnerConfig, dict, dict[str, int], int]:
    """(runner config, alg state, obs dims, number of actions) of a training checkpoint."""
    ckpt = load_checkpoint(path)
    for field in ("config", "alg"):
        if field not in ckpt:
            raise CheckpointError(f"{path}: {field}: missing (not a helom training checkpoint)")
    cfg = config_from_dict(RunnerConfig, ckpt["config"])
    if cfg.estimator.enabled:
        raise CheckpointError(
            f"{path}: config.estimator.enabled: the controller's estimator is not benchmarked here"
        )
    state = ckpt["alg"]["actor_critic"]
    dims = model_obs_dims(cfg.model, state, str(path))
    return cfg, ckpt["alg"], dims, int(state["actor.log_std"].shape[0])


def make_ppo(
    cfg: RunnerConfig,
    alg_state: dict,
    dims: dict[str, int],
    num_actions: int,
    variant: str,
    num_envs: int,
    device: torch.device,
) -> PPO:
    """The checkpoint's PPO with one change (`variant`), its storage sized for num_envs."""
    ppo_cfg, l2c2 = copy.deepcopy(cfg.ppo), copy.deepcopy(cfg.l2c2)
    if variant == "fixed_lr":
        ppo_cfg.schedule = "fixed"
    elif variant == "host_lr":
        ppo_cfg.lr_on_device = False
    elif variant == "graph":
        ppo_cfg.cuda_graph = True
    elif variant == "no_l2c2":
        l2c2.enabled = False
    elif variant == "no_tf32":
        ppo_cfg.tf32 = False
    ac = ActorCritic(cfg.model, dims, num_actions).to(device)
    ppo = PPO(ac, ppo_cfg, l2c2)
    ppo.load_state_dict(copy.deepcopy(alg_state))
    ppo.init_storage(num_envs, cfg.num_steps_per_env, dims, num_actions)
    return ppo


@torch.no_grad()
def fill_rollout(ppo: PPO, dims: dict[str, int], num_envs: int, gen: torch.Generator) -> None:
    """One rollout of random observations, rewards (one column per critic) and 1 % dones (gen: on
    the PPO's device)."""
    device = ppo.device
    K = ppo.actor_critic.num_critics

    def rand(*shape: int) -> torch.Tensor:
        return torch.randn(*shape, generator=gen, device=device)

    for _ in range(ppo.storage.num_steps):
        obs = {k: rand(num_envs, d) for k, d in dims.items()}
        ppo.act(obs)
        dones = torch.rand(num_envs, generator=gen, device=device) < 0.01
        ppo.process_env_step(rand(num_envs, K) * 0.1, dones)
    ppo.compute_returns({k: rand(num_envs, d) for k, d in dims.items()})


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def time_update(
    ppo: PPO, dims: dict[str, int], num_envs: int, variant: str, repeats: int, warmup: int, seed: int
) -> list[float]:
    """Seconds of each timed PPO.update() (the rollout refilled, untimed, before each)."""
    gen = torch.Generator(device=ppo.device).manual_seed(seed)
    autocast = (
        torch.autocast(ppo.device.type, dtype=torch.bfloat16)
        if variant == "bf16"
        else contextlib.nullcontext()
    )
    seconds = []
    for i in range(warmup + repeats):
        fill_rollout(ppo, dims, num_envs, gen)
        _sync(ppo.device)
        t0 = time.perf_counter()
        with autocast:
            ppo.update()
        _sync(ppo.device)
        if i >= warmup:
            seconds.append(time.perf_counter() - t0)
    return seconds


def profile_update(ppo: PPO, dims: dict[str, int], num_envs: int, seed: int) -> str:
    """torch.profiler's table of one update, the 25 most expensive operators (device time on CUDA)."""
    from torch.profiler import ProfilerActivity, profile

    fill_rollout(ppo, dims, num_envs, torch.Generator(device=ppo.device).manual_seed(seed))
    activities = [ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if ppo.device.type == "cuda" else [])
    with profile(activities=activities) as prof:
        ppo.update()
        _sync(ppo.device)
    key = "self_device_time_total" if ppo.device.type == "cuda" else "self_cpu_time_total"
    return prof.key_averages().table(sort_by=key, row_limit=25)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", type=Path, help="a training checkpoint (model_light.pt or model_N.pt)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--num-envs", type=int, default=16384, help="rollout size: num_envs x num_steps_per_env")
    p.add_argument(
        "--variants", default=",".join(VARIANTS), help=f"comma-separated, of {', '.join(VARIANTS)}"
    )
    p.add_argument("--repeats", type=int, default=3, help="timed updates per variant")
    p.add_argument("--warmup", type=int, default=1, help="untimed updates first (allocator, kernels)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--profile", action="store_true", help="also write profile.txt of one baseline update")
    p.add_argument("--out", type=Path, default=None, help="folder for bench_update.json (and profile.txt)")
    a = p.parse_args(argv)
    variants = [v.strip() for v in a.variants.split(",") if v.strip()]
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown or not variants:
        p.error(f"--variants: unknown {unknown or '(none given)'}; choose from {', '.join(VARIANTS)}")
    if a.num_envs < 1 or a.repeats < 1 or a.warmup < 0:
        p.error("--num-envs and --repeats must be at least 1, --warmup at least 0")
    try:
        cfg, alg_state, dims, num_actions = load_run(a.checkpoint)
    except (CheckpointError, FileNotFoundError) as e:
        p.error(str(e))
    device = torch.device(a.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        p.error(f"--device {a.device}: this machine has no CUDA device")
    if a.profile and a.out is None:
        p.error("--profile writes profile.txt into --out: give --out")

    rows = []
    for v in variants:
        torch.manual_seed(a.seed)
        ppo = make_ppo(cfg, alg_state, dims, num_actions, v, a.num_envs, device)
        secs = time_update(ppo, dims, a.num_envs, v, a.repeats, a.warmup, a.seed)
        n_mb = ppo.cfg.num_learning_epochs * ppo.cfg.num_mini_batches
        rows.append(
            {
                "variant": v,
                "update_s": statistics.median(secs),
                "update_s_all": secs,
                "mini_batch_ms": 1e3 * statistics.median(secs) / n_mb,
                "mini_batches": n_mb,
                "update_mode": ppo.update_mode,
            }
        )
        del ppo
    base = next((r["update_s"] for r in rows if r["variant"] == "baseline"), None)
    for r in rows:
        r["of_baseline"] = r["update_s"] / base if base else None
    result = {
        "checkpoint": str(a.checkpoint),
        "device": torch.cuda.get_device_name(device) if device.type == "cuda" else "cpu",
        "torch": torch.__version__,
        "date": datetime.now(UTC).strftime("%Y-%m-%dT%H:%MZ"),
        "num_envs": a.num_envs,
        "num_steps_per_env": cfg.num_steps_per_env,
        "samples_per_mini_batch": a.num_envs * cfg.num_steps_per_env // cfg.ppo.num_mini_batches,
        "obs_dims": dims,
        "num_actions": num_actions,
        "critics": len(cfg.model.critics),
        "l2c2": cfg.l2c2.enabled,
        "tf32": cfg.ppo.tf32,
        "rows": rows,
    }
    print(
        f"PPO update, {a.num_envs} envs x {cfg.num_steps_per_env} steps on {result['device']} "
        f"(torch {torch.__version__}); median of {a.repeats}"
    )
    print(f"{'variant':<12} {'s / update':>11} {'ms / mini-batch':>16} {'of baseline':>12}")
    for r in rows:
        share = f"{r['of_baseline']:.2f}" if r["of_baseline"] is not None else "-"
        print(f"{r['variant']:<12} {r['update_s']:>11.4f} {r['mini_batch_ms']:>16.2f} {share:>12}")
    if a.out is not None:
        a.out.mkdir(parents=True, exist_ok=True)
        (a.out / "bench_update.json").write_text(json.dumps(result, indent=1) + "\n")
        if a.profile:
            torch.manual_seed(a.seed)
            ppo = make_ppo(cfg, alg_state, dims, num_actions, "baseline", a.num_envs, device)
            (a.out / "profile.txt").write_text(profile_update(ppo, dims, a.num_envs, a.seed) + "\n")
        print(f"results: {a.out / 'bench_update.json'}")


if __name__ == "__main__":
    main()
