"""The actuator-network substep hook (helom/sim/actuator_net.py) on Warp's CPU device.

The hook's histories are rebuilt here from the states the test saw before each physics substep (the
sim steps one substep per call, decimation 1), so a wrong sample spacing, order, reset fill or target
latch shows up as a mismatch, and its torques are recomputed with helom.sim2real's numpy MLP.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from helom.model.scene import SceneConfig
from helom.sim.actuator_net import ActuatorNetConfig, attach_actuator_net
from helom.sim.batched import BatchedSim, SimConfig
from helom.sim2real.actuator_net import mlp_numpy

ROOT = Path(__file__).resolve().parents[2]
NET = ROOT / "assets/actuator_nets/standin/actuator_net.npz"
NW, SUBSTEPS, RESET_AT = 3, 40, 21  # world 1 is reset before substep RESET_AT


def _sim(nworld: int = NW, decimation: int = 1) -> BatchedSim:
    return BatchedSim(SimConfig(nworld=nworld, decimation=decimation, scene=SceneConfig(with_object=False)))


def _weights(index: list[int]) -> dict[str, np.ndarray]:
    with np.load(NET) as z:
        return {k: z[k][index] for k in z.files}


@pytest.fixture(scope="module")
def run():
    sim = _sim()
    hook = attach_actuator_net(sim, ActuatorNetConfig(NET))
    mjm = sim.mjm
    act = hook.actuators.act_id
    qadr, dadr = hook.actuators.qposadr, hook.actuators.dofadr
    lo, hi = mjm.actuator_ctrlrange[:, 0], mjm.actuator_ctrlrange[:, 1]
    home = mjm.key_ctrl[sim.home_key].copy()
    rng = np.random.default_rng(0)
    sim.reset()
    cmd = np.tile(home, (NW, 1))  # the targets in effect, as the test wrote them
    rec = {k: [] for k in ("q", "qd", "tgt", "hist", "torque", "force", "ctrl", "reset")}
    for s in range(SUBSTEPS):
        if s == RESET_AT:
            mask = torch.zeros(NW, dtype=torch.int32)
            mask[1] = 1
            sim.reset(mask)
            cmd[1] = home
        if s % 4 == 0 and s > 0:  # a control step: new targets for every actuator, some beyond range
            cmd = home + rng.normal(0.0, 0.25, cmd.shape)
            sim.t.ctrl[:] = torch.as_tensor(cmd, dtype=torch.float32)
        rec["q"].append(sim.t.qpos.numpy().copy())
        rec["qd"].append(sim.t.qvel.numpy().copy())
        rec["tgt"].append(np.clip(cmd, lo, hi).astype(np.float32))
        rec["reset"].append(s == RESET_AT)
        sim.step()
        rec["hist"].append(hook.t["history"].numpy().copy())
        rec["torque"].append(hook.t["torque"].numpy().copy())
        rec["force"].append(sim.t.actuator_force.numpy().copy())
        rec["ctrl"].append(sim.t.ctrl.numpy().copy())
    out = {k: np.stack(v) if k != "reset" else v for k, v in rec.items()}
    out.update(sim=sim, hook=hook, act=act, qadr=qadr, dadr=dadr, target=hook.t["target"].numpy().copy())
    return out


def _expected_history(r: dict, lag: int, H: int) -> np.ndarray:
    """(SUBSTEPS, NW, n, 2H) from the recorded pre-substep states: sample j of world w is
    (target_j - q_j, qd_j); samples before the world's last reset repeat its reset sample with v = 0."""
    e = r["tgt"][:, :, r["act"]] - r["q"][:, :, r["qadr"]]
    v = r["qd"][:, :, r["dadr"]]
    out = np.zeros((SUBSTEPS, NW) + e.shape[2:] + (2 * H,), np.float32)
    for s in range(SUBSTEPS):
        for w in range(NW):
            start = RESET_AT if (w == 1 and s >= RESET_AT) else 0
            for k in range(H):
                j = s - k * lag
                if j >= start:
                    out[s, w, :, k], out[s, w, :, H + k] = e[j, w], v[j, w]
                else:
                    out[s, w, :, k], out[s, w, :, H + k] = e[start, w], 0.0
    return out


