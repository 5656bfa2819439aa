"""kernels/planner_rewards.py (and its term kernels, its success test): every term against numpy, sums
and dt, groups, lambdas, ablations, success."""

import dataclasses
import math
from types import SimpleNamespace

import mujoco
import mujoco_warp as mjw
import numpy as np
import pytest
import warp as wp

from kernels.planner_reward_terms import lambda_push, lambda_turn
from kernels.planner_rewards import PLANNER_REWARD_TERMS, PlannerReward, PlannerRewardConfig
from kernels.planner_termination import PlannerTermination, PlannerTerminationConfig

NWORLD = 6
NACT = 9
OBJ_QADR, OBJ_DADR = 7, 6  # base free joint first, then the object's
COL = {name: k for k, name in enumerate(PLANNER_REWARD_TERMS)}
# geoms: 0 floor (not object), 1 object box, 2 object cylinder, 3 object ellipsoid (aabb fallback)
GEOM_TYPE = np.array([0, 6, 5, 4], np.int32)
OBJECT_GEOMS = [1, 2, 3]
FOOT_SITES = [2, 0]  # sites 0..2 exist; use them out of order


def _random_quat(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _quat_to_mat(q):
    w, x, y, z = np.moveaxis(np.asarray(q, np.float64), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def _yaw_quat(yaw):
    return np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], -1)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _scene(rng, n=NWORLD):
    """Random object state, feet, geoms and actions as mujoco_warp-like Model / Data namespaces."""
    qpos = np.zeros((n, 14))
    qpos[:, 3] = 1.0
    qpos[:, 7:10] = np.column_stack([rng.uniform(-2, 2, (n, 2)), rng.uniform(0.2, 0.3, n)])
    small_tilt = _random_quat(rng, n) * [1, 0.1, 0.1, 0]
    small_tilt /= np.linalg.norm(small_tilt, axis=1, keepdims=True)
    yaw = rng.uniform(-np.pi, np.pi, n)
    qw, qv = _yaw_quat(yaw)[:, :1], _yaw_quat(yaw)[:, 1:]
    tw, tv = small_tilt[:, :1], small_tilt[:, 1:]
    qpos[:, 10:14] = np.concatenate(
        [qw * tw - np.sum(qv * tv, 1, keepdims=True), qw * tv + tw * qv + np.cross(qv, tv)], 1
    )
    qvel = rng.normal(size=(n, 12))
    target = np.column_stack([qpos[:, 7:9] + rng.uniform(-1.5, 1.5, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    # worlds 0/1: yaw errors of 0.3 and 0.05 rad, where lambda_turn is strictly between 0 and 1
    target[0, 2] = math.atan2(*_quat_to_mat(qpos[0, 10:14])[[1, 0], 0]) + 0.3
    target[1, 2] = math.atan2(*_quat_to_mat(qpos[1, 10:14])[[1, 0], 0]) - 0.05

    geom_xpos = np.repeat(qpos[:, None, 7:10], 4, 1)
    geom_xpos[:, 0] = 0.0
    geom_xmat = np.repeat(_quat_to_mat(qpos[:, 10:14])[:, None], 4, 1)
    geom_xmat[:, 0] = np.eye(3)
    geom_size = np.zeros((n, 4, 3))
    geom_size[:, 1] = rng.uniform(0.15, 0.25, (n, 3))
    geom_size[:, 2] = [0.001, 0.001, 0]
    geom_size[::2, 1] = [0.001, 0.001, 0.001]  # even worlds: the cylinder is the object
    ncyl = (n + 1) // 2
    geom_size[::2, 2, 0] = rng.uniform(0.15, 0.25, ncyl)  # radius
    geom_size[::2, 2, 1] = rng.uniform(0.2, 0.3, ncyl)  # half height
    aabb = np.zeros((n, 4, 2, 3))
    aabb[:, 3, 0] = [0.02, 0.0, -0.01]
    aabb[:, 3, 1] = [0.05, 0.05, 0.05]
    site_xpos = qpos[:, None, 7:10] + rng.uniform(-0.6, 0.6, (n, 3, 3))
    site_xpos[:, :, 2] = rng.uniform(0.0, 0.4, (n, 3))
    action = rng.uniform(-1.5, 1.5, (n, NACT))
    last_action = action + rng.normal(scale=0.2, size=(n, NACT))
    f32 = lambda a: wp.array(np.asarray(a, np.float32), dtype=float)  # noqa: E731
    m = SimpleNamespace(
        geom_type=wp.array(GEOM_TYPE, dtype=int),
        geom_size=wp.array(geom_size.astype(np.float32), dtype=wp.vec3),
        geom_aabb=wp.array(aabb.astype(np.float32), dtype=wp.vec3),
    )
    d = SimpleNamespace(
        qpos=f32(qpos),
        qvel=f32(qvel),
        site_xpos=wp.array(site_xpos.astype(np.float32), dtype=wp.vec3),
        geom_xpos=wp.array(geom_xpos.astype(np.float32), dtype=wp.vec3),
        geom_xmat=wp.array(geom_xmat.astype(np.float32), dtype=wp.mat33),
    )
    np_state = dict(
        qpos=qpos.astype(np.float32).astype(np.float64),
        qvel=qvel.astype(np.float32).astype(np.float64),
        target=target.astype(np.float32).astype(np.float64),
        geom_size=geom_size.astype(np.float32).astype(np.float64),
        aabb=aabb,
        site_xpos=site_xpos.astype(np.float32).astype(np.float64),
        action=action.astype(np.float32).astype(np.float64),
        last_action=last_action.astype(np.float32).astype(np.float64),
    )
    return m, d, f32(target), f32(action), f32(last_action), np_state


def _ref_geom_dist(p, gtype, size, aabb, pos, rot):
    local = rot.T @ (p - pos)
    if gtype == 6:
        return np.linalg.norm(local - np.clip(local, -size, size))
    if gtype == 5:
        r = np.hypot(local[0], local[1])
        return np.hypot(max(r - size[0], 0.0), max(abs(local[2]) - size[1], 0.0))
    c, h = aabb
    return np.linalg.norm((local - c) - np.clip(local - c, -h, h))


def _ref_terms(s, cfg, d_task, success, lo, hi):
    n = s["qpos"].shape[0]
    out = np.zeros((n, len(PLANNER_REWARD_TERMS)))
    for w in range(n):
        q = s["qpos"][w, 10:14] / np.linalg.norm(s["qpos"][w, 10:14])
        rot = _quat_to_mat(q)
        pos = s["qpos"][w, 7:10]
        dists = []
        for site in FOOT_SITES:
            p = s["site_xpos"][w, site]
            dists.append(
                min(
                    _ref_geom_dist(p, GEOM_TYPE[g], s["geom_size"][w, g], s["aabb"][w, g], pos, rot)
                    for g in OBJECT_GEOMS
                )
            )
        out[w, COL["r_foot_obj"]] = np.mean(np.exp(-np.array(dists) / cfg.sigma_fo))
        h = s["site_xpos"][w, FOOT_SITES, 2]
        out[w, COL["r_foot_contact"]] = np.mean(np.exp(-np.maximum(h - cfg.h_star, 0) / cfg.sigma_fh))
        delta = s["target"][w, :2] - pos[:2]
        dist = np.linalg.norm(delta)
        out[w, COL["r_obj_tar"]] = cfg.alpha * np.exp(-dist / cfg.sigma_tn) + (1 - cfg.alpha) / (
            1 + dist / (d_task[w] * cfg.sigma_tf)
        )
        e = _wrap(s["target"][w, 2] - math.atan2(rot[1, 0], rot[0, 0]))
        theta = abs(e)
        lt = np.clip(theta / cfg.sigma_1, 0, 1) if cfg.use_phase_weights else 1.0
        lp = np.exp(-((theta / cfg.sigma_2) ** 2)) if cfg.use_phase_weights else 1.0
        out[w, COL["r_obj_dir"]] = (s["qvel"][w, 6:8] @ delta / dist) * lp
        out[w, COL["r_obj_yaw"]] = np.exp(-(theta**2) / cfg.sigma_theta**2) * lt
        omega_z = (rot @ s["qvel"][w, 9:12])[2]
        if cfg.use_turn_reward:
            out[w, COL["r_obj_turn"]] = max(omega_z * np.tanh(e / cfg.sigma_e), 0.0) * lt
        g = rot.T @ np.array([0, 0, -1.0])
        out[w, COL["r_obj_tilt"]] = g[0] ** 2 + g[1] ** 2
        out[w, COL["r_termination"]] = float(success[w])
        out[w, COL["r_action_rate"]] = np.sum((s["action"][w] - s["last_action"][w]) ** 2)
        a = s["action"][w]
        out[w, COL["r_action_limits"]] = np.sum(np.maximum(lo - a, 0) + np.maximum(a - hi, 0))
    return out


LO = np.array([-0.5, -0.3, -1.0, 0.0, 0.0, -0.3, 0.0, -0.4, -0.3], np.float32)
HI = np.array([0.5, 0.3, 1.0, 0.5, 0.4, 0.1, 0.5, 0.0, 0.1], np.float32)


def _reward(cfg, n=NWORLD):
    return PlannerReward(
        n,
        cfg,
        object_qposadr=OBJ_QADR,
        object_dofadr=OBJ_DADR,
        foot_siteid=FOOT_SITES,
        object_geomid=OBJECT_GEOMS,
        action_low=LO,
        action_high=HI,
    )


def _run(cfg, seed=0):
    rng = np.random.default_rng(seed)
    m, d, target, action, last_action, s = _scene(rng)
    success = np.array([1, 0, 0, 1, 0, 0], np.int32)
    rew = _reward(cfg)
    rew.reset(wp.ones(NWORLD, dtype=int), d.qpos, target)
    rew.compute(m, d, target, action, last_action, wp.array(success, dtype=int))
    d_task = np.maximum(np.linalg.norm(s["target"][:, :2] - s["qpos"][:, 7:9], axis=1), cfg.d_task_min)
    return rew, _ref_terms(s, cfg, d_task, success, LO, HI), d_task, (m, d, target, action, last_action)


@pytest.mark.parametrize(
    "cfg",
    [
        PlannerRewardConfig(),
        PlannerRewardConfig(use_turn_reward=False),
        PlannerRewardConfig(use_phase_weights=False),
    ],
    ids=["helom", "no_turn_reward", "no_phase_weights"],
)
def test_terms_match_numpy(cfg):
    rew, ref, d_task, _ = _run(cfg)
    np.testing.assert_allclose(rew.d_task.numpy(), d_task, rtol=1e-5)
    np.testing.assert_allclose(rew.terms.numpy(), ref, rtol=2e-4, atol=2e-5)
    assert rew.terms_torch.shape == (NWORLD, 10)
    # the state exercises the interesting regimes
    assert (ref[:, COL["r_obj_turn"]] != 0).any() == cfg.use_turn_reward
    assert (ref[:, COL["r_action_limits"]] > 0).all() and (ref[:, COL["r_obj_tilt"]] > 0).all()


def test_foot_distance_buffer():
    rew, _, _, _ = _run(PlannerRewardConfig())
    dist = rew.foot_dist.numpy()
    assert dist.shape == (NWORLD, 2) and (dist >= 0).all()
    np.testing.assert_allclose(
        np.exp(-dist / 0.3).mean(1), rew.terms.numpy()[:, COL["r_foot_obj"]], rtol=1e-6
    )


def test_reward_sum_weights_dt_and_episode_sums():
    cfg = PlannerRewardConfig()
    rew, ref, _, args = _run(cfg)
    want_w = np.array([1, 0.8, 3, 1.5, 1, 0.4, -10, 10, -0.5, -1], np.float32)
    np.testing.assert_array_equal(cfg.weights(), want_w)
    weighted = ref * want_w * 0.02
    np.testing.assert_allclose(rew.reward.numpy(), weighted.sum(1), rtol=2e-4, atol=2e-5)
    np.testing.assert_allclose(rew.episode_sum.numpy(), weighted, rtol=2e-4, atol=2e-5)
    # one reward column per group of PLANNER_TERMS (the critics), in order of first appearance
    assert rew.groups == ("interaction", "goal", "regularization_terminal")
    for g, (_, names) in enumerate(rew.table.group_terms()):
        want = weighted[:, [COL[name] for name in names]].sum(1)
        np.testing.assert_allclose(rew.group_reward.numpy()[:, g], want, rtol=2e-4, atol=2e-5)
    m, d, target, action, last_action = args
    rew.compute(m, d, target, action, last_action, wp.array([1, 0, 0, 1, 0, 0], dtype=int))
    np.testing.assert_allclose(rew.episode_sum_torch.numpy(), 2 * weighted, rtol=2e-4, atol=2e-5)
    # reset worlds 1 and 4 only: sums zeroed there, d_task re-stored from the (moved) target
    moved = target.numpy().copy()
    moved[:, 0] += 5.0
    rew.reset(wp.array([0, 1, 0, 0, 1, 0], dtype=int), d.qpos, wp.array(moved, dtype=float))
    es = rew.episode_sum.numpy()
    np.testing.assert_array_equal(es[[1, 4]], 0)
    np.testing.assert_allclose(es[[0, 2, 3, 5]], 2 * weighted[[0, 2, 3, 5]], rtol=2e-4, atol=2e-5)
    obj = d.qpos.numpy()[:, 7:9]
    new_dt = np.linalg.norm(moved[:, :2] - obj, axis=1)
    old_dt = rew.d_task.numpy()
    np.testing.assert_allclose(old_dt[[1, 4]], new_dt[[1, 4]], rtol=1e-5)
    assert not np.allclose(old_dt[[0, 2]], new_dt[[0, 2]])


def test_terminal_reward_table_vs_text():
    """Table: 10 dt = 0.2 per success; text: +10 (termination_times_dt=False). Other terms keep dt."""
    base = PlannerRewardConfig()
    text = dataclasses.replace(base, termination_times_dt=False)
    r_tab, ref, _, _ = _run(base)
    r_txt, _, _, _ = _run(text)
    diff = r_txt.reward.numpy() - r_tab.reward.numpy()
    np.testing.assert_allclose(diff, ref[:, COL["r_termination"]] * (10.0 - 0.2), atol=1e-4)
    assert (
        text.term_dt()[COL["r_termination"]] == 1.0
        and (np.delete(text.term_dt(), COL["r_termination"]) == 0.02).all()
    )


def test_ablation_switches():
    off = PlannerRewardConfig(use_turn_reward=False)
    assert off.weights()[COL["r_obj_turn"]] == 0.0
    r_on, ref_on, _, _ = _run(PlannerRewardConfig())
    r_off, _, _, _ = _run(off)
    np.testing.assert_array_equal(r_off.terms.numpy()[:, COL["r_obj_turn"]], 0.0)
    np.testing.assert_allclose(
        r_on.reward.numpy() - r_off.reward.numpy(), 0.4 * 0.02 * ref_on[:, COL["r_obj_turn"]], atol=1e-5
    )
    # no phase weights: r_obj_yaw is the bare exp, r_obj_dir the bare projection
    r_np, _, _, _ = _run(PlannerRewardConfig(use_phase_weights=False))
    t_on, t_np = r_on.terms.numpy(), r_np.terms.numpy()
    assert t_np[0, COL["r_obj_yaw"]] > t_on[0, COL["r_obj_yaw"]]
    assert abs(t_np[0, COL["r_obj_dir"]]) >= abs(t_on[0, COL["r_obj_dir"]])


@wp.kernel
def _lambdas(theta: wp.array[float], out: wp.array2d[float]):
    i = wp.tid()
    out[i, 0] = lambda_turn(theta[i], 0.5)
    out[i, 1] = lambda_push(theta[i], 0.8)


def test_lambda_functions():
    theta = np.array([0.0, 0.1, 0.25, 0.5, 0.8, 1.0, np.pi], np.float32)
    out = wp.zeros((theta.size, 2), dtype=float)
    wp.launch(_lambdas, dim=theta.size, inputs=[wp.array(theta)], outputs=[out])
    lt, lp = out.numpy().T
    np.testing.assert_allclose(lt, np.clip(theta / 0.5, 0, 1), atol=1e-7)
    np.testing.assert_allclose(lp, np.exp(-((theta / 0.8) ** 2)), rtol=1e-6)
    np.testing.assert_allclose(lp[4], np.exp(-1.0), rtol=1e-6)  # theta_z = sigma_2
    assert lt[0] == 0.0 and lt[3] == 1.0 and lp[0] == 1.0


def test_rejects_bad_input():
    with pytest.raises(ValueError, match="planner_rewards.py PlannerReward: action_low"):
        PlannerReward(
            2,
            PlannerRewardConfig(),
            object_qposadr=7,
            object_dofadr=6,
            foot_siteid=[0, 1],
            object_geomid=[1],
            action_low=HI,
            action_high=LO,
        )
    rew = _reward(PlannerRewardConfig(), n=2)
    with pytest.raises(ValueError, match="target"):
        rew.reset(wp.ones(2, dtype=int), wp.zeros((2, 14), dtype=float), wp.zeros((2, 2), dtype=float))


def _termination_state(dxy, dyaw, tilt_deg, yaw0=2.9):
    """Object at (1, -1, 0.25) with yaw yaw0, tilted about a horizontal axis; target offset by dxy, dyaw."""
    n = len(dxy)
    qpos = np.zeros((n, 14), np.float64)
    qpos[:, 3] = 1
    qpos[:, 7:10] = [1.0, -1.0, 0.25]
    half = np.radians(tilt_deg) / 2
    axis = np.array([0.6, 0.8, 0.0])
    tilt = np.column_stack([np.cos(half), np.sin(half)[:, None] * axis])
    yq = _yaw_quat(np.full(n, yaw0))
    # q = tilt * yaw: tilt applied in the world after the yaw; the ZYX yaw is then not exactly yaw0,
    # so the target yaw is taken relative to the actual heading.
    w1, v1, w2, v2 = tilt[:, :1], tilt[:, 1:], yq[:, :1], yq[:, 1:]
    q = np.concatenate([w1 * w2 - np.sum(v1 * v2, 1, keepdims=True), w1 * v2 + w2 * v1 + np.cross(v1, v2)], 1)
    qpos[:, 10:14] = q
    rot = _quat_to_mat(q)
    heading = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
    target = np.column_stack([1.0 + np.asarray(dxy), np.full(n, -1.0), _wrap(heading + np.asarray(dyaw))])
    return wp.array(qpos.astype(np.float32), dtype=float), wp.array(target.astype(np.float32), dtype=float)


def test_success_tilt_timeout():
    cfg = PlannerTerminationConfig()
    assert cfg.max_episode_steps == 1250
    deg = math.radians
    # success x2, distance just out, yaw just out x2, 39 deg tilt at the target (success),
    # 41 deg tilt at the target (failure), timeout, success on the last step, tilt far from target
    dxy = [0.03, 0.049, 0.051, 0.0, 0.0, 0.0, 0.0, 0.2, 0.01, 1.0]
    dyaw = [deg(4.9), -deg(4.9), 0.0, deg(5.1), -deg(5.1), 0.0, 0.0, 0.0, 0.0, 0.0]
    tilt = [0.0, 0.0, 0.0, 0.0, 0.0, 39.0, 41.0, 0.0, 0.0, 45.0]
    steps = np.array([100, 200, 1, 1, 1, 10, 1, 1250, 1250, 3], np.int32)
    qpos, target = _termination_state(dxy, dyaw, tilt)
    term = PlannerTermination(len(dxy), cfg, object_qposadr=7)
    term.compute(qpos, target, wp.array(steps, dtype=int))
    np.testing.assert_array_equal(term.success.numpy(), [1, 1, 0, 0, 0, 1, 0, 0, 1, 0])
    np.testing.assert_array_equal(term.tilt.numpy(), [0, 0, 0, 0, 0, 0, 1, 0, 0, 1])
    np.testing.assert_array_equal(term.timeout.numpy(), [0, 0, 0, 0, 0, 0, 0, 1, 0, 0])
    np.testing.assert_array_equal(term.done_torch.numpy(), [1, 1, 0, 0, 0, 1, 1, 1, 1, 1])
    want_t = [2.0, 4.0, -1, -1, -1, 0.2, -1, -1, 25.0, -1]
    np.testing.assert_allclose(term.success_time.numpy(), want_t, rtol=1e-6)
    # the yaw test wraps: a target at heading + 2 pi - 3 deg is 3 deg away
    qpos, target = _termination_state([0.0], [2 * np.pi - deg(3.0)], [0.0])
    term1 = PlannerTermination(1, cfg, object_qposadr=7)
    term1.compute(qpos, target, wp.array([5], dtype=int))
    assert term1.success.numpy()[0] == 1


def test_foot_distance_on_real_model():
    """geom_size / geom_aabb / geom_xmat straight from mujoco_warp (layout and batching as used)."""
    xml = """
    <mujoco><worldbody>
      <site name="far" pos="1 0.5 0.4"/><site name="inside" pos="0.3 0.05 0.4"/>
      <body name="object" pos="0.3 0 0.4" euler="0 0 30">
        <freejoint/>
        <geom name="box" type="box" size="0.2 0.15 0.2"/>
        <geom name="cyl" type="cylinder" size="0.001 0.001"/>
      </body>
    </worldbody></mujoco>"""
    mjm = mujoco.MjModel.from_xml_string(xml)
    mjd = mujoco.MjData(mjm)
    mujoco.mj_forward(mjm, mjd)
    m = mjw.put_model(mjm)
    d = mjw.put_data(mjm, mjd, nworld=2, nconmax=8, njmax=16)
    rew = PlannerReward(
        2,
        PlannerRewardConfig(),
        object_qposadr=0,
        object_dofadr=0,
        foot_siteid=[0, 1],
        object_geomid=[0, 1],
        action_low=LO,
        action_high=HI,
    )
    target = wp.zeros((2, 3), dtype=float)
    act = wp.zeros((2, NACT), dtype=float)
    rew.compute(m, d, target, act, act, wp.zeros(2, dtype=int))
    rot = mjd.xmat[1].reshape(3, 3)
    want = _ref_geom_dist(mjd.site_xpos[0], 6, mjm.geom_size[0], None, mjd.xpos[1], rot)
    np.testing.assert_allclose(rew.foot_dist.numpy(), [[want, 0.0], [want, 0.0]], atol=1e-6)
    assert want > 0.3
