"""One configuration tree per training stage: `ControllerTrainConfig`, `PlannerTrainConfig`.

A tree holds the run (device, envs, iterations, seed, budget), the task's env config (`env`, the
dataclasses of helom/envs/controller.py or helom/envs/planner/config.py, composed where they live) and
the learner (`runner`, helom/rl/config.py: PPO at `runner.ppo`, networks at `runner.model`, the DreamWaQ
estimator at `runner.estimator`, L2C2 at `runner.l2c2`). Every default lives in these dataclasses and
in the two stage factories below; scripts/train.py's flags have none of their own.

    cfg = train_config("planner", presets=["no_curriculum"], sets=["runner.ppo.learning_rate=3e-4"])
    runner, env = build(cfg.resolved(), log_dir)             # helom/train/build.py

Any field is set by its dotted path (`set_fields`, scripts/train.py --set PATH=VALUE). A few fields are
derived by `resolved()` and cannot be set themselves: env.num_envs / env.device / env.seed and
runner.seed / runner.max_iterations come from the run's num_envs / device / seed / iterations, so the
seed has one source.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar

from helom.envs.controller import ControllerEnvConfig
from helom.envs.planner import REWARD_GROUPS, PlannerEnvConfig
from helom.rl.config import CriticConfig, RunnerConfig, apply_overrides, controller_config, planner_config
from helom.sim.actuator_config import ActuatorConfig

DEVICE_DEFAULTS = {"cpu": (48, 120), "cuda": (4096, 1500)}
"""(num_envs, iterations) by device kind when the run leaves them unset: CPU runs are smoke or
quickstart sized, CUDA runs the paper's."""

PLANNER_INIT_NOISE_STD = 0.5
"""Our choice: initial action std of the Planner in normalized action units (+-1 = the command
bounds); rsl_rl's 1.0 would put a third of the initial samples of every dimension beyond them."""

PLANNER_CRITIC_DESCRIPTIONS = {
    "interaction": "return of the foot-object interaction terms (r_foot_obj, r_foot_contact)",
    "goal": "return of the goal-directed object motion terms (r_obj_tar, r_obj_dir, r_obj_yaw, r_obj_turn)",
    "regularization_terminal": "return of the regularization terms (r_obj_tilt, r_action_rate, "
    "r_action_limits) and the terminal reward r_termination",
}
"""What each Planner critic estimates (saved with the run), by reward group."""

ALIASES = {"algorithm": "runner.ppo"}
"""Dotted-path shorthands: `algorithm.learning_rate` is `runner.ppo.learning_rate`."""


def planner_critics() -> list[CriticConfig]:
    """One critic per reward group (helom.envs.planner.REWARD_GROUPS), in the env's reward-column order.

    The paper names "critics V_phi_i" without saying which; each of ours regresses the return of its
    group's weighted terms, advantages normalized per critic and summed with weight 1 (our choice)."""
    return [
        CriticConfig(name=name, obs_key="critic", description=PLANNER_CRITIC_DESCRIPTIONS.get(name, name))
        for name, _ in REWARD_GROUPS
    ]


def planner_runner_config() -> RunnerConfig:
    """The Planner's learner: `planner_config` (L2C2 on, entropy 0.005) with our critics and initial noise."""
    cfg = planner_config(critics=planner_critics())
    return dataclasses.replace(
        cfg, model=dataclasses.replace(cfg.model, init_noise_std=PLANNER_INIT_NOISE_STD)
    )


