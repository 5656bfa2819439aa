"""Loading frozen policies (the Planner's controller, trained planners for evaluation): TorchScript
exports of `OnPolicyRunner.export` with their JSON sidecar, or runner checkpoints.

The Planner's training set-up (its config tree, the Table I ablation presets, `build_planner`) is in
helom/train/.
"""

from __future__ import annotations

import json
import warnings
import zipfile
from pathlib import Path

import torch

from helom.deploy.sidecar import load_sidecar_json
from helom.envs.planner import FrozenPolicy
from helom.envs.roles import require_role
from helom.rl.checkpoint_io import load_checkpoint, model_obs_dims
from helom.rl.config import RunnerConfig, config_from_dict
from helom.rl.estimator import DreamWaQEstimator
from helom.rl.export import ExportedPolicy
from helom.rl.models import ActorCritic
from helom.rl.runner import CHECKPOINT_FORMAT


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


def load_frozen_policy(
    path: str | Path, device: str | torch.device = "cpu", role: str | None = None
) -> FrozenPolicy:
    """Load an exported TorchScript policy (with its JSON sidecar when present) or a runner checkpoint.

    Both give forward(obs (N, D), history (N, H, D)) -> actions (N, A) on raw observations; a
    checkpoint is turned into the same `ExportedPolicy` module the exporter would write.
    role: "controller" or "planner": a sidecar that declares the other stage raises SidecarError
    naming the file and the field (helom/envs/roles.py).
    """
    path = _resolve_policy_path(Path(path))
    device = torch.device(device)
    if _is_torchscript(path):
        sidecar_path = path.with_suffix(".json")
        info = load_sidecar_json(sidecar_path) if sidecar_path.is_file() else {}
        if role is not None:
            require_role(info, str(sidecar_path), role)
        with warnings.catch_warnings():
            # torch.jit is deprecated in favour of torch.export; TorchScript is what the exporter writes.
            warnings.simplefilter("ignore", DeprecationWarning)
            module = torch.jit.load(str(path), map_location=device).eval()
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
    obs_dims = model_obs_dims(cfg.model, sd, f"{path} (and {cfg_json.name})", env_part.get("obs_dims"))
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
