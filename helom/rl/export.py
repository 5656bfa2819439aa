"""Deployment export: actor + estimator as one TorchScript module (ONNX too when available) + JSON sidecar.

The observation normalizer is folded into the first linear layers (actor input and every history frame of
the encoder input), so the exported module takes raw observations:
    action = module(obs_t (B, D), history (B, H, D))   history oldest first, history[:, -1] == obs_t.
Without an estimator the history input is accepted and ignored (pass e.g. obs_t.unsqueeze(1)), so
deployment code calls every HeLoM policy the same way. The action is the Gaussian mean (no sampling),
before the env's action scaling and clipping.
"""

from __future__ import annotations

import copy
import json
import math
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from .estimator import DreamWaQEstimator
from .models import ActorCritic
from .normalizer import EmpiricalNormalizer

SIDECAR_FORMAT = "helom.policy/1"

POLICY_IO = {
    "dtype": "float32",
    "history_order": "oldest first, history[:, -1] is obs; rows reset to the new obs on episode start",
    "output": "action mean a (deterministic), before the env's clip and scale (env.action_to_target)",
    "normalization": "folded into the first layers: feed raw observations",
}
"""The fixed facts of the exported module's inputs and output, in every sidecar's "policy" object
(docs/DEPLOY.md); `scripts/update_sidecar.py` writes them into sidecars exported before they existed."""
_ONNX_ERROR = getattr(torch.onnx, "OnnxExporterError", RuntimeError)


@torch.no_grad()
def fold_normalizer(linear: nn.Linear, scale: torch.Tensor, offset: torch.Tensor, start: int = 0) -> None:
    """Make linear(x) on raw x equal linear((x - offset) * scale) on columns start:start+len(scale)."""
    n = scale.numel()
    W = linear.weight[:, start : start + n]
    linear.bias -= W @ (offset * scale)
    W.mul_(scale)


class ExportedPolicy(nn.Module):
    """Deterministic HeLoM policy on raw observations: forward(obs, history) -> action."""

    # TorchScript constants (string annotations from `__future__` would hide typing.Final from it).
    __constants__ = [
        "has_estimator",
        "velocity_dim",
        "latent_dim",
        "obs_dim",
        "history_length",
        "num_actions",
    ]

    def __init__(self, actor_critic: ActorCritic, estimator: DreamWaQEstimator | None = None) -> None:
        super().__init__()
        ac = copy.deepcopy(actor_critic).cpu().eval()
        self.actor = ac.actor.mean_net
        self.obs_dim = ac.actor_obs_dim
        self.num_actions = ac.num_actions
        self.has_estimator = estimator is not None
        norm = ac.normalizers[ac.actor_obs_key]
        folded = isinstance(norm, EmpiricalNormalizer)
        if folded:
            scale, offset = norm.scale_and_offset()
            fold_normalizer(self.actor[0], scale, offset, start=0)
        if estimator is not None:
            est = copy.deepcopy(estimator).cpu().eval()
            self.encoder = est.encoder
            self.velocity_dim = est.velocity_dim
            self.latent_dim = est.latent_dim
            self.history_length = est.history_length
            if folded:
                H = est.history_length
                fold_normalizer(self.encoder[0], scale.repeat(H), offset.repeat(H), start=0)
        else:
            self.encoder = nn.Identity()
            self.velocity_dim = 0
            self.latent_dim = 0
            self.history_length = 1
        for p in self.parameters():
            p.requires_grad_(False)

    def forward(self, obs: torch.Tensor, history: torch.Tensor) -> torch.Tensor:
        if self.has_estimator:
            h = self.encoder(history.reshape(history.shape[0], -1))
            vz = h[:, : self.velocity_dim + self.latent_dim]
            return self.actor(torch.cat([obs, vz], dim=-1))
        return self.actor(obs)


def _dummy_inputs(policy: ExportedPolicy) -> tuple[torch.Tensor, torch.Tensor]:
    return torch.zeros(1, policy.obs_dim), torch.zeros(1, policy.history_length, policy.obs_dim)