@dataclass
class TrainConfig:
    """What a training run of either stage needs besides the env: the run itself and the learner."""

    stage: ClassVar[str] = ""
    """'controller' or 'planner' (the subclass)."""
    derived: ClassVar[dict[str, str]] = {
        "env.num_envs": "num_envs",
        "env.device": "device",
        "env.seed": "seed",
        "runner.seed": "seed",
        "runner.max_iterations": "iterations",
        "presets": "--preset NAME",
    }
    """Fields `resolved()` fills (or the CLI owns) -> what sets them instead."""

    device: str = "cpu"
    """'cpu', 'cuda' or 'cuda:N' (resolved to a Warp device name by `resolved()`)."""
    num_envs: int | None = None
    """Parallel environments in all (over all ranks of a distributed run); None: DEVICE_DEFAULTS."""
    iterations: int | None = None
    """PPO iterations this run trains (after a resume: this many more); None: DEVICE_DEFAULTS."""
    seed: int = 1
    """The run's one seed: the env's Warp streams and torch / numpy / random of the runner."""
    max_minutes: float | None = None
    """Stop with a checkpoint once this much wall time has passed, even before `iterations`."""
    snapshots: bool = False
    """Also export the policy at every checkpoint into <log-dir>/snapshots/it_<N>/ (tracking vs time)."""
    presets: list[str] = field(default_factory=list)
    """Named presets applied to this tree (helom/train/presets.py), in the order applied."""
    runner: RunnerConfig = field(default_factory=RunnerConfig)
    """The learner: runner loop, PPO (`runner.ppo`, alias `algorithm`), networks, estimator, L2C2."""

    @property
    def algorithm(self):
        """The PPO hyperparameters (`runner.ppo`)."""
        return self.runner.ppo

    def resolved(self) -> TrainConfig:
        """A copy with the device resolved, the device-kind defaults filled in and the derived fields
        (see `derived`) written; raises helom.sim.device.DeviceError for an unusable device."""
        from helom.sim.device import resolve_device

        device = resolve_device(self.device)
        kind = "cpu" if device == "cpu" else "cuda"
        num_envs = self.num_envs if self.num_envs is not None else DEVICE_DEFAULTS[kind][0]
        iterations = self.iterations if self.iterations is not None else DEVICE_DEFAULTS[kind][1]
        if num_envs < 1:
            raise ValueError(f"{type(self).__name__}.num_envs must be >= 1, got {num_envs}")
        if iterations < 0:
            raise ValueError(f"{type(self).__name__}.iterations must be >= 0, got {iterations}")
        out = copy.deepcopy(self)
        out.device, out.num_envs, out.iterations = device, num_envs, iterations
        out.env = dataclasses.replace(out.env, num_envs=num_envs, device=device, seed=self.seed)
        out.runner = dataclasses.replace(out.runner, seed=self.seed, max_iterations=iterations)
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form, with the stage (saved as <log-dir>/train_config.json)."""
        return {"stage": self.stage, **dataclasses.asdict(self)}


@dataclass
class ControllerTrainConfig(TrainConfig):
    """The Controller stage (paper III-C.1): velocity tracking with the DreamWaQ estimator."""

    stage: ClassVar[str] = "controller"
    env: ControllerEnvConfig = field(default_factory=ControllerEnvConfig)
    """The Controller task (helom/envs/controller.py)."""
    actuator: ActuatorConfig = field(default_factory=ActuatorConfig)
    """The actuator model simulated: PD (default), the measured-robot stand-in or an actuator network
    (the paper's stage 2; scripts/train.py --standin / --actuator-net set it)."""
    runner: RunnerConfig = field(default_factory=controller_config)
    """The learner: one critic, the DreamWaQ estimator on (helom.rl.config.controller_config)."""


@dataclass
class PlannerTrainConfig(TrainConfig):
    """The Planner stage (paper III-C.2): object pushing on top of a frozen Controller."""

    stage: ClassVar[str] = "planner"
    controller: str | None = None
    """The frozen controller: an exported policy.pt (or its folder, or a run folder) or a checkpoint."""
    env: PlannerEnvConfig = field(default_factory=PlannerEnvConfig)
    """The Planner task (helom/envs/planner/config.py)."""
    runner: RunnerConfig = field(default_factory=planner_runner_config)
    """The learner: one critic per reward group, L2C2 on, no estimator (planner_runner_config)."""


STAGES: dict[str, type[TrainConfig]] = {"controller": ControllerTrainConfig, "planner": PlannerTrainConfig}
"""Stage name -> its tree."""


def set_fields(cfg: TrainConfig, assignments: list[str], what: str = "--set") -> TrainConfig:
    """A copy of `cfg` with dotted-path assignments PATH=VALUE applied in order (VALUE as JSON, a bare
    word a string), e.g. "runner.save_interval=50", "env.rewards.sigma_xy=0.05", "algorithm.gamma=0.98".

    Raises ValueError naming the path and the fields that exist, or the type a value should have, and for
    a derived field what sets it."""
    items = []
    for item in assignments:
        path, sep, text = item.partition("=")
        head, dot, rest = path.partition(".")
        if head in ALIASES:
            path = ALIASES[head] + dot + rest
        if path in cfg.derived:
            raise ValueError(
                f"{what} {item!r}: {path} is set from {cfg.derived[path]} "
                f"(one source for the whole run); set that instead"
            )
        items.append(f"{path}{sep}{text}")
    return apply_overrides(cfg, items, what=what)


def train_config(
    stage: str, presets: list[str] | tuple[str, ...] = (), sets: list[str] | tuple[str, ...] = ()
) -> TrainConfig:
    """The stage's default tree with `presets` (helom/train/presets.py), then `sets` (PATH=VALUE) applied."""
    from helom.train.presets import apply_presets

    if stage not in STAGES:
        raise ValueError(f"stage {stage!r}: expected one of {sorted(STAGES)}")
    cfg = apply_presets(STAGES[stage](), presets)
    return set_fields(cfg, list(sets))
