"""The peer benchmark's Go1 task on this project's stack (benchmarks/peer/, issue 18), tiny and on the CPU.

The GPU call that compares it with mjlab must work the first time: the scene must load with mjlab's
settings, the kernels must compute what mjlab's task computes (checked here against numpy on the
simulator's own state; benchmarks/peer/crosscheck.py checks them against mjlab itself), and
scripts/bench_peer.py must run a side in a process of its own and record it.
"""

import json
import math
import os
import subprocess
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch
import warp as wp

from benchmarks.peer import kernels_signals as KS
from benchmarks.peer import kernels_step as KT
from benchmarks.peer.go1_env import NOISE_ORDER, Go1EnvConfig, Go1VelocityEnv
from benchmarks.peer.go1_model import PREFIX, go1_indices, load_go1
from benchmarks.peer.task_config import JOINTS, Go1TaskConfig
from scripts import bench_peer

ROOT = Path(__file__).resolve().parents[1]
N = 3


def quat_rot_inv(q, v):
    w, u = q[..., :1], q[..., 1:]
    t = np.cross(u, v)
    return v - 2 * w * t + 2 * np.cross(u, t)


def test_go1_scene_has_mjlab_settings():
    m = load_go1()
    opt = m.opt
    assert (opt.timestep, opt.iterations, opt.ls_iterations, opt.ccd_iterations) == (0.005, 10, 20, 50)
    assert opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and opt.impratio == 10.0
    assert opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home") == 0
    assert m.nmesh == 5 and m.nmeshvert > 1000  # the decompressed meshes, not empty stand-ins
    idx = go1_indices(m, Go1TaskConfig())
    # mjlab's Go1 stand: hips +-0.1 (right legs +), thighs 0.9, calves -1.8
    np.testing.assert_allclose(idx.default_joint_pos, [0.1, 0.9, -1.8, -0.1, 0.9, -1.8] * 2, atol=1e-6)
    for j, name in enumerate(JOINTS):
        a = idx.actuator_id[j]
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) == PREFIX + name
        kp, effort = m.actuator_gainprm[a, 0], m.actuator_forcerange[a, 1]
        assert idx.action_scale[j] == pytest.approx(0.25 * effort / kp, rel=1e-6)
        lo, hi = m.jnt_range[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, PREFIX + name)]
        assert idx.soft_limits[j, 1] - idx.soft_limits[j, 0] == pytest.approx(0.9 * (hi - lo), rel=1e-5)
        assert lo < idx.soft_limits[j, 0] < idx.default_joint_pos[j] < idx.soft_limits[j, 1] < hi
    assert len(set(idx.foot_found_adr) | set(idx.foot_force_adr)) == 8


@pytest.fixture(scope="module")
def env():
    torch.set_num_threads(1)
    e = Go1VelocityEnv(Go1EnvConfig(num_envs=N, seed=4))
    e.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(12):
        e.step(0.3 * torch.randn(N, 12, generator=gen))
    return e


def test_observations_follow_the_state(env):
    d, idx = env.sim.d, env.idx
    qpos, qvel, sd = d.qpos.numpy(), d.qvel.numpy(), d.sensordata.numpy()
    quat = qpos[:, 3:7] / np.linalg.norm(qpos[:, 3:7], axis=1, keepdims=True)
    force = sd[:, idx.foot_force_adr[:, None] + np.arange(3)].reshape(N, 12)
    ref = np.concatenate(
        [
            sd[:, idx.imu_lin_vel_adr + np.arange(3)],
            sd[:, idx.imu_ang_vel_adr + np.arange(3)],
            quat_rot_inv(quat, np.array([0.0, 0.0, -1.0])),
            qpos[:, idx.joint_qposadr] - idx.default_joint_pos,
            qvel[:, idx.joint_dofadr],
            env.action.numpy(),
            env.command.numpy(),
            d.site_xpos.numpy()[:, idx.foot_siteid, 2],
            env.air.numpy(),
            (sd[:, idx.foot_found_adr] > 0).astype(float),
            np.sign(force) * np.log1p(np.abs(force)),
        ],
        1,
    )
    critic, actor = env.critic_t.numpy(), env.actor_t.numpy()
    np.testing.assert_allclose(critic, ref, rtol=1e-5, atol=1e-5)
    # actor = critic's first 48 + noise (and the encoder bias on joint positions); actions and command exact
    noise = env.cfg.task.noise
    bound = np.concatenate(
        [np.full(s, getattr(noise, k)) for k, s in zip(NOISE_ORDER, (3, 3, 3, 12, 12), strict=True)]
    )
    bound[9:21] += env.cfg.task.events.encoder_bias
    diff = actor[:, :33] - critic[:, :33]
    assert np.all(np.abs(diff) <= bound + 1e-6) and np.abs(diff).max() > 0.1 * bound.max()
    np.testing.assert_array_equal(actor[:, 33:], critic[:, 33:48])
    assert np.all(env.sim.d.qpos.numpy()[:, 2] > 0.1)  # standing, not fallen through the floor


