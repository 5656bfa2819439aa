"""The config tree of each stage (helom/train/config.py): dotted-path setting, presets, derived fields,
and scripts/train.py's flags mapped onto it (no env is built here)."""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import pytest

from helom.envs.controller import ControllerEnvConfig
from helom.envs.planner import PlannerEnvConfig
from helom.train.config import (
    ControllerTrainConfig,
    PlannerTrainConfig,
    set_fields,
    train_config,
)
from helom.train.presets import ABLATIONS, DISTURB_PROB, PRESETS, TILT_PENALTY_WEIGHT

ROOT = Path(__file__).resolve().parents[2]


def _cli():
    spec = importlib.util.spec_from_file_location("helom_train_cli", ROOT / "scripts" / "train.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_dotted_paths_reach_every_part_of_the_tree():
    base = ControllerTrainConfig()
    cfg = set_fields(
        base,
        [
            "runner.save_interval=7",
            "algorithm.learning_rate=3e-4",  # alias of runner.ppo
            "runner.model.actor_hidden_dims=[64, 32]",
            "env.rewards.sigma_xy=0.05",
            "env.commands.vy_range=[-0.45, 0.45]",
            "seed=5",
            "max_minutes=2",
        ],
    )
    assert cfg.runner.save_interval == 7 and cfg.runner.ppo.learning_rate == 3e-4
    assert cfg.algorithm is cfg.runner.ppo
    assert cfg.runner.model.actor_hidden_dims == [64, 32]
    assert cfg.env.rewards.sigma_xy == 0.05 and cfg.env.commands.vy_range == (-0.45, 0.45)
    assert cfg.seed == 5 and cfg.max_minutes == 2.0 and isinstance(cfg.max_minutes, float)
    # the original is untouched, and so are the siblings of what was set
    assert base.runner.save_interval != 7 and base.env.rewards.sigma_xy != 0.05
    assert cfg.env.rewards.sigma_z == base.env.rewards.sigma_z
    assert cfg.runner.estimator.enabled  # the controller stage's learner default


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("runner.save_intervl=5", r"no field 'save_intervl' in RunnerConfig \(\[.*'save_interval'"),
        ("env.rewards.sigma_q=0.1", r"no field 'sigma_q' in ControllerRewardConfig"),
        ("bogus=1", r"no field 'bogus' in ControllerTrainConfig \(\[.*'runner'"),
        ("runner.save_interval=often", r"'runner.save_interval': expected int like the default 50"),
        ("runner.save_interval=2.5", "expected int"),
        ("runner.progress_bar=1", "expected bool"),
        ("algorithm.learning_rate=fast", r"'runner.ppo.learning_rate': expected float"),
        ("runner.ppo=1", "is a group"),
        ("max_minutes=soon", r"expected float \| None"),
        ("env.seed=3", "env.seed is set from seed"),
        ("runner.seed=3", "runner.seed is set from seed"),
        ("env.num_envs=3", "env.num_envs is set from num_envs"),
        ("runner.max_iterations=3", "set from iterations"),
        ("seed", "expected FIELD.SUBFIELD=VALUE"),
    ],
)
def test_bad_assignments_name_the_field(item, message):
    with pytest.raises(ValueError, match=message):
        set_fields(ControllerTrainConfig(), [item])


def test_presets_set_their_fields_and_name_the_run():
    plain = train_config("planner")
    assert plain.presets == [] and plain.runner.experiment_name == "planner"
    assert plain.env.use_curriculum and plain.runner.l2c2.enabled
    cfg = train_config("planner", ["no_smoothness", "no_curriculum"])  # order given does not matter
    assert cfg.presets == ["no_curriculum", "no_smoothness"]
    assert cfg.runner.experiment_name == "planner_no_curriculum_no_smoothness"
    assert not cfg.env.use_curriculum and not cfg.runner.l2c2.enabled
    assert cfg.env.rewards.use_turn_reward and cfg.env.rewards.use_phase_weights  # others untouched
    every = train_config("planner", list(PRESETS))
    assert not every.env.rewards.use_turn_reward and not every.env.rewards.use_phase_weights
    assert set(ABLATIONS) < set(PRESETS)
    # the named variant changes its one weight and nothing else of the tree
    tilt = train_config("planner", ["tilt_penalty"])
    assert tilt.env.rewards.w_obj_tilt == TILT_PENALTY_WEIGHT != plain.env.rewards.w_obj_tilt == -10.0
    assert tilt.runner.experiment_name == "planner_tilt_penalty"
    back = dataclasses.replace(tilt.env.rewards, w_obj_tilt=-10.0)
    assert back == plain.env.rewards and tilt.runner.ppo == plain.runner.ppo
    # the disturbed-training variant: half its episodes disturbed, the plain run none
    shaken = train_config("planner", ["disturb"])
    assert shaken.env.disturb_prob == DISTURB_PROB == 0.5 and plain.env.disturb_prob == 0.0
    assert shaken.runner.experiment_name == "planner_disturb"
    assert dataclasses.replace(shaken.env, disturb_prob=0.0) == plain.env
    # a later --set wins over a preset
    again = train_config("planner", ["no_smoothness"], ["runner.l2c2.enabled=true"])
    assert again.runner.l2c2.enabled and again.presets == ["no_smoothness"]


def test_preset_of_another_stage_is_an_error():
    with pytest.raises(ValueError, match=r"'no_curriculum': a preset of the planner stage; the controller"):
        train_config("controller", ["no_curriculum"])
    with pytest.raises(ValueError, match="'fast': unknown; the planner stage has"):
        train_config("planner", ["fast"])
    with pytest.raises(ValueError, match="--set 'presets=.*set from --preset NAME"):
        set_fields(PlannerTrainConfig(), ['presets=["no_curriculum"]'])


