"""Which stage an exported policy belongs to, read from its JSON sidecar: a Controller (joint targets
for the robot) or a Planner (commands for a frozen Controller).

A planner passed where a controller is expected (or the other way round) otherwise fails much later,
as a matrix-shape error inside the first forward pass; these checks name the file and the field
instead. Runner checkpoints carry no sidecar environment and are not checked (their shapes are).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from helom.deploy.contract import SidecarError
from helom.deploy.sidecar import load_sidecar_json

ROLES = ("controller", "planner")
"""The two stages of the hierarchy."""

_MARK = {"planner": "action_to_command", "controller": "joint_names"}
"""The sidecar `env` field that only that stage's export writes (helom/envs/planner/stats.py and the
controller's helom.deploy sidecar), in the order they are looked for."""


def policy_role(info: Mapping[str, Any]) -> str | None:
    """The stage a sidecar's content declares: planner, controller, or None when it says neither (the
    info of a runner checkpoint, a sidecar written before these fields)."""
    env = info.get("env") if isinstance(info, Mapping) else None
    if not isinstance(env, Mapping):
        return None
    return next((role for role, field in _MARK.items() if field in env), None)


def require_role(info: Mapping[str, Any], where: str, role: str) -> None:
    """Raise SidecarError naming `where` (the sidecar file) when it declares the other stage."""
    if role not in ROLES:
        raise ValueError(f"helom/envs/roles.py: role {role!r} is not one of {ROLES}")
    found = policy_role(info)
    if found is not None and found != role:
        raise SidecarError(
            f"{where}: env.{_MARK[found]}: this is a {found} policy, where a {role} policy is expected"
        )


def require_obs_dim(info: Mapping[str, Any], where: str, obs_dim: int) -> None:
    """Raise SidecarError when the sidecar's policy.obs_dim is not the env's observation size."""
    declared = info.get("policy", {}).get("obs_dim") if isinstance(info, Mapping) else None
    if declared is not None and int(declared) != int(obs_dim):
        raise SidecarError(
            f"{where}: policy.obs_dim: the policy takes {int(declared)} observations, this env "
            f"gives {int(obs_dim)}"
        )


def require_file_role(policy: str | Path, role: str) -> None:
    """`require_role` on the sidecar beside an exported `policy` (.pt), when there is one."""
    sidecar = Path(policy).with_suffix(".json")
    if sidecar.is_file():
        require_role(load_sidecar_json(sidecar), str(sidecar), role)