def test_history_is_the_training_input(run):
    hook = run["hook"]
    assert hook.lag == 4  # 0.02 s history_dt over the 0.005 s physics step
    exp = _expected_history(run, hook.lag, hook.net.history)
    np.testing.assert_allclose(run["hist"], exp, atol=2e-5, rtol=1e-4)
    # the check had teeth: the samples of one history differ, and the reset world's restarted
    assert np.abs(exp[-1, :, :, 0] - exp[-1, :, :, 2]).max() > 0.05
    assert np.abs(exp[-1, :, :, 3:]).max() > 0.05
    assert np.all(run["hist"][RESET_AT, 1, :, 3:] == 0.0)
    assert np.abs(run["hist"][RESET_AT, 0, :, 3:]).max() > 0.0


def test_torque_is_the_network_of_the_history(run):
    hook = run["hook"]
    w = _weights(hook.net_index)
    lim = hook.torque_limit
    exp = np.stack([np.stack([mlp_numpy(w, h.astype(np.float64)) for h in step]) for step in run["hist"]])
    exp = np.clip(exp, -lim, lim)
    np.testing.assert_allclose(run["torque"], exp, atol=2e-4, rtol=1e-4)
    act = run["act"]
    # MuJoCo applied it: torque mode, ctrl holding the torque, actuator_force = the torque
    np.testing.assert_allclose(run["force"][:, :, act], exp, atol=2e-4, rtol=1e-4)
    np.testing.assert_array_equal(run["ctrl"][:, :, act], run["torque"])
    assert np.abs(exp).max() > 2.0  # real torques, not a resting robot
    m = run["sim"].m
    gain, bias = m.actuator_gainprm.numpy(), m.actuator_biasprm.numpy()
    assert np.all(gain[:, act, 0] == 1.0) and np.all(bias[:, act] == 0.0)
    # the latched targets are the last ones written (clipped to the servo's range), not the torques
    np.testing.assert_allclose(run["target"], run["tgt"][-1][:, act], atol=1e-6)


def test_other_actuators_keep_native_pd(run):
    sim, act = run["sim"], run["act"]
    mjm = sim.mjm
    pd = np.setdiff1d(np.arange(mjm.nu), act)
    assert len(pd) == 6  # L1, L2 (the pushing legs)
    jnt = mjm.actuator_trnid[pd, 0]
    q = run["q"][:, :, mjm.jnt_qposadr[jnt]]
    qd = run["qd"][:, :, mjm.jnt_dofadr[jnt]]
    kp, kd = mjm.actuator_gainprm[pd, 0], -mjm.actuator_biasprm[pd, 2]
    fr = mjm.actuator_forcerange[pd]
    exp = np.clip(kp * (run["tgt"][:, :, pd] - q) - kd * qd, fr[:, 0], fr[:, 1])
    np.testing.assert_allclose(run["force"][:, :, pd], exp, atol=1e-3, rtol=1e-4)
    assert np.abs(exp).max() > 2.0
    np.testing.assert_array_equal(sim.m.actuator_biasprm.numpy()[:, pd, 1], -kp[None].repeat(NW, 0))
    ctrlrange = sim.m.actuator_ctrlrange.numpy().reshape(-1, mjm.nu, 2)[0]
    np.testing.assert_allclose(ctrlrange[pd], mjm.actuator_ctrlrange[pd])  # still clips its targets
    assert np.all(ctrlrange[act, 1] > 1e9)  # but not the torques


