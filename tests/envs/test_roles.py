"""A planner where a controller is expected (and the other way round), a policy of the wrong
observation size and a missing policy file: each fails at once with the file and field named
(helom/envs/roles.py), in the library and through the scripts, and leaves nothing written."""

from __future__ import annotations

import json
from importlib import import_module

import pytest

from helom import REPO_ROOT
from helom.deploy.contract import SidecarError
from helom.envs.policy_driver import PolicyDriver
from helom.envs.roles import policy_role, require_role

PLANNER = REPO_ROOT / "assets/checkpoints/planner/export/policy.pt"
CONTROLLER = REPO_ROOT / "assets/checkpoints/ctrl_axes_p/export/policy.pt"
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")


def _info(policy):
    return json.loads(policy.with_suffix(".json").read_text())


def test_committed_sidecars_declare_their_stage():
    assert policy_role(_info(PLANNER)) == "planner"
    assert policy_role(_info(CONTROLLER)) == "controller"
    assert policy_role({"policy": {"checkpoint": "model_1.pt"}}) is None  # a checkpoint: not checked
    require_role({"policy": {}}, "x.json", "controller")  # nothing declared: no error
    with pytest.raises(ValueError, match="role 'robot'"):
        require_role(_info(PLANNER), "x.json", "robot")


def test_load_frozen_policy_names_the_wrong_stage():
    from helom.envs.planner_train import load_frozen_policy

    with pytest.raises(
        SidecarError, match=r"planner/export/policy.json: env.action_to_command: this is a planner"
    ):
        load_frozen_policy(PLANNER, role="controller")
    with pytest.raises(SidecarError, match=r"env.joint_names: this is a controller policy, where a planner"):
        load_frozen_policy(CONTROLLER, role="planner")
    assert load_frozen_policy(CONTROLLER, role="controller").num_actions == 18


def test_policy_driver_checks_stage_and_observation_size():
    with pytest.raises(SidecarError, match="env.action_to_command"):
        PolicyDriver(PLANNER, 2, 81, "cpu", role="controller")
    obs_dim = _info(CONTROLLER)["policy"]["obs_dim"]
    with pytest.raises(
        SidecarError, match=rf"policy.obs_dim: the policy takes {obs_dim} observations, this env gives 81"
    ):
        PolicyDriver(CONTROLLER, 2, 81, "cpu")
    assert PolicyDriver(CONTROLLER, 2, obs_dim, "cpu", role="controller").history_length >= 1


def test_eval_tracking_refuses_a_planner(capsys):
    with pytest.raises(SystemExit, match="this is a planner policy, where a controller policy is expected"):
        import_module("scripts.eval_tracking").main(
            ["--policy", str(PLANNER), "--device", "cpu", "--seconds", "1"]
        )


def test_eval_push_errors_write_nothing(tmp_path):
    eval_push = import_module("scripts.eval_push")
    missing = tmp_path / "nope" / "policy.pt"
    with pytest.raises(SystemExit, match="policy file not found"):
        eval_push.main(["--policy", str(missing), "--episodes", "1", "--device", "cpu"])
    assert not (tmp_path / "nope").exists()
    with pytest.raises(SystemExit, match="this is a controller policy, where a planner policy is expected"):
        eval_push.main(
            [
                "--policy",
                str(CONTROLLER),
                "--episodes",
                "1",
                "--device",
                "cpu",
                "--out",
                str(tmp_path / "e.json"),
            ]
        )
    assert not (tmp_path / "e.json").exists()


def test_train_refuses_a_planner_as_controller(tmp_path):
    argv = ["--device", "cpu", "--stage", "planner", "--controller", str(PLANNER), "--iterations", "0"]
    with pytest.raises(SystemExit, match="env.action_to_command: this is a planner policy"):
        import_module("scripts.train").main([*argv, "--num-envs", "2", "--log-dir", str(tmp_path / "run")])
    assert not (tmp_path / "run").exists()


def test_a_broken_sidecar_names_its_file_and_line(tmp_path):
    """load_frozen_policy and PolicyDriver read a sidecar as read_sidecar does (load_sidecar_json)."""
    import shutil

    from helom.envs.planner_train import load_frozen_policy

    policy = tmp_path / "policy.pt"
    shutil.copy(CONTROLLER, policy)
    policy.with_suffix(".json").write_text('{"env": {"joint_names": [}')
    for load in (lambda: load_frozen_policy(policy), lambda: PolicyDriver(policy, 2, 81, "cpu")):
        with pytest.raises(SidecarError, match=r"policy.json: not valid JSON \(line 1, column 26"):
            load()
