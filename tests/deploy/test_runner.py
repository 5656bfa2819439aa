"""helom.deploy: sidecar schema and validation, the plain-MuJoCo runner, and the exported trained policy."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch
from torch import nn

from helom import ASSETS, REPO_ROOT
from helom.deploy.observation import ObservationBuilder
from helom.deploy.runner import DeployedController, load_policy, run_episode
from helom.deploy.sidecar import (
    SIDECAR_FORMAT,
    Sidecar,
    SidecarError,
    build_sidecar_from_model,
    read_sidecar,
    write_sidecar,
)
from helom.model.scene import SceneConfig, build_scene

TRAINED_POLICY = ASSETS / "checkpoints" / "controller" / "policy.pt"
H = 11


@pytest.fixture(scope="module")
def mjm():
    return build_scene(SceneConfig(with_object=False))


@pytest.fixture(scope="module")
def sidecar(mjm) -> Sidecar:
    return build_sidecar_from_model(mjm, None, action_scale=0.25, action_clip=0.08, history_length=H)


class TinyPolicy(nn.Module):
    """Random-weight stand-in with the exported signature; uses o_t and the whole history."""

    def __init__(self, obs_dim: int, history_length: int, num_actions: int) -> None:
        super().__init__()
        torch.manual_seed(0)
        self.obs_net = nn.Linear(obs_dim, num_actions)
        self.hist_net = nn.Linear(history_length * obs_dim, num_actions)

    def forward(self, obs: torch.Tensor, history: torch.Tensor) -> torch.Tensor:
        h = history.reshape(history.shape[0], -1)
        return 0.5 * torch.tanh(self.obs_net(obs) + self.hist_net(h))


class Recorder:
    """Wraps a policy and keeps copies of the inputs it was called with."""

    def __init__(self, module):
        self.module = module
        self.calls: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def __call__(self, obs, history):
        out = self.module(obs, history)
        self.calls.append((obs.numpy().copy(), history.numpy().copy(), out.numpy().copy()))
        return out


@pytest.fixture()
def scripted(tmp_path, sidecar) -> Path:
    path = tmp_path / "policy.pt"
    torch.jit.script(TinyPolicy(sidecar.obs_dim, H, sidecar.num_joints)).save(str(path))
    write_sidecar(tmp_path / "policy.json", sidecar, {"obs_dim": sidecar.obs_dim})
    return path


def home_data(mjm) -> mujoco.MjData:
    d = mujoco.MjData(mjm)
    mujoco.mj_resetDataKeyframe(mjm, d, mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_KEY, "home"))
    return d


# ---- sidecar ------------------------------------------------------------------------------------


def test_sidecar_from_model_and_roundtrip(tmp_path, mjm, sidecar):
    assert sidecar.obs_dim == 69 and sidecar.num_joints == 18
    assert sidecar.joint_names[0] == "L1_J1_base" and sidecar.base_joint == "root"
    assert (sidecar.control_rate_hz, sidecar.physics_substeps, sidecar.physics_dt) == (50.0, 4, 0.005)
    assert (sidecar.kp, sidecar.kd) == (100.0, 2.0)
    home = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_KEY, "home")
    np.testing.assert_allclose(sidecar.default_joint_pos, mjm.key_ctrl[home])  # actuators are in joint order
    scales = {t.name: t.scale for t in sidecar.observation}
    assert scales == {
        "base_ang_vel": 0.25,
        "projected_gravity": 1.0,
        "joint_pos": 1.0,
        "joint_vel": 0.05,
        "last_action": 1.0,
        "command": 1.0,
    }
    # front feet ahead of the base, left at +y, right at -y, symmetric
    cmd = np.array(sidecar.command_default)
    assert (cmd[:3] == 0).all() and cmd[3] > 0.3 and cmd[4] > 0.1 and cmd[6] > 0.3
    np.testing.assert_allclose(cmd[6:9], cmd[3:6] * [1, -1, 1], atol=1e-6)

    path = write_sidecar(tmp_path / "p.json", sidecar, {"obs_dim": 69, "note": "x"})
    back = read_sidecar(path)
    assert back == sidecar and back.policy == {"obs_dim": 69, "note": "x"}
    raw = json.loads(path.read_text())
    assert raw["format"] == SIDECAR_FORMAT and raw["env"]["obs_layout"][0] == ["base_ang_vel", 3]


def test_sidecar_obs_scale_vector_and_mapping(mjm):
    vec = np.ones(69, np.float32)
    vec[6:24] = np.linspace(0.5, 1.5, 18)  # per-element joint_pos scales survive
    sc = build_sidecar_from_model(mjm, vec, 0.25, 10.0)
    np.testing.assert_allclose(sc.obs_scale_vector(), vec)
    sc2 = build_sidecar_from_model(mjm, {"joint_vel": 0.1}, [0.2] * 18, 10.0)
    assert sc2.obs_scale_vector()[24] == np.float32(0.1) and sc2.action_scale == 0.2
    with pytest.raises(SidecarError, match="unknown terms"):
        build_sidecar_from_model(mjm, {"joint_velocity": 0.1}, 0.25, 10.0)
    with pytest.raises(SidecarError, match="control_rate_hz"):
        build_sidecar_from_model(mjm, None, 0.25, 10.0, control_rate_hz=30.0)


def _mutations():
    def drop(key):
        return lambda env, pol: env.pop(key)

    def put(key, value):
        return lambda env, pol: env.__setitem__(key, value)

    def term(i, key, value):
        return lambda env, pol: env["observation"][i].__setitem__(key, value)

    return [
        ("missing kp", drop("kp"), "env.kp: missing"),
        ("missing observation", drop("observation"), "env.observation: missing"),
        (
            "short defaults",
            put("default_joint_pos", [0.0] * 17),
            "env.default_joint_pos: expected a list of 18",
        ),
        ("bad number", put("action_clip", "10"), "env.action_clip: expected a finite number"),
        ("bool int", put("physics_substeps", True), "env.physics_substeps: expected an integer"),
        ("nan entry", put("command_default", [0.0] * 8 + [float("nan")]), "env.command_default[8]"),
        ("history 0", put("history_length", 0), "env.history_length: expected an integer >= 1"),
        ("rate mismatch", put("control_rate_hz", 40.0), "env.control_rate_hz: 40.0 Hz does not match"),
        ("history input", put("history_input", "stacked"), "env.history_input: expected one of"),
        ("joint names type", put("joint_names", "L1"), "env.joint_names: expected a non-empty list"),
        ("unknown term", term(0, "name", "base_lin_vel"), "env.observation[0].name: unknown term"),
        ("term size", term(2, "size", 12), "env.observation[2].size: term 'joint_pos' has 18"),
        ("scale length", term(3, "scale", [0.05] * 17), "env.observation[3].scale: expected a list of 18"),
        ("layout", put("obs_layout", [["a", 69]]), "env.obs_layout"),
        ("policy obs_dim", lambda env, pol: pol.__setitem__("obs_dim", 70), "policy.obs_dim is 70"),
        (
            "policy history",
            lambda env, pol: pol.__setitem__("estimator", {"history_length": 5}),
            "policy.estimator.history_length is 5",
        ),
        # the contract's stated meanings (helom.deploy.contract) must be the implemented ones
        ("term frame", term(0, "frame", "world"), "env.observation[0].frame: 'world' is not what"),
        ("term unit", term(3, "unit", "deg/s"), "env.observation[3].unit: 'deg/s' is not what"),
        ("action formula", put("action_to_target", "q = a"), "env.action_to_target: 'q = a' is not what"),
        ("base frame", put("base_frame", "world"), "env.base_frame: 'world' is not what"),
        (
            "command terms",
            lambda env, pol: env["command_terms"][0].__setitem__("frame", "world"),
            "env.command_terms[0].frame",
        ),
        ("command terms order", put("command_terms", []), "env.command_terms: expected 9 entries"),
        (
            "commanded feet",
            put("commanded_feet", ["L1_foot", "L9_foot"]),
            "env.commanded_feet: expected 2 of",
        ),
        (
            "start quat",
            lambda env, pol: env["start"].__setitem__("base_quat", [1.0, 1.0, 0.0, 0.0]),
            "env.start.base_quat: not a unit quaternion",
        ),
        (
            "start joints",
            lambda env, pol: env["start"].__setitem__("joint_pos", [0.0] * 17),
            "env.start.joint_pos: expected a list of 18 numbers",
        ),
        (
            "start history",
            lambda env, pol: env["start"].__setitem__("history", "zeros"),
            "env.start.history: 'zeros' is not what",
        ),
    ]


@pytest.mark.parametrize("case", _mutations(), ids=lambda c: c[0])
def test_bad_sidecars_raise_naming_file_and_field(tmp_path, sidecar, case):
    _, mutate, message = case
    env, pol = sidecar.env_info(), {"obs_dim": 69}
    mutate(env, pol)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"format": SIDECAR_FORMAT, "policy": pol, "env": env}))
    with pytest.raises(SidecarError) as err:
        read_sidecar(path)
    assert str(path) in str(err.value) and message in str(err.value), str(err.value)


def test_contract_fields_and_older_sidecars(tmp_path, mjm, sidecar):
    env = sidecar.env_info()
    assert env["commanded_feet"] == ["L1_foot", "L2_foot"] and env["base_body"] == "base"
    home = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_KEY, "home")
    np.testing.assert_allclose(env["start"]["joint_pos"], mjm.key_qpos[home][7:])
    np.testing.assert_allclose(env["start"]["base_pos"], mjm.key_qpos[home][:3])
    assert [t["name"] for t in env["command_terms"]] == env["command_layout"]
    # a file written before the contract fields: still reads, feet default to foot_sites[:2]
    added = ("command_terms", "action_to_target", "base_frame", "commanded_feet", "base_body", "start")
    for key in added:
        env.pop(key)
    for t in env["observation"]:
        for key in ("unit", "frame", "definition"):
            t.pop(key)
    path = tmp_path / "old.json"
    path.write_text(json.dumps({"format": SIDECAR_FORMAT, "policy": {}, "env": env}))
    old = read_sidecar(path)
    assert old.commanded_feet == ("L1_foot", "L2_foot") and old.start is None and old.base_body == ""
    assert dataclasses.replace(old, base_body=sidecar.base_body, start=sidecar.start) == sidecar


def test_update_sidecar_script(tmp_path, sidecar):
    from scripts.update_sidecar import main, updated_text

    env = sidecar.env_info()
    for key in ("command_terms", "action_to_target", "base_frame", "commanded_feet", "base_body", "start"):
        env.pop(key)
    path = tmp_path / "policy.json"
    path.write_text(json.dumps({"format": SIDECAR_FORMAT, "policy": {"iteration": 7}, "env": env}))
    assert main([str(path), "--check"]) == 1
    assert main([str(path)]) == 0 and main([str(path), "--check"]) == 0
    new = json.loads(path.read_text())
    assert new["env"] == sidecar.env_info() and new["policy"]["iteration"] == 7
    assert new["policy"]["dtype"] == "float32"
    env["default_joint_pos"][0] += 0.01  # a number the model no longer gives: refused
    path.write_text(json.dumps({"format": SIDECAR_FORMAT, "policy": {}, "env": env}))
    with pytest.raises(SidecarError, match=r"policy\.json: env\.default_joint_pos from the model"):
        updated_text(path)
    # the committed controller's sidecar is up to date
    committed = TRAINED_POLICY.with_suffix(".json")
    if committed.is_file():
        assert updated_text(committed) == committed.read_text()


def test_bad_sidecar_files(tmp_path, sidecar):
    with pytest.raises(SidecarError, match="cannot read sidecar"):
        read_sidecar(tmp_path / "missing.json")
    (tmp_path / "a.json").write_text("{not json")
    with pytest.raises(SidecarError, match=r"a\.json: not valid JSON \(line 1"):
        read_sidecar(tmp_path / "a.json")
    (tmp_path / "b.json").write_text(json.dumps({"format": "other/1", "env": sidecar.env_info()}))
    with pytest.raises(SidecarError, match="format: expected 'helom.policy/1'"):
        read_sidecar(tmp_path / "b.json")
    (tmp_path / "c.json").write_text(json.dumps({"format": SIDECAR_FORMAT}))
    with pytest.raises(SidecarError, match=r"c\.json: env: missing"):
        read_sidecar(tmp_path / "c.json")
    # writing validates first and leaves nothing behind
    bad = dataclasses.replace(sidecar, default_joint_pos=(0.0,) * 3)
    with pytest.raises(SidecarError, match="default_joint_pos"):
        write_sidecar(tmp_path / "d.json", bad)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.json", "c.json"]


def test_sidecar_interop_with_rl_export(tmp_path, mjm, sidecar):
    """helom.rl.export writes the file from `Sidecar.env_info()`; the runner reads and runs it."""
    from helom.rl import ActorCritic, DreamWaQEstimator, ModelConfig
    from helom.rl.config import EstimatorConfig
    from helom.rl.export import SIDECAR_FORMAT as EXPORT_FORMAT
    from helom.rl.export import ExportedPolicy, export_policy

    assert EXPORT_FORMAT == SIDECAR_FORMAT
    torch.manual_seed(1)
    est = DreamWaQEstimator(
        EstimatorConfig(enabled=True, history_length=H, encoder_hidden_dims=[16], decoder_hidden_dims=[16]),
        69,
    )
    ac = ActorCritic(
        ModelConfig(actor_hidden_dims=[16], critic_hidden_dims=[16]),
        {"policy": 69, "critic": 80},
        num_actions=18,
        extra_dim=est.velocity_dim + est.latent_dim,
    )
    paths = export_policy(ac, est, tmp_path, env_info=sidecar.env_info())
    back = read_sidecar(paths["sidecar"])
    assert back == sidecar and back.policy["estimator"]["history_length"] == H

    rec = Recorder(load_policy(paths["torchscript"]))
    ctrl = DeployedController(mjm, rec, back)
    d = home_data(mjm)
    for _ in range(3):
        ctrl.step(d, np.array(sidecar.command_default))
    reference = ExportedPolicy(ac, est)
    for obs, hist, out in rec.calls:
        assert hist.shape == (1, H, 69)
        want = reference(torch.from_numpy(obs), torch.from_numpy(hist)).numpy()
        np.testing.assert_allclose(out, want, rtol=1e-5, atol=1e-6)


# ---- runner -------------------------------------------------------------------------------------


def test_runner_obs_history_and_ctrl(mjm, sidecar, scripted):
    rec = Recorder(load_policy(scripted))
    ctrl = DeployedController(mjm, rec, read_sidecar(scripted.with_suffix(".json")))
    builder = ObservationBuilder(mjm, sidecar)  # independent builder: what the obs must equal
    d = home_data(mjm)
    rng = np.random.default_rng(0)
    q_default = np.array(sidecar.default_joint_pos)
    last_action = np.zeros(18)
    seen = []
    nsteps = H + 4  # long enough for the ring buffer to wrap
    for k in range(nsteps):
        command = np.array(sidecar.command_default) + rng.uniform(-0.2, 0.2, 9)
        expected_obs = builder.build(d, last_action, command)
        action = ctrl.step(d, command)
        obs, hist, out = rec.calls[k]
        np.testing.assert_array_equal(obs[0], expected_obs)
        seen.append(expected_obs)
        frames = [seen[max(0, i)] for i in range(k - H + 1, k + 1)]  # before the start: o_0
        np.testing.assert_array_equal(hist[0], np.stack(frames))
        np.testing.assert_array_equal(ctrl.history(), np.stack(frames))
        clipped = np.clip(out[0].astype(np.float64), -0.08, 0.08)
        np.testing.assert_allclose(action, clipped)
        np.testing.assert_allclose(d.ctrl, q_default + 0.25 * clipped)
        last_action = clipped
    assert (np.abs(np.array([c[2] for c in rec.calls])) > 0.08).any()  # clipping was exercised
    assert abs(d.time - nsteps * 0.02) < 1e-9

    ctrl.reset()
    assert not ctrl.last_action.any()
    obs = ctrl.observe(d, np.array(sidecar.command_default))
    np.testing.assert_array_equal(ctrl.history(), np.broadcast_to(obs, (H, 69)))


def test_runner_flat_history_input(mjm, sidecar):
    rec = Recorder(torch.jit.script(TinyPolicy(69, H, 18)))
    ctrl = DeployedController(mjm, rec, dataclasses.replace(sidecar, history_input="flat"))
    ctrl.step(home_data(mjm), np.array(sidecar.command_default))
    assert rec.calls[0][1].shape == (1, H * 69)


def test_runner_rejects_mismatches(mjm, sidecar):
    policy = torch.jit.script(TinyPolicy(69, H, 18))
    with pytest.raises(SidecarError, match="kp 100.0 differs from the sidecar's 80.0"):
        DeployedController(mjm, policy, dataclasses.replace(sidecar, kp=80.0))
    DeployedController(mjm, policy, dataclasses.replace(sidecar, kp=80.0), check_model=False)
    with pytest.raises(SidecarError, match="no joint 'L9_J1_base'"):
        DeployedController(
            mjm, policy, dataclasses.replace(sidecar, joint_names=("L9_J1_base", *sidecar.joint_names[1:]))
        )
    wrong = DeployedController(mjm, torch.jit.script(TinyPolicy(69, H, 12)), sidecar)
    with pytest.raises(ValueError, match=r"policy returned \(1, 12\), expected \(1, 18\)"):
        wrong.step(home_data(mjm), np.array(sidecar.command_default))
    with pytest.raises(FileNotFoundError):
        load_policy("/nonexistent/policy.pt")


def test_run_episode_log(mjm, sidecar, scripted):
    seconds = 0.4
    log = run_episode(
        mjm, scripted, scripted.with_suffix(".json"), lambda t: np.array(sidecar.command_default), seconds
    )
    T = 20
    assert log.qpos.shape == (T + 1, mjm.nq) and log.feet_pos.shape == (T + 1, 6, 3)
    assert log.actions.shape == (T, 18) and log.commands.shape == (T, 9) and log.obs.shape == (T, 69)
    np.testing.assert_allclose(log.time[-1], seconds)
    np.testing.assert_allclose(log.base_pos, log.qpos[:, 0:3])
    # feet logged at the logged state (not one substep behind)
    d = mujoco.MjData(mjm)
    d.qpos[:] = log.qpos[-1]
    mujoco.mj_kinematics(mjm, d)
    np.testing.assert_allclose(
        log.feet_pos[-1, 0], d.site_xpos[mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_SITE, "L1_foot")]
    )
    assert not log.fell and log.fall_step == -1
    # a start on its side is a fall at state 0
    d = home_data(mjm)
    d.qpos[3:7] = [np.sqrt(0.5), np.sqrt(0.5), 0, 0]  # rolled 90 deg
    d.qpos[2] = 0.5
    log = run_episode(mjm, scripted, sidecar, None, 0.1, data=d, stop_on_fall=True)
    assert log.fell and log.fall_step == 0 and log.actions.shape == (0, 18)


def test_runtime_path_imports_no_warp():
    code = (
        "import sys; import helom.deploy.runner, helom.deploy.observation, helom.deploy.sidecar; "
        "bad = [m for m in sys.modules if m == 'warp' or m.startswith(('warp.', 'mujoco_warp'))]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO_ROOT)


def test_run_deployed_script(tmp_path, scripted):
    out = subprocess.run(
        [
            sys.executable,
            "scripts/run_deployed.py",
            "--policy",
            str(scripted),
            "--vx",
            "0.1",
            "--seconds",
            "0.2",
            "--log",
            str(tmp_path / "log.npz"),
        ],
        check=True,
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
    )
    assert "forward distance" in out.stdout
    log = np.load(tmp_path / "log.npz")
    assert log["commands"].shape == (10, 9) and (log["commands"][:, 0] == 0.1).all()


# ---- the trained policy -------------------------------------------------------------------------


@pytest.mark.skipif(
    not TRAINED_POLICY.is_file(),
    reason=f"{TRAINED_POLICY.relative_to(REPO_ROOT)} does not exist yet (trained Controller not committed)",
)
def test_trained_policy_walks_forward_in_plain_mujoco(mjm):
    sc = read_sidecar(TRAINED_POLICY.with_suffix(".json"))
    cmd = np.array(sc.command_default)
    cmd[sc.command_layout.index("vx")] = 0.3
    log = run_episode(mjm, TRAINED_POLICY, sc, cmd, 5.0)
    assert not log.fell, f"fell at t = {log.time[log.fall_step]:.2f} s"
    assert log.forward_distance() > 0.6, f"moved {log.forward_distance():.3f} m in 5 s at vx = 0.3 m/s"