def export_torchscript(policy: ExportedPolicy, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        # torch.jit is deprecated in favour of torch.export, but TorchScript is what C++/robot runtimes load.
        warnings.simplefilter("ignore", DeprecationWarning)
        scripted = torch.jit.script(policy)
        tmp = path.with_name(path.name + ".tmp")
        scripted.save(str(tmp))
    os.replace(tmp, path)
    return path


def export_onnx(
    policy: torch.nn.Module, path: str | Path, example: tuple[torch.Tensor, torch.Tensor] | None = None
) -> Path | None:
    """ONNX export (inputs "obs", "history"; output "actions") of an ExportedPolicy, or of a loaded
    TorchScript policy given `example` inputs; None with a warning when torch.onnx cannot run here (it
    needs the `onnx` package, a default dependency of this project)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            warnings.filterwarnings("ignore", message="no signature found")  # TorchScript input: expected
            torch.onnx.export(
                policy,
                example if example is not None else _dummy_inputs(policy),
                str(tmp),
                input_names=["obs", "history"],
                output_names=["actions"],
                dynamic_axes={"obs": {0: "batch"}, "history": {0: "batch"}, "actions": {0: "batch"}},
                opset_version=17,
                dynamo=False,
            )
    except (ImportError, RuntimeError, _ONNX_ERROR) as e:
        tmp.unlink(missing_ok=True)
        warnings.warn(f"ONNX export skipped ({type(e).__name__}: {e})", stacklevel=2)
        return None
    os.replace(tmp, path)
    return path


def _jsonable(value: Any, where: str) -> Any:
    if isinstance(value, torch.Tensor):
        return value.detach().cpu().tolist()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"sidecar{where}: keys must be str, got {k!r}")
            out[k] = _jsonable(v, f"{where}.{k}")
        return out
    if isinstance(value, list | tuple):
        return [_jsonable(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"sidecar{where}: non-finite float {value}")
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise TypeError(f"sidecar{where}: {type(value).__name__} is not JSON-serializable")


def sidecar_text(env_info: Mapping[str, Any] | None, policy_info: Mapping[str, Any] | None = None) -> str:
    """Validated JSON text of the sidecar (see `write_sidecar`)."""
    env_part = _jsonable(dict(env_info or {}), ".env")
    pol_part = _jsonable(dict(policy_info or {}), ".policy")
    layout = env_part.get("obs_layout")
    obs_dim = pol_part.get("obs_dim")
    if layout is not None:
        try:
            total = sum(int(size) for _, size in layout)
        except (TypeError, ValueError) as e:
            raise ValueError(f"sidecar.env.obs_layout must be a list of [name, size] pairs: {e}") from e
        if obs_dim is not None and total != obs_dim:
            raise ValueError(
                f"sidecar.env.obs_layout sizes add up to {total}, but the policy takes obs_dim={obs_dim}"
            )
    return json.dumps({"format": SIDECAR_FORMAT, "policy": pol_part, "env": env_part}, indent=2)


def write_sidecar(
    path: str | Path, env_info: Mapping[str, Any] | None, policy_info: Mapping[str, Any] | None = None
) -> Path:
    """Write the policy's JSON sidecar: {"format", "policy": policy_info, "env": env_info}.

    env_info comes from the env and should carry what deployment needs to build the inputs and apply the
    outputs, e.g. "obs_layout": [[name, size], ...] in order, "obs_scales": {name: scale or [..]},
    "joint_names", "default_joint_pos", "action_scale", "control_rate_hz" (or "dt"). Tensors and arrays
    become lists. When "obs_layout" is given, its sizes must add up to the policy's obs size.
    Nothing is written if validation fails.
    """
    text = sidecar_text(env_info, policy_info)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
    return path


def export_policy(
    actor_critic: ActorCritic,
    estimator: DreamWaQEstimator | None,
    directory: str | Path,
    env_info: Mapping[str, Any] | None = None,
    extra: Mapping[str, Any] | None = None,
    name: str = "policy",
    onnx: bool = True,
) -> dict[str, Path]:
    """Write <name>.pt (TorchScript), <name>.onnx (if possible and `onnx`) and <name>.json into directory."""
    directory = Path(directory)
    policy = ExportedPolicy(actor_critic, estimator)
    info: dict[str, Any] = {
        "torchscript": f"{name}.pt",
        "inputs": {
            "obs": ["batch", policy.obs_dim],
            "history": ["batch", policy.history_length, policy.obs_dim],
        },
        "uses_history": policy.has_estimator,
        "obs_key": actor_critic.actor_obs_key,
        "obs_dim": policy.obs_dim,
        "num_actions": policy.num_actions,
        **POLICY_IO,
    }
    if policy.has_estimator:
        info["estimator"] = {
            "type": "DreamWaQ",
            "history_length": policy.history_length,
            "velocity_dim": policy.velocity_dim,
            "latent_dim": policy.latent_dim,
        }
    if extra:
        info.update(extra)
    sidecar_text(env_info, info)  # validate before writing anything
    paths = {"torchscript": export_torchscript(policy, directory / f"{name}.pt")}
    onnx_path = export_onnx(policy, directory / f"{name}.onnx") if onnx else None
    if onnx_path is not None:
        paths["onnx"] = onnx_path
        info["onnx"] = onnx_path.name
    paths["sidecar"] = write_sidecar(directory / f"{name}.json", env_info, info)
    return paths