def test_all_joints_front_legs_use_middle_leg_networks():
    sim = _sim(nworld=2, decimation=2)
    hook = attach_actuator_net(sim, ActuatorNetConfig(NET, joints="all"))
    assert len(hook.names) == 18
    src = dict(zip(hook.joint_names, (hook.net.joint_names[i] for i in hook.net_index), strict=True))
    assert src["L1_J2_shoulder"] == "L3_J2_shoulder" and src["L2_J3_elbow"] == "L4_J3_elbow"
    assert src["L5_J1_base"] == "L5_J1_base"
    sim.reset()
    for _ in range(3):
        sim.step()
    w = _weights(hook.net_index)
    hist = hook.t["history"].numpy()
    exp = np.clip(
        np.stack([mlp_numpy(w, h.astype(np.float64)) for h in hist]), -hook.torque_limit, hook.torque_limit
    )
    np.testing.assert_allclose(
        sim.t.actuator_force.numpy()[:, hook.actuators.act_id], exp, atol=2e-4, rtol=1e-4
    )
    assert np.all(sim.m.actuator_biasprm.numpy()[:, :, 1] == 0.0)  # every servo in torque mode


def test_controller_env_stands_with_zero_actions():
    from helom.envs.controller import ControllerEnv, ControllerEnvConfig

    env = ControllerEnv(ControllerEnvConfig(num_envs=2, seed=3, stagger_episodes=False))
    hook = attach_actuator_net(env.sim, ActuatorNetConfig(NET))
    act = hook.actuators.act_id
    obs = env.reset()
    zeros = torch.zeros(env.num_envs, env.num_actions)
    z, done_any = [], False
    for k in range(60):
        if k == 30:
            obs = env.reset()  # the randomizer rewrites position-mode gains: the hook takes them back
            assert np.all(env.sim.m.actuator_biasprm.numpy()[:, act, 1] != 0.0)
        obs, rew, done, _ = env.step(zeros)
        done_any |= bool(done.any())
        z.append(env.sim.t.qpos[:, 2].clone())
        for t in (obs["policy"], rew, env.sim.t.qpos, env.sim.t.qvel):
            assert torch.isfinite(t).all()
    z = torch.stack(z).numpy()
    assert not done_any
    assert np.all(z[20:30] > 0.15) and np.all(z[50:] > 0.15), z[:, 0]  # home height ~0.22 m
    bias = env.sim.m.actuator_biasprm.numpy()
    assert np.all(bias[:, act, 1] == 0.0) and np.all(np.delete(bias[:, :, 1], act, axis=1) != 0.0)
    np.testing.assert_allclose(env.sim.t.actuator_force[:, act].numpy(), hook.t["torque"].numpy(), atol=1e-5)


@pytest.fixture(scope="module")
def bare_sim():
    return _sim(nworld=2)


def _net_copy(tmp_path: Path, meta: dict | None = None, weights: dict | None = None) -> Path:
    npz = tmp_path / "net.npz"
    shutil.copy(NET, npz)
    m = json.loads(NET.with_suffix(".json").read_text())
    m.update(meta or {})
    npz.with_suffix(".json").write_text(json.dumps(m))
    if weights:
        with np.load(NET) as z:
            w = {k: z[k] for k in z.files}
        w.update(weights)
        np.savez(npz, **w)
    return npz