def test_rewards_follow_the_state(env):
    d, idx, r = env.sim.d, env.idx, env.cfg.task.rewards
    qpos, qvel, sd = d.qpos.numpy(), d.qvel.numpy(), d.sensordata.numpy()
    cvel, com, site = d.cvel.numpy(), d.subtree_com.numpy(), d.site_xpos.numpy()
    cmd, act, last = env.command.numpy(), env.action.numpy(), env.last_action.numpy()
    # make the landing branch run: foot 0 of every world just touched down after a 6 cm swing
    env.contact.assign(np.tile([0.005, 0.5, 0.0, 0.5], (N, 1)).astype(np.float32))
    peak0 = np.full((N, 4), 0.06, np.float32)
    env.peak.assign(peak0)
    with wp.ScopedDevice(env.sim.device):
        env._rewards()
    terms = env.terms.numpy()

    quat = qpos[:, 3:7] / np.linalg.norm(qpos[:, 3:7], axis=1, keepdims=True)
    v = quat_rot_inv(quat, qvel[:, :3])
    w = qvel[:, 3:6]
    g = quat_rot_inv(quat, np.array([0.0, 0.0, -1.0]))
    speed = np.linalg.norm(cmd[:, :2], axis=1) + np.abs(cmd[:, 2])
    regime = np.where(speed >= r.running_threshold, 2, np.where(speed >= r.walking_threshold, 1, 0))
    stds = np.array([r.pose_std_standing, r.pose_std_walking, r.pose_std_running])[regime][:, idx.is_calf]
    q = qpos[:, idx.joint_qposadr]
    lo, hi = idx.soft_limits[:, 0], idx.soft_limits[:, 1]
    b = idx.foot_bodyid
    vf = cvel[:, b, 3:] + np.cross(cvel[:, b, :3], site[:, idx.foot_siteid] - com[:, [idx.base_bodyid]])
    vxy = np.linalg.norm(vf[..., :2], axis=-1)
    h = site[:, idx.foot_siteid, 2]
    found = sd[:, idx.foot_found_adr] > 0
    fmag = np.linalg.norm(sd[:, idx.foot_force_adr[:, None] + np.arange(3)], axis=-1)
    landing = np.zeros((N, 4), bool)
    landing[:, 0] = True
    peak = np.where(found, peak0, np.maximum(peak0, h))
    active = (speed > r.command_threshold).astype(float)
    ref = {
        "track_linear_velocity": np.exp(-(((cmd[:, :2] - v[:, :2]) ** 2).sum(1) + v[:, 2] ** 2) / 0.25),
        "track_angular_velocity": np.exp(-((cmd[:, 2] - w[:, 2]) ** 2 + (w[:, :2] ** 2).sum(1)) / 0.5),
        "upright": np.exp(-(g[:, :2] ** 2).sum(1) / 0.2),
        "pose": np.exp(-(((q - idx.default_joint_pos) / stds) ** 2).mean(1)),
        "dof_pos_limits": (np.clip(lo - q, 0, None) + np.clip(q - hi, 0, None)).sum(1),
        "action_rate_l2": ((act - last) ** 2).sum(1),
        "foot_clearance": (np.abs(h - 0.1) * vxy).sum(1) * active,
        "foot_swing_height": (((peak / 0.1 - 1) ** 2) * landing).sum(1) * active,
        "foot_slip": ((vxy**2) * found).sum(1) * active,
        "soft_landing": (fmag * landing).sum(1) * active,
    }
    np.testing.assert_allclose(terms, np.stack([ref[t] for t in KS.REWARD_TERMS], 1), rtol=2e-4, atol=1e-6)
    assert np.all(env.peak.numpy()[:, 0] == 0.0)  # scored at landing, then cleared
    weights = np.array([getattr(r, "w_" + t) for t in KS.REWARD_TERMS])
    np.testing.assert_allclose(env.reward.numpy(), (terms * weights * env.dt).sum(1), rtol=1e-5, atol=1e-7)


