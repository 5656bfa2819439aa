"""On-policy runner: rollout loop, logging, checkpoints that resume exactly, export."""

from __future__ import annotations

import json
import math
import time
import warnings
from pathlib import Path
from typing import Any

import torch

from .checkpoint_io import CheckpointError, atomic_write, load_checkpoint, unpack_metrics
from .config import RunnerConfig, config_to_dict
from .curves import plot_training_curves, progress
from .env import VecEnv, check_env, check_obs
from .estimator import DreamWaQEstimator
from .history import ObservationHistory
from .models import ActorCritic
from .nonfinite import NONFINITE_STOP_FRACTION, NonfiniteGuard
from .ppo import PPO
from .rng import get_rng_state, set_rng_state, set_seed

CHECKPOINT_FORMAT = "helom.rl.checkpoint/1"


def _finite_or_nan(x: float) -> float | None:
    return x if math.isfinite(x) else None


_CONSOLE_OUTCOMES = (
    ("Log/success_rate", "success"),
    ("Log/final_distance_m", "dist_m"),
    ("Log/final_yaw_error_rad", "yaw_err"),
    ("Log/curriculum_level_y", "level_y"),
    ("Log/curriculum_level_yaw", "level_yaw"),
)
"""(metric key, console name) pairs shown on an iteration's line when the env logs them."""


