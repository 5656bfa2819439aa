"""Planner training set-up: loading frozen policies, the Planner env and runner configs, `build_planner`.

`scripts/train.py --stage planner` calls `build_planner(device, num_envs, args, log_dir)`. The four
ablations of the paper's Table I map to switches:

    --no-curriculum     PlannerEnvConfig.use_curriculum = False       (targets from the full range)
    --no-turn-reward    PlannerRewardConfig.use_turn_reward = False   (no r_obj_turn: "w/o Key reward")
    --no-phase-weights  PlannerRewardConfig.use_phase_weights = False (lambda_turn = lambda_push = 1)
    --no-smoothness     L2C2Config.enabled = False                    (no L_smooth)

Critics (paper: "critics V_phi_i", not named): one per reward group of `helom.envs.planner.REWARD_GROUPS`,
each regressing the return of its group's weighted terms, advantages normalized per critic and
summed with weight 1 (our choice).
"""

from __future__ import annotations

import dataclasses
import json
import warnings
import zipfile
from pathlib import Path
from typing import Any

import torch

from helom.envs.planner import REWARD_GROUPS, FrozenPolicy, PlannerEnv, PlannerEnvConfig
from helom.rl.checkpoint_io import load_checkpoint
from helom.rl.config import CriticConfig, RunnerConfig, apply_overrides, config_from_dict, planner_config
from helom.rl.estimator import DreamWaQEstimator
from helom.rl.export import ExportedPolicy
from helom.rl.models import ActorCritic
from helom.rl.runner import CHECKPOINT_FORMAT, OnPolicyRunner

PLANNER_INIT_NOISE_STD = 0.5
"""Our choice: initial action std of the Planner in normalized action units (+-1 = the command
bounds); rsl_rl's 1.0 would put a third of the initial samples of every dimension beyond them."""

_GROUP_DESCRIPTIONS = {
    "interaction": "return of the foot-object interaction terms (r_foot_obj, r_foot_contact)",
    "goal": "return of the goal-directed object motion terms (r_obj_tar, r_obj_dir, r_obj_yaw, r_obj_turn)",
    "regularization_terminal": "return of the regularization terms (r_obj_tilt, r_action_rate, "
    "r_action_limits) and the terminal reward r_termination",
}


# ------------------------------------------------------------------------------------------------
# Frozen policies: TorchScript exports (`OnPolicyRunner.export`) or runner checkpoints.


def _is_torchscript(path: Path) -> bool:
    try:
        with zipfile.ZipFile(path) as z:
            return any(name.endswith("constants.pkl") or "/code/" in name for name in z.namelist())
    except zipfile.BadZipFile:
        return False


def _resolve_policy_path(path: Path) -> Path:
    """A directory means its policy.pt (or export/policy.pt, a run folder)."""
    if path.is_dir():
        for cand in (path / "policy.pt", path / "export" / "policy.pt"):
            if cand.is_file():
                return cand
        raise FileNotFoundError(f"{path}: no policy.pt (or export/policy.pt) in this folder")
    if not path.is_file():
        raise FileNotFoundError(f"{path}: policy file not found")
    return path


def load_frozen_policy(path: str | Path, device: str | torch.device = "cpu") -> FrozenPolicy:
    """Load an exported TorchScript policy (with its JSON sidecar when present) or a runner checkpoint.

    Both give forward(obs (N, D), history (N, H, D)) -> actions (N, A) on raw observations; a
    checkpoint is turned into the same `ExportedPolicy` module the exporter would write.
    """
    path = _resolve_policy_path(Path(path))
    device = torch.device(device)
    if _is_torchscript(path):
        with warnings.catch_warnings():
            # torch.jit is deprecated in favour of torch.export; TorchScript is what the exporter writes.
            warnings.simplefilter("ignore", DeprecationWarning)
            module = torch.jit.load(str(path), map_location=device).eval()
        sidecar_path = path.with_suffix(".json")
        info = json.loads(sidecar_path.read_text()) if sidecar_path.is_file() else {}
        pol = info.get("policy", {})
        inputs = pol.get("inputs", {})
        hist = inputs.get("history")
        try:
            obs_dim = int(pol["obs_dim"]) if "obs_dim" in pol else int(module.obs_dim)
            num_actions = int(pol["num_actions"]) if "num_actions" in pol else int(module.num_actions)
            history_length = int(hist[1]) if hist else int(module.history_length)
        except (AttributeError, RuntimeError) as e:
            raise ValueError(
                f"{path}: TorchScript module without a sidecar {sidecar_path.name} and without the "
                "obs_dim / num_actions / history_length attributes of helom.rl.export.ExportedPolicy"
            ) from e
        return FrozenPolicy(module, obs_dim, num_actions, history_length, info, str(path))
    return _policy_from_checkpoint(path, device)


