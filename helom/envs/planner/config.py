"""Configuration of the Planner task: `PlannerEnvConfig`, the reward groups (one critic each), the
observation layout and the friction-combine rule."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

from helom import REPO_ROOT
from helom.envs.controller import ControllerEnvConfig
from helom.envs.planner.frozen_policy import FrozenPolicy
from helom.model.scene import OBJECT_CONAFFINITY, OBJECT_CONTYPE, SceneConfig, load_spec
from helom.objects import IrregularObject, ObjectRanges, add_irregular_to_spec
from kernels.curriculum import CurriculumConfig
from kernels.planner_rewards import PLANNER_TERMS, PlannerRewardConfig
from kernels.planner_termination import PlannerTerminationConfig
from kernels.reward_table import reward_groups
from kernels.rewards import TerminationConfig

REWARD_GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = reward_groups(PLANNER_TERMS)
"""Reward column k of the env = the weighted terms of group k (one critic each, package doc); the
groups are those of the entries of kernels.planner_rewards.PLANNER_TERMS, in order of appearance."""

PLANNER_OBS_LAYOUT = (
    ("p_object", 3),
    ("R_object", 3),
    ("p_object_cmd", 3),
    ("R_object_cmd", 3),
    ("controller_obs", 69),
)

FRICTION_COMBINE = ("max", "average")


@dataclass
class PlannerEnvConfig:
    """The Planner task: its worlds, the locomotion core under it, rewards, episodes, objects, placement."""

    num_envs: int = 64
    """Parallel environments (worlds)."""
    device: str = "cpu"
    """'cpu', 'cuda' or 'cuda:N'."""
    seed: int = 0
    """Seed of every Warp random stream (robot, object, target, curriculum)."""
    controller: ControllerEnvConfig = field(default_factory=ControllerEnvConfig)
    """The locomotion core's settings (domain randomization, initial joint noise, action mapping) and
    the command ranges the Planner's actions span (`commands`); num_envs, device, seed, nconmax and
    njmax are set by PlannerEnv, action_scale / action_clip come from the controller's sidecar when it
    has them, and the Controller task's own fields (rewards, termination, ...) are not used."""
    robot_fall: TerminationConfig = field(default_factory=lambda: TerminationConfig(max_episode_steps=2**30))
    """The robot has fallen (episode over, failure) below min_base_height or beyond max_gravity_xy
    (the Controller's thresholds); its time-out is unused (the Planner's 25 s applies)."""
    rewards: PlannerRewardConfig = field(default_factory=PlannerRewardConfig)
    """Planner reward table (weights, sigmas, ablation switches use_turn_reward / use_phase_weights)."""
    termination: PlannerTerminationConfig = field(default_factory=PlannerTerminationConfig)
    """Success band, tilt reset, 25 s episode."""
    curriculum: CurriculumConfig = field(default_factory=lambda: CurriculumConfig(min_episodes_per_world=1.0))
    """Target curriculum: 5 levels of y displacement and yaw, EMA of success (seed set by the env).
    Our choice (paper silent): a level moves only after one generation of episodes since its last
    change or since the env was built, and the staggered first episodes are not counted (both bias the
    EMA low: kernels/curriculum.py module doc)."""
    use_curriculum: bool = True
    """False: the paper's "w/o curriculum" ablation, every target from the full range."""
    objects: ObjectRanges = field(default_factory=ObjectRanges)
    """Object table ranges (defaults: the paper's), ground friction included."""
    friction_combine: str = "max"
    """How the object-ground contact's sliding friction follows from the two sampled coefficients:
    "max" (MuJoCo's rule for geoms of equal priority) or "average" (PhysX's default combine mode, so
    Isaac Gym's and the paper's): the object geoms get priority 1 and friction (mu_object + mu_ground)/2,
    which then also applies where the robot touches the object. The privileged observation keeps
    mu_object either way."""
    irregular_object: str | None = None
    """Folder of a cached irregular object (helom.objects.get_irregular): the scene's object is that
    mesh body instead of the box/cylinder; only its friction and the ground's are randomized."""
    disturb_prob: float = 0.0
    """A named variant's choice (`--preset disturb`; not the paper's method): the share of
    training episodes that meet the Fig. 5 disturbance (helom/envs/planner/disturb.py: once the object
    has covered 40 % of its start distance, or at 8 s, it is lifted 0.2-0.4 m aside and turned 20-45
    deg), drawn per episode at its reset. 0: no step disturbs (evaluations apply it themselves,
    `PlannerEnv.disturb_midway`)."""
    end_on_success: bool = False
    """End the episode at the first success (evaluation); False: hold until 25 s (module doc)."""
    workspace_size: float = 6.0
    """Side of the square workspace centred at the origin (m) that holds the object and the target."""
    workspace_margin: float = 0.3
    """Object centres and targets stay this far inside the workspace edge (m)."""
    target_x_max: float = 1.0
    """Our choice: |dx| <= f * target_x_max (m), f = (y level + 1) / nlevel (1 without curriculum)."""
    reach_gap: tuple[float, float] = (0.05, 0.30)
    """Our choice: gap (m) between the robot's front-most point and the object's near side at reset."""
    reach_lateral: tuple[float, float] = (-0.15, 0.15)
    """Our choice: lateral offset (m) of the object centre from the robot's heading line at reset."""
    drop_height: float = 0.002
    """The object starts this far above the ground (m), so it never starts in penetration."""
    nconmax: int = 48
    """Contacts per world (robot feet and links, object on the ground, feet on the object)."""
    njmax: int = 256
    """Constraint rows per world."""
    overflow_check_every: int = 50
    """Check the simulator's contact/constraint buffers every N steps (one host sync)."""
    log_stats: bool = True
    """Return success/outcome/curriculum statistics in extras (a few device reductions per step)."""
    stagger_episodes: bool = True
    """Our choice (as the Controller's): at reset(), start each env at a random step of its first episode.
    Episodes run their full 25 s unless the robot falls or the object tilts, so without it all of them
    end on the same step, every 1250 / 24 = 52 iterations: the return, the outcome statistics and the
    curriculum move in bursts and the adaptive learning rate collapses at each boundary (the HeLoM run
    of 2026-12-24, assets/checkpoints/planner/README.md). Success time and episode length still count
    from the episode's own start. Evaluations turn it off."""


