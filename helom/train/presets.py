"""Named presets: a few dotted-path assignments under one name, e.g. the ablations of the paper's Table I.

    scripts/train.py --stage planner --preset no_curriculum --preset no_smoothness ...

A preset is data (PATH=VALUE assignments on the stage's tree, helom/train/config.py), so the field it
switches has one default and the preset is the only other place that names it. scripts/train.py's old
ablation flags (--no-curriculum, ...) are aliases of these presets. Each applied preset appends
`_<name>` to runner.experiment_name: 'planner_no_curriculum_no_smoothness' names the run as the
figures expect (helom/figures/checkpoints.py).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from helom.train.config import TrainConfig


TILT_PENALTY_WEIGHT = -300.0
"""The `tilt_penalty` variant's r_obj_tilt weight (x dt; the table's is -10). Our choice, from the
it-2430 planner's evaluations (assets/checkpoints/planner/README.md): the table's weight costs -0.006
per step at a 10 deg tilt against a mean step reward of 0.21, so the 40 deg tilt reset is the only
signal, and it reaches the strike that started a tipping weakly (GAE's horizon, gamma 0.99 and lambda
0.95, is ~0.34 s; Fig. 4's 6 kg cylinder, replayed on the CPU, took 0.66 s from its first 5 deg to the
reset, through a 19 deg wobble that came back). The tipping is the tail of wobbles most pushes make (128
CPU episodes: the successes' objects peaked at a median 4.9 deg, 10.7 % of them past 10 deg), so a
dense penalty has signal in every episode: at this weight a 10 deg tilt costs 0.18 per step (about a
step's reward), the median peak 0.044, a 2 deg tilt 0.007; a wobble of 0.4 s around 10 deg costs
~2 of an episode's return of ~260."""


DISTURB_PROB = 0.5
"""The `disturb` variant's share of disturbed training episodes. Our choice, from the tilt-penalty run
without the entropy bonus (assets/checkpoints/planner_tilt_penalty_no_entropy_bonus/README.md): its
Table I rose to 96.0-96.6 % while its disturbed test fell to 86.6-88.2 % (its parent's 94.8 %), the
time-outs 11 -> 53-65 per 1000: the less noisy policy no longer recovers from the object being lifted
aside, an event its training episodes never hold. Half of them disturbed teaches the recovery and
keeps the plain pushes Table I scores as the other half."""


@dataclass(frozen=True)
class Preset:
    """One named set of assignments."""

    name: str
    """What --preset takes (and the suffix of runner.experiment_name)."""
    stage: str
    """The stage whose tree the assignments address."""
    sets: tuple[str, ...]
    """PATH=VALUE assignments, as `set_fields` takes them."""
    doc: str
    """What the preset changes, for --help and readers."""


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset(
            "no_curriculum",
            "planner",
            ("env.use_curriculum=false",),
            "Table I 'w/o curriculum': object targets drawn from the full range from the start",
        ),
        Preset(
            "no_turn_reward",
            "planner",
            ("env.rewards.use_turn_reward=false",),
            "Table I 'w/o Key reward': no r_obj_turn",
        ),
        Preset(
            "no_phase_weights",
            "planner",
            ("env.rewards.use_phase_weights=false",),
            "Table I 'w/o phase weights': lambda_turn = lambda_push = 1",
        ),
        Preset(
            "no_smoothness",
            "planner",
            ("runner.l2c2.enabled=false",),
            "Table I 'w/o smoothness': no L2C2 loss L_smooth",
        ),
        Preset(
            "tilt_penalty",
            "planner",
            (f"env.rewards.w_obj_tilt={TILT_PENALTY_WEIGHT}",),
            "a named variant, not the paper's method (issue 14): r_obj_tilt weighted "
            f"{TILT_PENALTY_WEIGHT:g} dt instead of the table's -10 dt",
        ),
        Preset(
            "no_entropy_bonus",
            "planner",
            ("runner.ppo.entropy_coef=0.0",),
            "a named variant's fine-tuning, not the paper's method (issue 14): no entropy bonus, so the "
            "action noise is free to shrink (assets/checkpoints/planner_tilt_penalty/continued_4080)",
        ),
        Preset(
            "disturb",
            "planner",
            (f"env.disturb_prob={DISTURB_PROB}",),
            "a named variant, not the paper's method (issue 14): the Fig. 5 disturbance in a share "
            f"{DISTURB_PROB:g} of the training episodes (PlannerEnvConfig.disturb_prob)",
        ),
    )
}
"""Every preset, in the order their names join runner.experiment_name."""

ABLATIONS: tuple[str, ...] = ("no_curriculum", "no_turn_reward", "no_phase_weights", "no_smoothness")
"""The presets that are the paper's Table I ablations (the others are our named variants)."""


def presets_for(stage: str) -> list[str]:
    """Names of the presets of `stage`."""
    return [name for name, p in PRESETS.items() if p.stage == stage]


def apply_presets(cfg: TrainConfig, names: list[str] | tuple[str, ...]) -> TrainConfig:
    """A copy of `cfg` with the named presets applied, in PRESETS order (so the experiment name does not
    depend on the order they were given in); a name given twice counts once. Raises ValueError for an
    unknown preset or one of another stage, listing those of `cfg`'s stage."""
    from helom.train.config import set_fields

    for name in names:
        p = PRESETS.get(name)
        if p is None or p.stage != cfg.stage:
            why = "unknown" if p is None else f"a preset of the {p.stage} stage"
            raise ValueError(
                f"--preset {name!r}: {why}; the {cfg.stage} stage has {presets_for(cfg.stage) or 'none'}"
            )
    for name in PRESETS:
        if name in names and name not in cfg.presets:
            cfg = set_fields(cfg, list(PRESETS[name].sets), what=f"--preset {name}")
            runner = dataclasses.replace(cfg.runner, experiment_name=f"{cfg.runner.experiment_name}_{name}")
            cfg = dataclasses.replace(cfg, runner=runner, presets=[*cfg.presets, name])
    return cfg