def test_resolved_fills_device_defaults_and_the_one_seed():
    cfg = train_config("planner", sets=["seed=7"]).resolved()
    assert (cfg.num_envs, cfg.iterations, cfg.device) == (48, 120, "cpu")
    assert cfg.env.seed == cfg.runner.seed == 7 and cfg.env.num_envs == 48
    assert cfg.runner.max_iterations == 120
    assert isinstance(cfg.env, PlannerEnvConfig)
    # the stage defaults: the planner's learner, the env dataclasses' own defaults otherwise
    assert [c.name for c in cfg.runner.model.critics] == ["interaction", "goal", "regularization_terminal"]
    assert cfg.runner.model.init_noise_std == 0.5 and cfg.runner.ppo.entropy_coef == 0.005
    assert cfg.env.rewards == PlannerEnvConfig().rewards
    ctl = ControllerTrainConfig(num_envs=3, iterations=0).resolved()
    assert (ctl.env.num_envs, ctl.env.seed, ctl.runner.seed) == (3, 1, 1)
    assert ctl.env.rewards == ControllerEnvConfig().rewards
    with pytest.raises(ValueError, match="num_envs must be >= 1"):
        ControllerTrainConfig(num_envs=0).resolved()


def test_cli_flags_are_shorthands_for_fields():
    cli = _cli()
    a = cli.parse_args(
        ["--stage", "planner", "--controller", "c.pt", "--num-envs", "8", "--seed", "3"]
        + [
            "--save-interval",
            "5",
            "--steps-per-env",
            "4",
            "--no-progress",
            "--no-turn-reward",
            "--preset",
            "no_smoothness",
        ]
        + ["--env", "friction_combine=average", "--set", "env.friction_combine=max", "--snapshots"]
    )
    cfg = cli.train_config_from_args(a)
    assert cfg.controller == "c.pt" and (cfg.num_envs, cfg.seed) == (8, 3)
    assert cfg.runner.save_interval == 5 and cfg.runner.num_steps_per_env == 4
    assert not cfg.runner.progress_bar and cfg.snapshots
    assert cfg.presets == ["no_turn_reward", "no_smoothness"]
    assert cfg.env.friction_combine == "max"  # --env and --set in the order given
    defaults = cli.train_config_from_args(cli.parse_args([]))
    assert defaults == ControllerTrainConfig()  # flags have no defaults of their own
    with pytest.raises(ValueError, match="no field 'friction_mix' in PlannerEnvConfig"):
        cli.train_config_from_args(cli.parse_args(["--stage", "planner", "--env", "friction_mix=1"]))
    with pytest.raises(SystemExit):  # argparse: the controller stage has no --controller
        cli.parse_args(["--controller", "c.pt"])


def test_actuator_model_is_part_of_the_controller_tree():
    """--standin / --actuator-net set ControllerTrainConfig.actuator (saved with the run); bad choices name
    the field; the planner tree has no actuator model."""
    cli = _cli()
    net = ROOT / "assets" / "actuator_nets" / "standin" / "actuator_net.npz"
    cfg = cli.train_config_from_args(cli.parse_args(["--actuator-net", str(net), "--acnet-joints", "all"]))
    assert (cfg.actuator.model, cfg.actuator.actuator_net, cfg.actuator.acnet_joints) == (
        "actuator_net",
        str(net),
        "all",
    )
    assert cfg.to_dict()["actuator"]["acnet_joints"] == "all"
    cfg = cli.train_config_from_args(
        cli.parse_args(["--standin", '{"latency_s": 0.02, "torque_speed": false}'])
    )
    assert cfg.actuator.model == "standin" and cfg.actuator.standin.latency_s == 0.02
    assert cfg.actuator.standin.torque_speed is False and cfg.actuator.standin.kp_scale == 1.0
    same = set_fields(
        ControllerTrainConfig(),
        ["actuator.model=standin", "actuator.standin.latency_s=0.02", "actuator.standin.torque_speed=false"],
    )
    assert same.actuator == cfg.actuator
    assert ControllerTrainConfig().actuator.model == "pd"
    with pytest.raises(ValueError, match="no field 'nope' in StandInConfig"):
        cli.train_config_from_args(cli.parse_args(["--standin", '{"nope": 1}']))
    with pytest.raises(ValueError, match="expected float"):
        set_fields(ControllerTrainConfig(), ["actuator.standin.latency_s=fast"])
    with pytest.raises(ValueError, match="no field 'actuator' in PlannerTrainConfig"):
        set_fields(PlannerTrainConfig(), ["actuator.model=standin"])

    from helom.sim.actuator_options import ActuatorModel

    for sets, message in [
        (
            ["actuator.model=spring"],
            r"actuator.model 'spring': expected one of \['pd', 'standin', 'actuator_net'\]",
        ),
        (["actuator.model=actuator_net"], "needs actuator.actuator_net"),
        (["actuator.actuator_net=x.npz"], "set actuator.model=actuator_net"),
        (
            ["actuator.model=actuator_net", "actuator.actuator_net=x.npz"],
            "actuator.actuator_net: .*no network",
        ),
        (["actuator.acnet_joints=legs"], "acnet_joints 'legs'"),
    ]:
        with pytest.raises(ValueError, match=message):
            ActuatorModel.from_config(set_fields(ControllerTrainConfig(), sets).actuator)
    model = ActuatorModel.from_config(cfg.actuator)
    assert model.standin == cfg.actuator.standin and model.actuator_net is None