def trained_friction_combine(policy: FrozenPolicy) -> str:
    """The `friction_combine` a planner was trained with (its sidecar; "max" for planners exported
    before the option existed, and for the untrained stand-in): evaluate it under the same physics."""
    return str(policy.info.get("env", {}).get("friction_combine", "max"))


def trained_controller(policy: FrozenPolicy) -> Path | None:
    """The frozen Controller a planner was trained on: its sidecar's env.controller.source (a relative
    path is the repository's, as scripts/device/land_run.py commits it), or None when the sidecar names
    none or the file is not here. A planner's actions are commands for that controller: evaluate it
    with the same one."""
    source = policy.info.get("env", {}).get("controller", {}).get("source")
    if not source:
        return None
    path = Path(source) if Path(source).is_absolute() else REPO_ROOT / source
    return path if path.is_file() else None


def friction_average(combine: str) -> int:
    """1 for "average", 0 for "max"; raises naming the field otherwise."""
    if combine not in FRICTION_COMBINE:
        raise ValueError(
            f"PlannerEnvConfig.friction_combine: {combine!r}, expected one of {FRICTION_COMBINE}"
        )
    return int(combine == "average")


def planner_scene(irregular_object: str | None, tmp: Path) -> tuple[SceneConfig, IrregularObject | None]:
    """Box/cylinder scene, or Daisy + the irregular mesh body named 'object' (its MJCF written to `tmp`)."""
    if irregular_object is None:
        return SceneConfig(with_object=True), None
    folder = Path(irregular_object)
    manifest = folder / "manifest.json"
    if not manifest.is_file():
        raise FileNotFoundError(
            f"PlannerEnvConfig.irregular_object: {manifest} not found (a helom.objects cache folder)"
        )
    irregular = IrregularObject(folder, json.loads(manifest.read_text()))
    base = SceneConfig(with_object=False)
    spec = load_spec(base.robot_xml)
    add_irregular_to_spec(
        spec,
        irregular,
        name="object",
        pos=(3.0, 0.0, 0.5 * float(irregular.size[2])),
        contype=OBJECT_CONTYPE,
        conaffinity=OBJECT_CONAFFINITY,
    )
    xml = tmp / "daisy_irregular.xml"
    xml.write_text(spec.to_xml())
    return replace(base, robot_xml=xml), irregular