def test_fallen_world_is_reset(env):
    d = env.sim.d
    qpos = d.qpos.numpy()
    qpos[0, 3:7] = [math.cos(math.radians(40)), math.sin(math.radians(40)), 0.0, 0.0]  # 80 deg roll
    d.qpos.assign(qpos)
    env.step(torch.zeros(N, 12))
    done = env.termination.done.numpy()
    assert done[0] == 1 and env.termination.timeout.numpy()[0] == 0
    q = d.qpos.numpy()[0]
    home = env.sim.mjm.key_qpos[0]
    assert home[2] + 0.01 <= q[2] <= home[2] + 0.05 and abs(q[0] - home[0]) <= 0.5
    assert q[4] == 0.0 and q[5] == 0.0 and q[3] ** 2 + q[6] ** 2 == pytest.approx(1.0, abs=1e-6)  # yaw only
    np.testing.assert_allclose(q[7:], home[7:], atol=1e-6)
    assert not d.qvel.numpy()[0].any() and not env.action.numpy()[0].any()
    assert 3.0 <= env.cmd_time.numpy()[0] <= 8.0 and 1.0 <= env.push_time.numpy()[0] <= 3.0


def test_command_and_push_kernels():
    n, c, ev = 256, Go1TaskConfig().commands, Go1TaskConfig().events
    qpos = np.zeros((n, 19), np.float32)
    yaw = np.linspace(-3.0, 3.0, n)
    qpos[:, 3], qpos[:, 6] = np.cos(yaw / 2), np.sin(yaw / 2)
    arrays = {
        k: wp.zeros(n, dtype=t) for k, t in (("rng", int), ("t", float), ("head", float), ("flags", int))
    }
    cmd = wp.zeros((n, 3), dtype=float)
    ranges = wp.array(np.array([-1, 1, -1, 1, -0.5, 0.5], np.float32), dtype=float)
    args = [5, 0.02, 0, *c.resampling_time, ranges, *c.heading, c.rel_standing_envs, c.rel_heading_envs]
    args += [c.rel_forward_envs, c.heading_control_stiffness, wp.array(qpos, dtype=float)]
    outs = [arrays["rng"], arrays["t"], arrays["head"], arrays["flags"], cmd]
    wp.launch(KT.command_step, dim=n, inputs=[*args, wp.ones(n, dtype=int)], outputs=outs)
    flags, out, target = arrays["flags"].numpy(), cmd.numpy(), arrays["head"].numpy()
    heading, standing = (flags & 1) > 0, (flags & 2) > 0
    assert 0.15 < heading.mean() < 0.45 and 0.02 < standing.mean() < 0.2
    assert np.all(out[standing] == 0.0)
    err = (target - yaw + np.pi) % (2 * np.pi) - np.pi
    h = heading & ~standing
    np.testing.assert_allclose(out[h, 2], np.clip(0.5 * err[h], -0.5, 0.5), atol=1e-5)
    assert np.all((out[:, :2] >= -1) & (out[:, :2] <= 1)) and np.all(arrays["t"].numpy() >= 3.0)
    # a step later without reset: timers count down by dt, commands of non-heading worlds stay
    t0 = arrays["t"].numpy().copy()
    wp.launch(KT.command_step, dim=n, inputs=[*args, wp.zeros(n, dtype=int)], outputs=outs)
    np.testing.assert_allclose(arrays["t"].numpy(), t0 - 0.02, atol=1e-6)
    np.testing.assert_array_equal(cmd.numpy()[~heading], out[~heading])

    qvel = wp.zeros((n, 18), dtype=float)
    t = wp.array(np.where(np.arange(n) % 2 == 0, 0.01, 2.0).astype(np.float32), dtype=float)
    push_in = [7, 0.02, 0, 0, *ev.push_interval_s, wp.vec3(*ev.push_lin), wp.vec3(*ev.push_ang)]
    wp.launch(
        KT.push,
        dim=n,
        inputs=[*push_in, wp.array(qpos, dtype=float)],
        outputs=[wp.zeros(n, dtype=int), t, qvel],
    )
    v, t = qvel.numpy(), t.numpy()
    pushed = np.arange(n) % 2 == 0
    assert not v[~pushed].any() and np.allclose(t[~pushed], 1.98)
    assert np.all(np.abs(v[pushed, :3]) <= ev.push_lin) and np.all((t[pushed] >= 1.0) & (t[pushed] <= 3.0))
    w_world = np.abs(
        quat_rot_inv(np.stack([qpos[:, 3], -qpos[:, 4], -qpos[:, 5], -qpos[:, 6]], 1), v[:, 3:6])
    )
    assert np.all(w_world[pushed] <= np.array(ev.push_ang) + 1e-5) and np.abs(v[pushed, 3:6]).max() > 0.1


