"""Where the committed checkpoints live, and the planner policy a figure runs (trained or untrained).

Layout under the checkpoint root (default assets/checkpoints): the controller of record
`ctrl_axes_p/export/policy.pt` (+ policy.json), `planner/` (HeLoM) and `planner_<ablation>/` for the
four Table I ablations, the folder names `helom.envs.planner_train.ablation_name` gives their training
runs, each holding `export/policy.pt` (a landed training run) or `policy.pt`. Each planner runs with the
controller its sidecar names.
"""

from __future__ import annotations

from pathlib import Path

import torch

from helom import ASSETS
from helom.envs.planner import PLANNER_OBS_LAYOUT, FrozenPolicy
from helom.figures.common import Skip, rel

CHECKPOINTS = ASSETS / "checkpoints"
CONTROLLER = CHECKPOINTS / "ctrl_axes_p" / "export" / "policy.pt"
"""The PD-trained controller of record: the one closest to every Table II row (docs/CONTROLLER_TRAINING.md),
HeLoM's planner's. Table II's PD column and the controller walk run it unless --controller is given."""
PLANNER_FOLDERS = {
    "helom": "planner",
    "no_curriculum": "planner_no_curriculum",
    "no_turn_reward": "planner_no_turn_reward",
    "no_phase_weights": "planner_no_phase_weights",
    "no_smoothness": "planner_no_smoothness",
    # named variants beyond the paper (helom.eval.push.VARIANTS)
    "tilt_penalty": "planner_tilt_penalty",
    "tilt_penalty_no_entropy_bonus": "planner_tilt_penalty_no_entropy_bonus",
    "tilt_penalty_no_entropy_bonus_disturb": "planner_tilt_penalty_no_entropy_bonus_disturb",
}
"""Table I key -> folder under the checkpoint root."""

PLANNER_OBS_DIM = sum(n for _, n in PLANNER_OBS_LAYOUT)
PLANNER_ACTIONS = 9
RANDOM = "random"


def planner_path(root: Path, key: str) -> Path:
    """Table I row `key`'s policy.pt: FOLDER/export/policy.pt (a training run landed by
    scripts/device/land_run.py) when there, else FOLDER/policy.pt (an export folder)."""
    folder = Path(root) / PLANNER_FOLDERS[key]
    landed = folder / "export" / "policy.pt"
    return landed if landed.is_file() else folder / "policy.pt"


def find_planner(root: Path, key: str) -> Path | None:
    """The planner checkpoint of Table I row `key`, or None when it is not there."""
    p = planner_path(root, key)
    return p if p.is_file() else None


class UntrainedPlanner(torch.nn.Module):
    """A freshly initialized (seeded) MLP with the exported planner signature: a stand-in that lets
    the scenario set-up, rollouts and renders run before a planner is trained. Never a result."""

    def __init__(self, obs_dim: int = PLANNER_OBS_DIM, num_actions: int = PLANNER_ACTIONS, seed: int = 0):
        super().__init__()
        g = torch.Generator().manual_seed(int(seed))
        self.net = torch.nn.Sequential(
            torch.nn.Linear(obs_dim, 64), torch.nn.ELU(), torch.nn.Linear(64, num_actions)
        )
        with torch.no_grad():
            for p in self.net.parameters():
                p.copy_(torch.randn(p.shape, generator=g) * (0.3 if p.ndim == 2 else 0.0))
        self.obs_dim, self.num_actions, self.history_length = obs_dim, num_actions, 1

    def forward(self, obs: torch.Tensor, history: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.net(obs))


def load_planner(spec: str | Path, device: str, seed: int = 0) -> FrozenPolicy:
    """`spec` = 'random' (UntrainedPlanner) or an export folder / policy.pt / checkpoint."""
    from helom.envs.planner_train import load_frozen_policy

    if str(spec) == RANDOM:
        module = UntrainedPlanner(seed=seed).to(device).eval()
        info = {"policy": {"untrained": True, "seed": int(seed)}}
        return FrozenPolicy(module, PLANNER_OBS_DIM, PLANNER_ACTIONS, 1, info, RANDOM)
    return load_frozen_policy(spec, device, "planner")


def planner_for_figures(spec: str | None, root: Path, device: str, seed: int) -> tuple[FrozenPolicy, str]:
    """The policy Figs. 3-5 run and a label for it; raises Skip when there is none."""
    if spec is None:
        found = find_planner(root, "helom")
        if found is None:
            raise Skip(
                f"no planner checkpoint at {rel(planner_path(root, 'helom'))} (the planner has not been "
                "trained yet); pass --planner PATH, or --planner random to check the set-up with an "
                "untrained policy"
            )
        spec = str(found)
    policy = load_planner(spec, device, seed)
    label = "UNTRAINED policy (set-up check, not a result)" if spec == RANDOM else f"planner {rel(spec)}"
    return policy, label


def controller_for(ctx, planner: FrozenPolicy) -> Path:
    """The frozen controller `planner` runs with: --controller when given, else the one it was trained
    on (its sidecar), else ctx.controller (the untrained stand-in, a sidecar naming none)."""
    from helom.envs.planner import trained_controller

    if ctx.controller_given:
        return ctx.controller
    return trained_controller(planner) or ctx.controller


def push_policies(ctx) -> tuple[FrozenPolicy, str, FrozenPolicy]:
    """(planner, its label, frozen controller) for the push figures; Skip when no planner."""
    from helom.envs.planner_train import load_frozen_policy

    planner, label = planner_for_figures(ctx.planner, ctx.checkpoints, ctx.device, ctx.seed)
    return planner, label, load_frozen_policy(controller_for(ctx, planner), ctx.device, "controller")


def planner_file(policy: FrozenPolicy) -> Path | None:
    """The file a planner was loaded from (None for the untrained stand-in)."""
    return None if policy.source == RANDOM else Path(policy.source)