class OnPolicyRunner:
    """Collects rollouts from a `VecEnv`, updates PPO (+ estimator), logs, checkpoints and exports.

    The same runner serves the Controller (estimator on) and the Planner (estimator off, L2C2 on, several
    critics, its own obs keys): everything is selected by `RunnerConfig`.
    """

    def __init__(
        self,
        env: VecEnv,
        cfg: RunnerConfig | None = None,
        log_dir: str | Path | None = None,
        env_cfg: dict[str, Any] | None = None,
    ) -> None:
        """env: the environment; cfg: training config; log_dir: TensorBoard/checkpoint folder (None: no
        files); env_cfg: the env's own config, written into the JSON beside each checkpoint."""
        self.cfg = cfg if cfg is not None else RunnerConfig()
        self.cfg.validate()
        self.env = env
        self.env_cfg = env_cfg
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.device = torch.device(env.device)
        self.num_envs = int(env.num_envs)
        mcfg, ecfg = self.cfg.model, self.cfg.estimator
        self.obs_keys = list(dict.fromkeys([mcfg.actor_obs_key, *(c.obs_key for c in mcfg.critics)]))
        if ecfg.enabled:
            self.obs_keys.append(ecfg.target_obs_key)
        check_env(env, self.obs_keys)
        if ecfg.enabled and env.obs_dims[ecfg.target_obs_key] != ecfg.velocity_dim:
            raise ValueError(
                f"EstimatorConfig.velocity_dim is {ecfg.velocity_dim} but "
                f"env.obs_dims[{ecfg.target_obs_key!r}] is {env.obs_dims[ecfg.target_obs_key]}"
            )

        set_seed(self.cfg.seed)
        obs = env.reset()
        check_obs(obs, env.obs_dims, self.num_envs, self.obs_keys)
        # Own buffers: the env's tensors may be views it overwrites at the next step.
        self._obs = {k: obs[k].detach().to(self.device, torch.float32).clone() for k in self.obs_keys}
        self.iteration = 0
        if self.cfg.check_for_nan:
            self._check_finite({f"obs[{k!r}]": v for k, v in self._obs.items()}, "env.reset()")

        estimator = None
        extra_dim = 0
        if ecfg.enabled:
            estimator = DreamWaQEstimator(ecfg, env.obs_dims[mcfg.actor_obs_key]).to(self.device)
            extra_dim = estimator.output_dim
        actor_critic = ActorCritic(mcfg, env.obs_dims, env.num_actions, extra_dim).to(self.device)
        self.alg = PPO(actor_critic, self.cfg.ppo, self.cfg.l2c2, estimator, ecfg, ecfg.target_obs_key)
        self.alg.init_storage(self.num_envs, self.cfg.num_steps_per_env, env.obs_dims, env.num_actions)
        self.obs_history: ObservationHistory | None = None
        if estimator is not None:
            self.obs_history = ObservationHistory(
                self.num_envs, ecfg.history_length, env.obs_dims[mcfg.actor_obs_key], self.device
            )
            self.obs_history.reset(self._obs[mcfg.actor_obs_key])

        self.total_env_steps = 0
        self.nonfinite_stop_fraction = NONFINITE_STOP_FRACTION
        """With check_for_nan: stop when more than this fraction of the worlds went NaN/Inf in one
        iteration; fewer are zeroed, ended, counted (Train/nonfinite_worlds) and training goes on."""
        self._ep_return = torch.zeros(self.num_envs, device=self.device)
        self._ep_length = torch.zeros(self.num_envs, device=self.device)
        self.metrics: list[dict[str, float | None]] = []
        """One dict of scalars per iteration (what TensorBoard and the training-curve PNG get)."""
        self._writer = None
        self.distributed = None
        """helom.rl.distributed.DistributedContext when this is one rank of a torch.distributed job
        (set by `distributed.attach`): step counts and throughput then cover all ranks."""

    # ------------------------------------------------------------------------------------------ training
    def learn(self, num_iterations: int | None = None) -> list[dict[str, float | None]]:
        """Run `num_iterations` (default cfg.max_iterations) iterations; returns their metrics."""
        n = self.cfg.max_iterations if num_iterations is None else num_iterations
        start, end = self.iteration, self.iteration + n
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            if self._writer is None:
                try:
                    from torch.utils.tensorboard import SummaryWriter

                    self._writer = SummaryWriter(log_dir=str(self.log_dir))
                except ImportError as e:
                    warnings.warn(f"TensorBoard logging off ({e})", stacklevel=2)
                    self._writer = False
        first = len(self.metrics)
        last_saved = -1
        bar = progress(range(start, end), self.cfg.progress_bar, self.cfg.experiment_name)
        for it in bar:
            t0 = time.perf_counter()
            roll = self._rollout(it)
            t1 = time.perf_counter()
            losses = self.alg.update()
            t2 = time.perf_counter()
            if self.cfg.check_for_nan:
                bad = [k for k, v in losses.items() if not math.isfinite(v)]
                if bad:
                    raise FloatingPointError(
                        f"OnPolicyRunner: non-finite loss(es) {bad} at iteration {it} "
                        f"({', '.join(f'{k}={losses[k]}' for k in bad)})"
                    )
            self.iteration = it + 1
            steps = self.num_envs * self.cfg.num_steps_per_env
            collection_time = t1 - t0
            if self.distributed is not None:
                steps, collection_time = self.distributed.iteration_totals(steps, collection_time)
            self.total_env_steps += steps
            rec: dict[str, float | None] = {"iteration": float(self.iteration)}
            rec.update({f"Loss/{k}": v for k, v in losses.items() if k != "learning_rate"})
            rec.update(roll)
            rec["Policy/learning_rate"] = losses["learning_rate"]
            rec["Policy/mean_noise_std"] = self.alg.actor_critic.actor.std.mean().item()
            rec["Perf/collection_time"] = collection_time
            rec["Perf/learn_time"] = t2 - t1
            rec["Perf/steps_per_s"] = steps / max(collection_time, 1e-9)
            rec["Perf/total_env_steps"] = float(self.total_env_steps)
            self.metrics.append(rec)
            self._write_scalars(rec)
            if self.cfg.log_every > 0 and (self.iteration % self.cfg.log_every == 0 or it == end - 1):
                bar.write(self._console_line(rec, end))
            if self.log_dir is not None and self.iteration % self.cfg.save_interval == 0:
                self.save(self.log_dir / f"model_{self.iteration}.pt")
                last_saved = self.iteration
        bar.close()
        if self.log_dir is not None:
            if last_saved != self.iteration and n > 0:
                self.save(self.log_dir / f"model_{self.iteration}.pt")
            self.plot_training_curves(self.log_dir / "training_curves.png")
            if self._writer:
                self._writer.flush()
        return self.metrics[first:]

    def _rollout(self, it: int) -> dict[str, float | None]:
        cfg, env, alg = self.cfg, self.env, self.alg
        a_key = cfg.model.actor_obs_key
        K = alg.actor_critic.num_critics
        dev = self.device
        reward_sum = torch.zeros(K, device=dev)
        done_return = torch.zeros((), device=dev)
        done_length = torch.zeros((), device=dev)
        done_count = torch.zeros((), device=dev)
        ep_terms: dict[str, list] = {}
        log_terms: dict[str, list] = {}
        ep_sums: dict[str, list[torch.Tensor]] = {}  # name -> [sum, count], summed on the device

        def accumulate(store: dict[str, list], name: str, value: Any) -> None:
            if isinstance(value, torch.Tensor):
                if value.numel() == 0:
                    return
                value = value.detach().float().mean().to(dev)
            entry = store.setdefault(name, [0.0, 0])
            entry[0] = entry[0] + value
            entry[1] += 1

        # NaN/Inf: checked on the device each step (no sync), read with the statistics below.
        guard = None
        if cfg.check_for_nan:
            guard = NonfiniteGuard(self.num_envs, dev, self.nonfinite_stop_fraction)
        with torch.inference_mode():
            for _ in range(cfg.num_steps_per_env):
                history = self.obs_history.get() if self.obs_history is not None else None
                actions = alg.act(self._obs, history)
                if guard is not None:
                    actions = guard.clean_actions(actions)
                obs, rewards, dones, extras = env.step(actions)
                for k in self.obs_keys:
                    self._obs[k].copy_(obs[k])
                rewards = rewards.to(dev)
                dones = dones.to(dev).bool()
                time_outs = extras.get("time_outs")
                time_outs = time_outs.to(dev).bool() if time_outs is not None else None
                if guard is not None:
                    rewards, dones, time_outs = guard.clean_step(
                        self._obs, rewards, dones, time_outs, extras.get("nonfinite")
                    )
                alg.process_env_step(rewards, dones, time_outs)
                if self.obs_history is not None:
                    self.obs_history.push(self._obs[a_key], dones)

                r = rewards.to(dev, torch.float32)
                r2 = r.unsqueeze(-1) if r.dim() == 1 else r
                reward_sum += r2.mean(0)
                d = dones.to(torch.float32)
                self._ep_return += r2.sum(-1)
                self._ep_length += 1.0
                done_return += (self._ep_return * d).sum()
                done_length += (self._ep_length * d).sum()
                done_count += d.sum()
                self._ep_return.mul_(1.0 - d)
                self._ep_length.mul_(1.0 - d)
                for name, v in extras.get("episode", {}).items():
                    accumulate(ep_terms, name, v)
                for name, (v_sum, v_count) in extras.get("episode_sums", {}).items():
                    entry = ep_sums.setdefault(
                        name, [torch.zeros((), device=dev), torch.zeros((), device=dev)]
                    )
                    entry[0] += v_sum.detach().to(dev, torch.float32)
                    entry[1] += v_count.detach().to(dev, torch.float32)
                for name, v in extras.get("log", {}).items():
                    accumulate(log_terms, name, v)
            alg.compute_returns(self._obs)

        T = cfg.num_steps_per_env
        # One host sync for all rollout statistics.
        names = ["Train/mean_reward", "Train/mean_episode_return", "Train/mean_episode_length"]
        vals = [
            reward_sum.sum() / T,
            done_return / done_count.clamp(min=1.0),
            done_length / done_count.clamp(min=1.0),
            done_count,
        ]
        if K > 1:
            for i, cname in enumerate(alg.actor_critic.critic_names):
                names.append(f"Train/mean_reward_{cname}")
                vals.append(reward_sum[i] / T)
        for prefix, store in (("Episode", ep_terms), ("Log", log_terms)):
            for name, (s, c) in store.items():
                names.append(f"{prefix}/{name}")
                vals.append(torch.as_tensor(s / c, dtype=torch.float32, device=dev))
        sum_names = list(ep_sums)
        for name in sum_names:
            names.append(f"Episode/{name}")
            vals.append(ep_sums[name][0] / ep_sums[name][1].clamp(min=1.0))
        vals += [ep_sums[name][1] for name in sum_names]  # counts last: they decide which are None
        guard_vals = guard.counts() if guard is not None else []
        vals += guard_vals
        floats = torch.stack([torch.as_tensor(v, dtype=torch.float32, device=dev) for v in vals]).tolist()
        if guard is not None:
            bad = guard.check(floats[len(floats) - len(guard_vals) :], f"iteration {it}")
            del floats[len(floats) - len(guard_vals) :]
            if "actions" in guard.flagged:
                alg.storage.nan_to_num_()  # the stored actions of those worlds (rare: a few rows)
        counts = floats[len(floats) - len(sum_names) :]
        del floats[len(floats) - len(sum_names) :]
        n_done = floats.pop(3)
        out: dict[str, float | None] = dict(zip(names, floats, strict=True))
        if guard is not None:
            out["Train/nonfinite_worlds"] = float(bad)
        if n_done == 0:
            out["Train/mean_episode_return"] = None
            out["Train/mean_episode_length"] = None
        for name, c in zip(sum_names, counts, strict=True):
            if c == 0:
                out[f"Episode/{name}"] = None
        return out

    def _check_finite(self, tensors: dict[str, torch.Tensor], where: str) -> None:
        """Raise if any value is NaN/Inf (one host sync): for one-off checks (the first observation);
        the rollout uses `NonfiniteGuard` (device-side, read once per iteration)."""
        flags = torch.stack([torch.isfinite(t).all() for t in tensors.values()])
        if bool(flags.all()):
            return
        bad = [name for name, ok in zip(tensors, flags.tolist(), strict=True) if not ok]
        t = tensors[bad[0]]
        rows = (~torch.isfinite(t)).reshape(t.shape[0], -1).any(-1) if t.dim() > 0 else None
        envs = rows.nonzero().flatten()[:8].tolist() if rows is not None else []
        raise FloatingPointError(
            f"OnPolicyRunner: non-finite values (NaN/Inf) in {', '.join(bad)} at {where}; "
            f"first affected env ids of {bad[0]}: {envs}"
        )

    # ------------------------------------------------------------------------------------------- logging
    def _write_scalars(self, rec: dict[str, float | None]) -> None:
        if not self._writer:
            return
        it = self.iteration
        for k, v in rec.items():
            if k == "iteration" or v is None or not math.isfinite(v):
                continue
            self._writer.add_scalar(k, v, it)

    def _console_line(self, rec: dict[str, float | None], end: int) -> str:
        def f(key: str, fmt: str = ".4g") -> str:
            v = rec.get(key)
            return "-" if v is None else format(v, fmt)

        parts = [
            f"it {self.iteration}/{end}",
            f"reward {f('Train/mean_reward')}",
            f"ep_return {f('Train/mean_episode_return')}",
            f"ep_len {f('Train/mean_episode_length', '.1f')}",
            f"surrogate {f('Loss/surrogate')}",
            f"value {f('Loss/value')}",
            f"entropy {f('Loss/entropy')}",
        ]
        if "Loss/L_smooth" in rec:
            parts.append(f"L_smooth {f('Loss/L_smooth')}")
        if "Loss/estimator_vel" in rec:
            parts.append(f"est_vel {f('Loss/estimator_vel')}")
        # task outcomes an env logs (the Planner's): on the console line, so that a run's ledger
        # (scripts/device/ledger.py reads these lines) carries them
        for key, name in _CONSOLE_OUTCOMES:
            if key in rec:
                parts.append(f"{name} {f(key, '.3g')}")
        if rec.get("Train/nonfinite_worlds"):
            parts.append(f"NaN/Inf worlds {f('Train/nonfinite_worlds', '.0f')}")
        # update_s: wall seconds of this iteration's PPO update (the rest of an iteration is collection,
        # whose rate is the steps/s): the ledger's mean_update_s says where a call's time went
        parts += [f"lr {f('Policy/learning_rate', '.2e')}", f"update_s {f('Perf/learn_time', '.3f')}"]
        parts.append(f"{f('Perf/steps_per_s', '.0f')} steps/s")
        return " | ".join(parts)

    def plot_training_curves(self, path: str | Path) -> Path | None:
        """Write a PNG of the training curves (helom/rl/curves.py); None before the first iteration."""
        title = f"{self.cfg.experiment_name}: {self.total_env_steps} env steps"
        return plot_training_curves(self.metrics, title, path)

    # --------------------------------------------------------------------------------------- checkpoints
    def resolved_config(self) -> dict[str, Any]:
        env = self.env
        out = {
            "runner": config_to_dict(self.cfg),
            "env": {
                "type": f"{type(env).__module__}.{type(env).__qualname__}",
                "num_envs": self.num_envs,
                "num_actions": int(env.num_actions),
                "obs_dims": {k: int(v) for k, v in env.obs_dims.items()},
                "dt": float(env.dt),
                "max_episode_length": int(env.max_episode_length),
                "device": str(self.device),
            },
            "env_cfg": self.env_cfg,
            "iteration": self.iteration,
            "total_env_steps": self.total_env_steps,
            "torch_version": torch.__version__,
        }
        if self.distributed is not None:  # env.num_envs above is this rank's share
            ws = self.distributed.world_size
            out["distributed"] = {
                "world_size": ws,
                "backend": self.distributed.backend,
                "total_num_envs": self.num_envs * ws,
            }
        return out

    def save(self, path: str | Path, infos: dict[str, Any] | None = None) -> Path:
        """Checkpoint everything needed to continue bit-identically; the resolved config goes to path.json."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        env_state = self.env.state_dict() if hasattr(self.env, "state_dict") else None
        # What the env has learned (e.g. curriculum levels): tiny, and kept by a light checkpoint,
        # which drops the per-world state above (scripts/device/light_checkpoint.py).
        progress = self.env.progress_state() if hasattr(self.env, "progress_state") else None
        state = {
            "format": CHECKPOINT_FORMAT,
            "iteration": self.iteration,
            "total_env_steps": self.total_env_steps,
            "alg": self.alg.state_dict(),
            "obs": {k: v.clone() for k, v in self._obs.items()},
            "obs_history": self.obs_history.state_dict() if self.obs_history is not None else None,
            "episode_state": {"return": self._ep_return.clone(), "length": self._ep_length.clone()},
            "env": env_state,
            "env_progress": progress,
            "rng": get_rng_state(),
            "config": config_to_dict(self.cfg),
            "metrics": self.metrics,
            "infos": infos,
        }
        atomic_write(path, lambda p: torch.save(state, p))
        cfg_path = path.with_suffix(".json")
        text = json.dumps(self.resolved_config(), indent=2, default=str)
        atomic_write(cfg_path, lambda p: p.write_text(text))
        return path

    def load(self, path: str | Path, resume: bool = True) -> dict[str, Any] | None:
        """Load a checkpoint. resume=True restores everything (optimizers, iteration, RNG, the env's state via
        env.load_state_dict when the env has it, current observations and history); resume=False only the
        networks, normalizers and estimator (evaluation, fine-tuning). Returns the saved `infos`."""
        path = Path(path)
        # On CPU: RNG states must stay CPU tensors; modules, optimizers and buffers copy to their device.
        ckpt = load_checkpoint(path, f"a {CHECKPOINT_FORMAT} training checkpoint")
        if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
            raise CheckpointError(f"{path}: not a {CHECKPOINT_FORMAT} checkpoint (no matching 'format' key)")
        self.alg.load_state_dict(ckpt["alg"], load_optimizer=resume)
        if not resume:
            return ckpt.get("infos")
        self.iteration = int(ckpt["iteration"])
        self.total_env_steps = int(ckpt["total_env_steps"])
        self.metrics = unpack_metrics(ckpt.get("metrics"))  # light copies pack them
        if ckpt["env"] is not None and hasattr(self.env, "load_state_dict"):
            self.env.load_state_dict(ckpt["env"])
            for k, v in ckpt["obs"].items():
                self._obs[k].copy_(v)
            if self.obs_history is not None:
                self.obs_history.load_state_dict(ckpt["obs_history"])
            self._ep_return.copy_(ckpt["episode_state"]["return"])
            self._ep_length.copy_(ckpt["episode_state"]["length"])
        else:
            progress = ckpt.get("env_progress")
            kept = progress is not None and hasattr(self.env, "load_progress_state")
            if kept:
                self.env.load_progress_state(progress)
            warnings.warn(
                f"{path}: env state not restored (a light checkpoint, or an env without state_dict): "
                "training continues from the env's current state"
                + (" and the checkpoint's curriculum progress" if kept else "")
                + ", so the resume is not bit-exact",
                stacklevel=2,
            )
        set_rng_state(ckpt["rng"])
        return ckpt.get("infos")

    # -------------------------------------------------------------------------------------------- export
    def get_inference_policy(self):
        """Callable (obs dict, raw history or None) -> deterministic actions, under inference mode."""

        def policy(obs: dict[str, torch.Tensor], history: torch.Tensor | None = None) -> torch.Tensor:
            with torch.inference_mode():
                return self.alg.act_inference(obs, history)

        return policy

    def export(
        self, directory: str | Path, env_info: dict[str, Any] | None = None, onnx: bool = True
    ) -> dict[str, Path]:
        """TorchScript (+ ONNX when available and `onnx`) policy and JSON sidecar into `directory`.

        env_info defaults to `env.export_info()` when the env has it."""
        from .export import export_policy

        if env_info is None and hasattr(self.env, "export_info"):
            env_info = self.env.export_info()
        return export_policy(
            self.alg.actor_critic,
            self.alg.estimator,
            directory,
            env_info=env_info,
            extra={"dt": float(self.env.dt), "iteration": self.iteration},
            onnx=onnx,
        )