def test_bench_peer_runs_a_side_in_its_own_process(tmp_path, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", "/elsewhere")
    assert bench_peer.side_env("/site")["PYTHONPATH"] == os.pathsep.join(["/site", str(ROOT)])
    out = tmp_path / "peer.json"
    args = ["--device", "cpu", "--num-envs", "2", "--physics-steps", "2", "--collect-steps", "2"]
    args += ["--warmup-steps", "2", "--train-iterations", "1", "--train-warmup", "0", "--precompile", "off"]
    rc = bench_peer.main([*args, "--sides", "helom", "--out", str(out), "--logs", str(tmp_path)])
    assert rc == 0, (tmp_path / "peer_helom.log").read_text()[-3000:]
    doc = json.loads(out.read_text())
    row = doc["rows"]["helom"]
    assert row["collection"]["env_steps"] == 2 * 2 and row["physics"]["env_steps"] == 2 * 2
    assert row["training"]["env_steps"] == 2 * 24 and row["training_tf32"]["tf32"] is True
    assert row["versions"]["mujoco-warp"] and row["module_paths"]["mujoco_warp"].endswith("__init__.py")
    assert "ratio_helom_over_mjlab" not in doc and "| helom |" in doc["table_markdown"]

    # mjlab's side in a site without mjlab: recorded as an error, exit code 1, nothing invented
    empty = tmp_path / "site_mjlab"
    empty.mkdir()
    rc = bench_peer.main([*args, "--sides", "mjlab", "--mjlab-site", str(empty), "--out", str(out)])
    doc = json.loads(out.read_text())
    assert rc == 1 and "mjlab" in doc["errors"] and "mjlab" in doc["errors"]["mjlab"] and not doc["rows"]


def test_peer_sh_stops_without_the_simulator_site(tmp_path):
    env = {**os.environ, "OUT": str(tmp_path), "HELOM_SITE": str(tmp_path / "none")}
    r = subprocess.run(["bash", "scripts/device/peer.sh"], cwd=ROOT, env=env, capture_output=True, text=True)
    assert r.returncode == 2 and "recv.sh" in r.stdout


def test_graph_step_matches_eager(monkeypatch):
    """On the GPU the step is one captured graph; Warp captures on the CPU too, so the two paths are
    compared here (a buffer rebound after capture would make the graph read stale memory)."""
    gen = torch.Generator().manual_seed(1)
    actions = [0.3 * torch.randn(2, 12, generator=gen) for _ in range(6)]
    out = {}
    for mode in ("0", "cpu"):
        monkeypatch.setenv("HELOM_CUDA_GRAPH", mode)
        e = Go1VelocityEnv(Go1EnvConfig(num_envs=2, seed=2))
        e.reset()
        rows = [
            np.concatenate([o["policy"].numpy(), r.numpy()[:, None]], 1) for o, r, *_ in map(e.step, actions)
        ]
        out[e.graph_mode] = np.stack(rows)
    assert set(out) == {"eager", "graph"}
    np.testing.assert_allclose(out["graph"], out["eager"], rtol=1e-5, atol=1e-6)