def _policy_from_checkpoint(path: Path, device: torch.device) -> FrozenPolicy:
    ckpt = load_checkpoint(path, f"a TorchScript policy or a {CHECKPOINT_FORMAT} checkpoint")  # weights_only
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path}: neither a TorchScript policy nor a {CHECKPOINT_FORMAT} checkpoint")
    cfg = config_from_dict(RunnerConfig, ckpt["config"])
    sd = ckpt["alg"]["actor_critic"]
    cfg_json = path.with_suffix(".json")
    env_part = json.loads(cfg_json.read_text()).get("env", {}) if cfg_json.is_file() else {}
    obs_dims = {k: int(v) for k, v in env_part.get("obs_dims", {}).items()}
    for key in {cfg.model.actor_obs_key, *(c.obs_key for c in cfg.model.critics)}:
        if key not in obs_dims:
            mean = sd.get(f"normalizers.{key}.mean")
            if mean is None:
                raise ValueError(
                    f"{path}: obs size of {key!r} unknown (no {cfg_json.name} and no normalizer)"
                )
            obs_dims[key] = int(mean.shape[0])
    num_actions = int(env_part.get("num_actions", sd["actor.log_std"].shape[0]))
    estimator = None
    extra = 0
    if cfg.estimator.enabled:
        estimator = DreamWaQEstimator(cfg.estimator, obs_dims[cfg.model.actor_obs_key])
        estimator.load_state_dict(ckpt["alg"]["estimator"])
        extra = estimator.output_dim
    ac = ActorCritic(cfg.model, obs_dims, num_actions, extra)
    ac.load_state_dict(sd)
    module = ExportedPolicy(ac, estimator).to(device).eval()
    info = {
        "policy": {
            "obs_dim": module.obs_dim,
            "num_actions": num_actions,
            "checkpoint": str(path),
            "iteration": int(ckpt.get("iteration", 0)),
        }
    }
    return FrozenPolicy(module, module.obs_dim, num_actions, module.history_length, info, str(path))


# ------------------------------------------------------------------------------------------------
# Configs.


def planner_env_config(
    num_envs: int,
    device: str,
    seed: int = 0,
    *,
    no_curriculum: bool = False,
    no_turn_reward: bool = False,
    no_phase_weights: bool = False,
    **overrides: Any,
) -> PlannerEnvConfig:
    """Training env config with the env-side ablation switches applied."""
    base = PlannerEnvConfig(num_envs=num_envs, device=device, seed=seed)
    rewards = dataclasses.replace(
        base.rewards, use_turn_reward=not no_turn_reward, use_phase_weights=not no_phase_weights
    )
    return dataclasses.replace(base, rewards=rewards, use_curriculum=not no_curriculum, **overrides)


def planner_critics() -> list[CriticConfig]:
    """One critic per reward group (helom.envs.planner.REWARD_GROUPS), in the env's reward-column order."""
    return [
        CriticConfig(name=name, obs_key="critic", description=_GROUP_DESCRIPTIONS[name])
        for name, _ in REWARD_GROUPS
    ]


def planner_runner_config(
    seed: int = 1,
    *,
    no_smoothness: bool = False,
    experiment_name: str = "planner",
    **overrides: Any,
) -> RunnerConfig:
    """`planner_config` with our critics and initial noise; `no_smoothness` turns L2C2 off."""
    cfg = planner_config(critics=planner_critics(), seed=seed, experiment_name=experiment_name, **overrides)
    model = dataclasses.replace(cfg.model, init_noise_std=PLANNER_INIT_NOISE_STD)
    l2c2 = dataclasses.replace(cfg.l2c2, enabled=not no_smoothness)
    return dataclasses.replace(cfg, model=model, l2c2=l2c2)


def ablation_name(args: Any) -> str:
    """'planner' or 'planner_no_<switch>...' from the ablation flags of `args`."""
    flags = [
        f
        for f in ("no_curriculum", "no_turn_reward", "no_phase_weights", "no_smoothness")
        if getattr(args, f, False)
    ]
    return "_".join(["planner", *flags])


def build_planner(
    device: str, num_envs: int, args: Any, log_dir: str | Path | None
) -> tuple[OnPolicyRunner, PlannerEnv]:
    """PlannerEnv on the frozen controller `args.controller` + an OnPolicyRunner (scripts/train.py)."""
    if getattr(args, "controller", None) is None:
        raise ValueError("build_planner: --controller (exported controller policy or checkpoint) is required")
    seed = int(getattr(args, "seed", 1))
    controller = load_frozen_policy(args.controller, device)
    env_cfg = planner_env_config(
        num_envs,
        device,
        seed,
        no_curriculum=bool(getattr(args, "no_curriculum", False)),
        no_turn_reward=bool(getattr(args, "no_turn_reward", False)),
        no_phase_weights=bool(getattr(args, "no_phase_weights", False)),
    )
    env_cfg = apply_overrides(env_cfg, list(getattr(args, "env", None) or []), what="--env")
    env = PlannerEnv(env_cfg, controller)
    overrides: dict[str, Any] = {}
    for name, key in (("save_interval", "save_interval"), ("steps_per_env", "num_steps_per_env")):
        if getattr(args, name, None) is not None:
            overrides[key] = int(getattr(args, name))
    cfg = planner_runner_config(
        seed,
        no_smoothness=bool(getattr(args, "no_smoothness", False)),
        experiment_name=ablation_name(args),
        progress_bar=not bool(getattr(args, "no_progress", False)),
        **overrides,
    )
    runner = OnPolicyRunner(env, cfg, log_dir=log_dir, env_cfg=env.config_dict())
    return runner, env