def test_bad_inputs_name_the_problem(bare_sim, tmp_path):
    sim = bare_sim
    with pytest.raises(ValueError, match="ActuatorNetConfig.path: no network weights file .*missing.npz"):
        attach_actuator_net(sim, ActuatorNetConfig(tmp_path / "missing.npz"))
    lone = tmp_path / "lone.npz"
    shutil.copy(NET, lone)
    with pytest.raises(ValueError, match="no lone.json"):
        attach_actuator_net(sim, ActuatorNetConfig(lone))
    names = json.loads(NET.with_suffix(".json").read_text())["joint_names"]
    bad = _net_copy(tmp_path, {"joint_names": ["L9_J1_base"] + names[1:]})
    with pytest.raises(ValueError, match="net.json joint_names: joint 'L9_J1_base' is not in the model"):
        attach_actuator_net(sim, ActuatorNetConfig(bad))
    bad = _net_copy(tmp_path, weights={"W1": np.zeros((12, 32, 4))})
    with pytest.raises(ValueError, match=r"W1 has shape \(12, 32, 4\), expected \(12, 32, 6\)"):
        attach_actuator_net(sim, ActuatorNetConfig(bad))
    bad = _net_copy(tmp_path, {"joint_names": names[:-1]})
    with pytest.raises(
        ValueError, match=r"W1 has shape \(12, 32, 6\), expected \(11, 32, 6\) \(11 joint_names"
    ):
        attach_actuator_net(sim, ActuatorNetConfig(bad))
    bad = _net_copy(tmp_path, {"history_dt": 0.0125})
    with pytest.raises(ValueError, match="history_dt 0.0125 s is not a whole number of physics substeps"):
        attach_actuator_net(sim, ActuatorNetConfig(bad))
    with pytest.raises(ValueError, match="ActuatorNetConfig.joints: 'front'"):
        attach_actuator_net(sim, ActuatorNetConfig(NET, joints="front"))
    with pytest.raises(
        ValueError, match=r"ActuatorNetConfig.torque_limit: no value for joint type\(s\) \['elbow'\]"
    ):
        attach_actuator_net(sim, ActuatorNetConfig(NET, torque_limit={"base": 10.0, "shoulder": 20.0}))
    assert sim.substep_hooks == []  # nothing half-installed
    attach_actuator_net(sim, ActuatorNetConfig(NET))
    with pytest.raises(ValueError, match="already driven by ActuatorNetHook"):
        attach_actuator_net(sim, ActuatorNetConfig(NET, joints="all"))
    assert len(sim.substep_hooks) == 1


def test_train_cli_rejects_standin_with_actuator_net(capsys):
    sys.path.insert(0, str(ROOT))
    try:
        from scripts.train import parse_args
    finally:
        sys.path.remove(str(ROOT))
    a = parse_args(["--actuator-net", str(NET), "--acnet-joints", "all"])
    assert a.actuator_net == str(NET) and a.acnet_joints == "all" and a.standin is None
    with pytest.raises(SystemExit):
        parse_args(["--standin", "--actuator-net", str(NET)])
    assert "--standin and --actuator-net" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        parse_args(["--acnet-joints", "all"])
    assert "--acnet-joints needs --actuator-net" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        parse_args(["--stage", "planner", "--actuator-net", str(NET)])
    assert "controller stage" in capsys.readouterr().err


def test_actuator_model_from_args_checks_the_file_early(tmp_path):
    from argparse import Namespace

    from helom.sim.actuator_options import ActuatorModel

    with pytest.raises(ValueError, match="--actuator-net: ActuatorNetConfig.path: no network weights file"):
        ActuatorModel.from_args(
            Namespace(standin=None, actuator_net=str(tmp_path / "x.npz"), acnet_joints=None)
        )
    m = ActuatorModel.from_args(Namespace(standin=None, actuator_net=str(NET), acnet_joints=None))
    assert m.actuator_net.joints == "walking" and m.standin is None
    with pytest.raises(ValueError, match="--standin.*StandInConfig"):
        ActuatorModel.from_args(Namespace(standin='{"nope": 1}', actuator_net=None, acnet_joints=None))


def test_eval_tracking_cli_accepts_the_models():
    sys.path.insert(0, str(ROOT))
    try:
        from scripts.eval_tracking import parse_args
    finally:
        sys.path.remove(str(ROOT))
    a = parse_args(["--policy", "p.pt", "--standin", '{"torque_speed": false}'])
    assert json.loads(a.standin) == {"torque_speed": False} and a.actuator_net is None
    a = parse_args(["--policy", "p.pt", "--actuator-net", str(NET)])
    assert a.actuator_net == str(NET) and a.standin is None
    with pytest.raises(SystemExit):
        parse_args(["--policy", "p.pt", "--standin", "--actuator-net", str(NET)])
