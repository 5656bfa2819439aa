"""build_planner (helom/train/build.py) on Warp's CPU device: the tree's fields and presets reach the
Planner env and runner, one iteration trains, the export and the checkpoint load back the same policy."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch

from helom.envs.planner import REWARD_GROUPS, trained_friction_combine
from helom.envs.planner_train import load_frozen_policy
from helom.train.build import build_planner
from helom.train.config import train_config
from helom.train.presets import ABLATIONS
from kernels.planner_rewards import PLANNER_REWARD_TERMS

CONTROLLER = Path(__file__).resolve().parents[2] / "assets" / "checkpoints" / "controller" / "policy.pt"
COL = {name: k for k, name in enumerate(PLANNER_REWARD_TERMS)}
SMALL = ["num_envs=2", "seed=0", "runner.save_interval=1", "runner.num_steps_per_env=4"]
SMALL += ["runner.progress_bar=false", f'controller="{CONTROLLER}"']

pytestmark = pytest.mark.skipif(not CONTROLLER.is_file(), reason="committed controller policy missing")


@pytest.fixture(scope="module", autouse=True)
def _torch_threads():
    torch.set_num_threads(1)


def test_build_planner_trains_and_exports(tmp_path):
    cfg = train_config("planner", sets=[*SMALL, "env.friction_combine=average"]).resolved()
    runner, env = build_planner(cfg, tmp_path / "helom")
    assert runner.cfg.l2c2.enabled and env.cfg.use_curriculum and env.cfg.seed == 0
    assert env.cfg.friction_combine == "average" and env.friction_average == 1
    rec = runner.learn(1)[-1]
    assert "Loss/L_smooth" in rec and all(f"Train/mean_reward_{g}" in rec for g, _ in REWARD_GROUPS)
    assert all(v is None or math.isfinite(v) for v in rec.values())
    paths = runner.export(tmp_path / "helom" / "export")
    planner = load_frozen_policy(tmp_path / "helom")  # run folder -> export/policy.pt
    from_ckpt = load_frozen_policy(tmp_path / "helom" / "model_1.pt")
    assert planner.obs_dim == from_ckpt.obs_dim == 81 and planner.num_actions == 9
    assert paths["sidecar"].is_file() and planner.info["env"]["obs_layout"][-1] == ["controller_obs", 69]
    assert trained_friction_combine(planner) == "average"  # evaluations follow the training physics
    x = torch.randn(3, 81)
    torch.testing.assert_close(
        planner.module(x, x[:, None]), from_ckpt.module(x, x[:, None]), atol=1e-5, rtol=1e-5
    )


def test_build_planner_ablation_presets():
    cfg = train_config("planner", list(ABLATIONS), SMALL).resolved()
    runner, env = build_planner(cfg, None)
    assert runner.cfg.experiment_name == "planner_no_curriculum_no_turn_reward_no_phase_weights_no_smoothness"
    assert not runner.cfg.l2c2.enabled
    assert not env.reward.cfg.use_turn_reward and not env.reward.cfg.use_phase_weights
    assert (env.curriculum.level.numpy() == env.curriculum.cfg.nlevel - 1).all()
    rec = runner.learn(1)[-1]
    assert "Loss/L_smooth" not in rec
    assert (env.reward.terms_torch[:, COL["r_obj_turn"]] == 0).all()
    assert (env.curriculum.level.numpy() == env.curriculum.cfg.nlevel - 1).all()  # no curriculum updates


def test_build_planner_needs_a_resolved_tree_and_a_controller():
    with pytest.raises(ValueError, match=r"cfg.resolved\(\)"):
        build_planner(train_config("planner", sets=SMALL), None)
    with pytest.raises(ValueError, match="PlannerTrainConfig.controller"):
        build_planner(train_config("planner").resolved(), None)
