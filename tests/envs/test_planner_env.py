"""PlannerEnv (helom/envs/planner/) on Warp's CPU device (build_planner: tests/train/): shapes, the
action mapping, resets, outcomes, probes, objects, state and progress checkpoints, friction, non-finite
worlds. The disturbance: test_planner_disturb.py; graph against eager steps: test_planner_graph.py.

The frozen controller is a small random network exported exactly as `OnPolicyRunner.export` does
(tests/envs/planner_common.py), so the loading path is the real one.
"""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest
import torch
import warp as wp
from planner_common import N
from planner_common import to_np as _np
from planner_common import wrap as _wrap
from planner_common import yaw as _yaw

from helom import ASSETS
from helom.envs.planner import (
    OUTCOME_FALL,
    OUTCOME_SUCCESS,
    OUTCOME_TILT,
    REWARD_GROUPS,
    FrozenPolicy,
    PlannerEnv,
    PlannerEnvConfig,
)
from helom.envs.planner_train import load_frozen_policy
from helom.objects import BOX, ObjectParams, ObjectRanges, object_batch_arrays
from helom.rl.env import check_env
from kernels.planner_obs import pack_object_params
from kernels.planner_rewards import PLANNER_REWARD_TERMS

COL = {name: k for k, name in enumerate(PLANNER_REWARD_TERMS)}


@pytest.fixture(scope="module")
def env(controller_dir) -> PlannerEnv:
    return PlannerEnv(PlannerEnvConfig(num_envs=N, seed=3), load_frozen_policy(controller_dir))


def _expected_command(env: PlannerEnv, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    raw = env.command_offset + env.command_scale * a
    cmd = np.clip(raw, env.command_low, env.command_high)
    yl, yr = cmd[:, 4].copy(), cmd[:, 7].copy()
    bad = yr >= yl - env.min_foot_sep
    mid = 0.5 * (yl + yr)
    half = 0.5 * env.min_foot_sep + 0.001
    cmd[bad, 4], cmd[bad, 7] = mid[bad] + half, mid[bad] - half
    return raw, cmd


# ---------------------------------------------------------------------------------------------------------


def test_shapes_and_keys(env):
    check_env(env, ["policy", "critic"])
    assert env.obs_dims == {"policy": 81, "critic": 101}
    assert env.num_actions == 9 and env.max_episode_length == 1250 and env.dt == pytest.approx(0.02)
    obs = env.reset()
    assert obs["policy"].shape == (N, 81) and obs["critic"].shape == (N, 101)
    obs, rew, done, extras = env.step(torch.zeros(N, 9))
    assert rew.shape == (N, len(REWARD_GROUPS)) and done.shape == (N,) and done.dtype == torch.bool
    assert extras["time_outs"].shape == (N,) and extras["time_outs"].dtype == torch.bool
    assert set(extras["episode"]) == set(PLANNER_REWARD_TERMS)
    assert {
        "success_rate",
        "tilt_rate",
        "fall_rate",
        "timeout_rate",
        "curriculum_level_y",
        "final_distance_m",
        "final_yaw_error_rad",
    } <= set(extras["log"])
    for v in (*obs.values(), rew):
        assert torch.isfinite(v).all()
    torch.testing.assert_close(obs["critic"][:, :81], obs["policy"])
    torch.testing.assert_close(obs["critic"][:, 81:], env.priv.priv_torch)
    torch.testing.assert_close(obs["policy"][:, 12:], env.core.obs.obs_torch)
    # the reward columns are the group sums of the weighted terms
    w = env.reward.cfg.weights() * env.reward.cfg.term_dt()
    terms = _np(env.reward.terms_torch) * w
    for g, (_, names) in enumerate(REWARD_GROUPS):
        np.testing.assert_allclose(
            _np(rew[:, g]), terms[:, [COL[n] for n in names]].sum(1), rtol=1e-5, atol=1e-7
        )
    np.testing.assert_allclose(_np(rew.sum(1)), _np(env.reward.reward_torch), rtol=1e-5, atol=1e-7)


def test_command_is_the_clipped_action_mapping(env):
    env.reset()
    rng = np.random.default_rng(0)
    a = rng.uniform(-2.0, 2.0, size=(N, 9)).astype(np.float32)
    a[0, 4], a[0, 7] = -1.0, 1.0  # left foot in, right foot in: violates the separation constraint
    obs, _, done, _ = env.step(torch.as_tensor(a))
    assert not done.any()
    raw, cmd = _expected_command(env, a.astype(np.float64))
    np.testing.assert_allclose(_np(env.command_raw_t), raw, atol=1e-5)
    np.testing.assert_allclose(_np(env.command_t), cmd, atol=1e-5)
    assert cmd[0, 7] < cmd[0, 4] - env.min_foot_sep
    # the controller saw it (last 9 entries of o_t^c, scale 1), and r_action_limits is the unclipped excess
    np.testing.assert_allclose(_np(obs["policy"][:, -9:]), cmd, atol=1e-5)
    excess = np.maximum(env.command_low - raw, 0) + np.maximum(raw - env.command_high, 0)
    np.testing.assert_allclose(
        _np(env.reward.terms_torch[:, COL["r_action_limits"]]), excess.sum(1), atol=1e-5
    )
    # a_p = 0 is the default command (zero velocity, default feet)
    raw0, cmd0 = _expected_command(env, np.zeros((1, 9)))
    np.testing.assert_allclose(cmd0[0], env.command_default, atol=1e-6)


def _object_params_from_env(env: PlannerEnv) -> ObjectParams:
    m = env.core.sim
    gf = _np(m.model_view("geom_friction"))
    size = _np(env.object_size_t)
    typ = env.object_type_t.cpu().numpy().astype(np.int32)
    mass = _np(m.model_view("body_mass"))[:, env.object_body]
    com = _np(m.model_view("body_ipos"))[:, env.object_body]
    inertia = _np(m.model_view("body_inertia"))[:, env.object_body]
    return ObjectParams(
        type=typ,
        size=size,
        mass=mass,
        friction=gf[:, env.box_geom, 0],
        ground_friction=gf[:, env.ground_geom, 0],
        com_offset=com,
        inertia=inertia,
        restitution=np.zeros(N),
    )


def test_resets_place_object_target_and_robot_in_range(env):
    cfg, r = env.cfg, env.cfg.objects
    half_ws = 0.5 * cfg.workspace_size - cfg.workspace_margin
    types = []
    for _ in range(3):
        env.reset()
        qpos = _np(env.core.sim.t.qpos)
        oq, bq = env.object_qposadr, env.core.base_qposadr
        size, typ = _np(env.object_size_t), env.object_type_t.cpu().numpy()
        types.append(typ.copy())
        p = _object_params_from_env(env)
        # object table ranges, the cylinder keeps its width as diameter
        assert ((size[:, 1] >= r.width[0]) & (size[:, 1] <= r.width[1])).all()
        assert ((size[:, 2] >= r.height[0]) & (size[:, 2] <= r.height[1])).all()
        box = typ == BOX
        assert ((size[box, 0] >= r.length[0]) & (size[box, 0] <= r.length[1])).all()
        np.testing.assert_allclose(size[~box, 0], size[~box, 1])
        assert ((p.mass >= r.mass[0]) & (p.mass <= r.mass[1])).all()
        assert ((p.friction >= r.friction[0]) & (p.friction <= r.friction[1])).all()
        assert (
            (p.ground_friction >= r.ground_friction[0]) & (p.ground_friction <= r.ground_friction[1])
        ).all()
        # the per-world Model fields are exactly what helom.objects writes for these parameters
        ref = object_batch_arrays(
            p, env.core.sim.mjm, env.object_body, env.box_geom, env.cylinder_geom, env.ground_geom
        )
        og = [env.box_geom, env.cylinder_geom]
        for name, idx in (
            ("geom_size", og),
            ("geom_rbound", og),
            ("geom_aabb", og),
            ("body_subtreemass", [0, env.object_body]),
            ("body_invweight0", [env.object_body]),
            ("dof_invweight0", list(range(env.object_dofadr, env.object_dofadr + 6))),
        ):
            got = _np(env.core.sim.model_view(name))[:, idx]
            np.testing.assert_allclose(got, ref[name][:, idx], rtol=2e-5, atol=1e-6, err_msg=name)
        packed = pack_object_params(p.size, p.mass, p.com_offset, p.inertia, p.restitution, p.friction)
        np.testing.assert_allclose(_np(env.object_params_t), packed, rtol=1e-5, atol=1e-6)
        # object upright on the ground, object and target inside the workspace
        np.testing.assert_allclose(qpos[:, oq + 2], 0.5 * size[:, 2] + cfg.drop_height, atol=1e-6)
        np.testing.assert_allclose(qpos[:, oq + 4 : oq + 6], 0.0, atol=1e-7)
        tgt = _np(env.target_t)
        obj = qpos[:, oq : oq + 2]
        assert (np.abs(obj) <= half_ws + 1e-5).all() and (np.abs(tgt[:, :2]) <= half_ws + 1e-5).all()
        # displacement from curriculum level 0: |dy| <= 0.6 m, |dx| <= 0.2 m, |dyaw| <= 36 deg
        d = tgt[:, :2] - obj
        assert (np.abs(d[:, 1]) <= 0.6 + 1e-5).all() and (
            np.abs(d[:, 0]) <= 0.2 * cfg.target_x_max + 1e-5
        ).all()
        dyaw = _wrap(tgt[:, 2] - _yaw(qpos[:, oq + 3 : oq + 7]))
        assert (np.abs(dyaw) <= 0.2 * np.pi + 1e-4).all()
        np.testing.assert_allclose(
            _np(env.reward.d_task_torch), np.maximum(np.linalg.norm(d, axis=1), 0.1), rtol=1e-5
        )
        # robot: object ahead of it, its near side reach_gap beyond the robot's front-most point
        ryaw = _yaw(qpos[:, bq + 3 : bq + 7])
        fwd = np.stack([np.cos(ryaw), np.sin(ryaw)], 1)
        left = np.stack([-fwd[:, 1], fwd[:, 0]], 1)
        rel = obj - qpos[:, bq : bq + 2]
        ahead, lat = (rel * fwd).sum(1), (rel * left).sum(1)
        oyaw = _yaw(qpos[:, oq + 3 : oq + 7])
        ext = np.where(
            box,
            np.abs(np.cos(ryaw - oyaw)) * size[:, 0] / 2 + np.abs(np.sin(ryaw - oyaw)) * size[:, 1] / 2,
            size[:, 1] / 2,
        )
        gap = ahead - env.front_reach - ext
        assert ((gap >= cfg.reach_gap[0] - 1e-5) & (gap <= cfg.reach_gap[1] + 1e-5)).all(), gap
        assert ((lat >= cfg.reach_lateral[0] - 1e-5) & (lat <= cfg.reach_lateral[1] + 1e-5)).all()
        assert 0.45 < env.front_reach < 0.65
        # robot and command start fresh
        np.testing.assert_allclose(_np(env.command_t), np.tile(env.command_default, (N, 1)), atol=1e-6)
        step = env.episode_step.numpy()  # 0, or the staggered start of a first episode
        assert (step == env.episode_start.numpy()).all() and (env.core.last_action.numpy() == 0).all()
        np.testing.assert_allclose(_np(env.core.sim.t.qvel), 0.0)
    # boxes and cylinders 1:1, alternating per world from one episode to the next
    types = np.array(types)
    assert (types.sum(1) == N // 2).all()
    assert (types[1:] != types[:-1]).all()


def _teleport_object(env: PlannerEnv, w: int, xy: np.ndarray, yaw: float, tilt: float = 0.0) -> None:
    qpos, qvel = env.core.sim.t.qpos, env.core.sim.t.qvel
    oq, od = env.object_qposadr, env.object_dofadr
    qz = np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
    qx = np.array([math.cos(tilt / 2), math.sin(tilt / 2), 0, 0])
    w0, x0, y0, z0 = qz
    w1, x1, y1, z1 = qx
    q = [
        w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
        w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
        w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
        w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
    ]
    qpos[w, oq : oq + 2] = torch.as_tensor(xy, dtype=qpos.dtype)
    qpos[w, oq + 3 : oq + 7] = torch.as_tensor(q, dtype=qpos.dtype)
    qvel[w, od : od + 6] = 0.0


def test_success_path_and_terminal_reward(env):
    env.reset()
    qpos = _np(env.core.sim.t.qpos)
    bq = env.core.base_qposadr
    ryaw = _yaw(qpos[0, bq + 3 : bq + 7])
    goal = qpos[0, bq : bq + 2] + 2.5 * np.array([math.cos(ryaw), math.sin(ryaw)])  # clear of the robot
    env.target_t[0] = torch.tensor([goal[0], goal[1], 0.3])
    _teleport_object(env, 0, goal, 0.3)
    _, rew, done, _ = env.step(torch.zeros(N, 9))
    assert env.termination.success_torch[0] == 1 and env.reached_t[0] == 1
    assert env.reward.terms_torch[0, COL["r_termination"]] == 1.0
    assert (env.reward.terms_torch[1:, COL["r_termination"]] == 0.0).all()
    # terminal reward 10 dt in the regularization + terminal column
    cfg = env.reward.cfg
    w = cfg.weights() * cfg.term_dt()
    terms = _np(env.reward.terms_torch[0])
    others = sum(w[COL[n]] * terms[COL[n]] for n in REWARD_GROUPS[2][1] if n != "r_termination")
    assert float(rew[0, 2]) - others == pytest.approx(10.0 * 0.02, rel=1e-5)
    assert not done[0]  # training default: hold in the band until 25 s
    assert env.success_time_t[0] == pytest.approx(0.02)
    # evaluation mode ends the episode at success and records the first entry time
    env.set_end_on_success(True)
    try:
        _, _, done, extras = env.step(torch.zeros(N, 9))
    finally:
        env.set_end_on_success(False)
    assert done[0] and not extras["time_outs"][0]
    assert env.last_outcome_t[0] == OUTCOME_SUCCESS and env.last_time_t[0] == pytest.approx(0.02)
    assert env.last_distance_t[0] < 0.05 and env.last_yaw_error_t[0] < math.radians(5.0)
    assert env.episode_step_t[0] == 0 and env.reached_t[0] == 0  # reset for the next episode


def test_tilt_and_fall_end_the_episode(env):
    env.reset()
    qpos = env.core.sim.t.qpos
    oq, bq = env.object_qposadr, env.core.base_qposadr
    xy = _np(qpos[1, oq : oq + 2])
    _teleport_object(env, 1, xy, 0.0, tilt=math.radians(60.0))
    qpos[2, bq + 2] = 0.03  # base on the ground: fallen
    far = float(np.linalg.norm(xy - _np(env.target_t[1, :2])))
    _, _, done, extras = env.step(torch.zeros(N, 9))
    assert env.last_distance_t[1] == pytest.approx(far, abs=0.02)  # the episode's end, before the reset
    assert extras["log"]["final_distance_m"] > 0.0
    assert done[1] and done[2] and not extras["time_outs"][1:3].any()
    assert env.last_outcome_t[1] == OUTCOME_TILT and env.last_outcome_t[2] == OUTCOME_FALL
    assert not done[3]


def test_timeout_is_bootstrapped(env):
    env.reset()
    env.episode_step_t[3] = env.max_episode_length - 1
    _, _, done, extras = env.step(torch.zeros(N, 9))
    assert done[3] and extras["time_outs"][3] and not extras["time_outs"][:3].any()


def test_robot_probes_cover_every_collision_geom(env):
    from helom.envs.planner.disturb import RobotProbes

    mjm = env.core.sim.mjm
    probes = RobotProbes.of(mjm, env.robot_geoms, "cpu")
    geoms = set(probes.geom.numpy().tolist())
    robot = {g for g in range(mjm.ngeom) if mjm.geom_bodyid[g] != 0 and g not in set(env.object_geoms)}
    colliding = {g for g in robot if mjm.geom_contype[g] or mjm.geom_conaffinity[g]}
    assert geoms == colliding and "chassis" in {mjm.geom(g).name for g in geoms}
    off, geom = probes.offset.numpy(), probes.geom.numpy()
    for g in geoms:  # probes span the geom (capsule axis / box face) no sparser than 5 cm
        pts = off[geom == g]
        span = pts.max(0) - pts.min(0)
        sz = mjm.geom_size[g]
        if mjm.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
            assert span[2] == pytest.approx(2 * sz[1], abs=1e-6) and len(pts) >= 2 * sz[1] / 0.05 + 1
        if mjm.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            np.testing.assert_allclose(span[:2], 2 * sz[:2], atol=1e-6)


def test_irregular_object_scene(controller_dir):
    folder = ASSETS / "objects" / "L_s161576974_6cbb6a0ec4"
    env = PlannerEnv(
        PlannerEnvConfig(num_envs=2, seed=1, irregular_object=str(folder)), load_frozen_policy(controller_dir)
    )
    mjm = env.core.sim.mjm
    assert all(mjm.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH for g in env.object_geoms)
    obs = env.reset()
    obs, rew, _, _ = env.step(torch.zeros(2, 9))
    assert torch.isfinite(obs["critic"]).all() and torch.isfinite(rew).all()
    priv = _np(env.object_params_t)
    np.testing.assert_allclose(priv[:, :3], np.tile(env.irregular.size, (2, 1)), rtol=1e-6)
    gf = _np(env.core.sim.model_view("geom_friction"))
    np.testing.assert_allclose(gf[:, env.object_geoms[0], 0], priv[:, -1], rtol=1e-6)
    r = env.cfg.objects
    assert ((priv[:, -1] >= r.friction[0]) & (priv[:, -1] <= r.friction[1])).all()


def test_controller_mismatch_is_rejected(controller_dir):
    pol = load_frozen_policy(controller_dir)
    bad = FrozenPolicy(pol.module, 70, pol.num_actions, pol.history_length, {}, "bad.pt")
    with pytest.raises(ValueError, match="bad.pt: takes obs_dim=70"):
        PlannerEnv(PlannerEnvConfig(num_envs=1), bad)
    with pytest.raises(FileNotFoundError):
        load_frozen_policy(controller_dir / "missing.pt")
    info = json.loads((controller_dir / "policy.json").read_text())
    info["env"]["kp"] = 50.0  # trained with other gains
    other = FrozenPolicy(pol.module, pol.obs_dim, pol.num_actions, pol.history_length, info, "other.pt")
    with pytest.raises(ValueError, match="other.pt: sidecar env.kp"):
        PlannerEnv(PlannerEnvConfig(num_envs=1), other)


def test_default_objects_are_the_papers_table():
    assert ObjectRanges() == PlannerEnvConfig().objects


def test_state_dict_roundtrip_is_exact(env):
    env.reset()
    env.step(torch.zeros(N, 9))
    state = env.state_dict()
    a = torch.randn(N, 9, generator=torch.Generator().manual_seed(1))
    first = [t.clone() for t in (env.step(a)[0]["critic"], env.rewards_t, env.core.sim.t.qpos)]
    env.step(torch.randn(N, 9))  # move on, then go back
    env.load_state_dict(state)
    again = (env.step(a)[0]["critic"], env.rewards_t, env.core.sim.t.qpos)
    for x, y in zip(first, again, strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=0)
    # a full checkpoint keeps the curriculum's episodes-since-change; one written before it existed
    # loads with 0 (the level then waits one generation, kernels/curriculum.py)
    assert "curriculum_since" in state
    since = wp.to_torch(env.curriculum.since)
    since.fill_(5.0)
    env.load_state_dict(state)
    torch.testing.assert_close(since, state["curriculum_since"].to(since.device))
    since.fill_(5.0)
    env.load_state_dict({k: v for k, v in state.items() if k != "curriculum_since"})
    assert bool((since == 0).all())
    # the training disturbance's flags are state; a checkpoint from before them leaves them as they are
    assert {"disturbed", "disturb_draw"} <= set(state)
    env.disturbed.fill_(1)
    env.load_state_dict({k: v for k, v in state.items() if k not in ("disturbed", "disturb_draw")})
    assert (env.disturbed.numpy() == 1).all()
    env.disturbed.assign(1 - state["disturbed"].numpy())  # the other value in every world
    env.load_state_dict(state)
    np.testing.assert_array_equal(env.disturbed.numpy(), state["disturbed"].numpy())


def test_first_episodes_are_staggered_and_count_from_their_own_start(env):
    from kernels.planner_outcome import OUTCOME_SUCCESS, finish_planner_episodes, planner_outcome

    env.reset()
    start = env.episode_start.numpy()
    assert env.cfg.stagger_episodes and (env.episode_step.numpy() == start).all()
    assert ((start >= 0) & (start < env.max_episode_length)).all() and len(set(start.tolist())) > 1
    # a world 100 steps into the limit that began at step 60 succeeds after 40 steps: time and length
    # are its own episode's (the kernels on their own, one world)
    i = lambda *v: wp.array(v, dtype=int)  # noqa: E731
    reached, success_time = i(0), wp.array([-1.0], dtype=float)
    outs = [i(0), reached, success_time, i(0), i(0), wp.zeros((1, 2), dtype=float)]
    wp.launch(
        planner_outcome, dim=1, inputs=[1250, 0.02, i(1), i(100), i(60), i(0), i(1), i(0)], outputs=outs
    )
    assert success_time.numpy()[0] == pytest.approx(40 * 0.02)
    last = [wp.zeros(1, dtype=float), i(0), wp.zeros(1, dtype=float), i(0), wp.zeros((1, 1), dtype=float)]
    last += [wp.zeros(1, dtype=float), wp.zeros(1, dtype=float)]
    ins = [i(1), reached, success_time, i(0), i(0), i(100), i(60), wp.zeros((1, 1), dtype=float)]
    wp.launch(finish_planner_episodes, dim=1, inputs=[*ins, wp.zeros(1), wp.zeros(1)], outputs=last)
    assert last[1].numpy()[0] == OUTCOME_SUCCESS and last[3].numpy()[0] == 40
    assert last[2].numpy()[0] == pytest.approx(0.8)


def test_progress_state_keeps_the_curriculum_and_skips_other_shapes(env):
    # A light checkpoint keeps only progress_state(): a run resumed on a bare machine must start at
    # the levels it had reached, not at level 0 (it took the HeLoM run 290 iterations to reach level 1).
    c = env.curriculum
    before = {k: v.clone() for k, v in env.progress_state().items()}
    state = {k: v.clone() for k, v in before.items()}
    state["curriculum_level"].fill_(3)
    state["curriculum_ema"].fill_(0.25)
    env.load_progress_state(state)
    assert bool((c.level_torch == 3).all()) and bool((wp.to_torch(c.ema) == 0.25).all())
    state["curriculum_level"] = torch.zeros(7, 7, dtype=torch.int32)
    with pytest.warns(UserWarning, match="curriculum_level"):
        env.load_progress_state(state)
    assert bool((c.level_torch == 3).all())  # of another shape: left as it was
    env.load_progress_state(before)
    torch.testing.assert_close(c.level_torch.cpu(), before["curriculum_level"])


def test_average_friction_combine_sets_the_object_ground_contact(controller_dir):
    """friction_combine="average" (PhysX's rule): the object-ground contacts MuJoCo builds carry
    (mu_object + mu_ground) / 2, while the privileged observation keeps mu_object; "max" is MuJoCo's."""
    policy = load_frozen_policy(controller_dir)
    for combine in ("average", "max"):
        e = PlannerEnv(PlannerEnvConfig(num_envs=N, seed=7, friction_combine=combine), policy)
        e.reset()
        for _ in range(15):  # the object is dropped from a few cm at reset: let it land
            e.step(torch.zeros(N, 9))
        sim = e.core.sim
        gf = _np(sim.model_view("geom_friction"))[:, :, 0]
        mu_obj = _np(e.object_params_t)[:, -1]
        mu_ground = gf[:, e.ground_geom]
        want = 0.5 * (mu_obj + mu_ground) if combine == "average" else np.maximum(mu_obj, mu_ground)
        n = int(sim.d.nacon.numpy()[0])
        geom = sim.d.contact.geom.numpy()[:n]
        world = sim.d.contact.worldid.numpy()[:n]
        fric = sim.d.contact.friction.numpy()[:n, 0]
        obj = np.isin(geom, e.object_geoms).any(1) & (geom == e.ground_geom).any(1)
        assert obj.sum() >= N, (combine, obj.sum())  # every object rests on the ground
        np.testing.assert_allclose(fric[obj], want[world[obj]], rtol=1e-5, err_msg=combine)
        assert ((mu_obj >= 0.3) & (mu_obj <= 0.8)).all()  # the paper's object table, both ways
    with pytest.raises(ValueError, match="friction_combine: 'mean'"):
        PlannerEnv(PlannerEnvConfig(num_envs=1, friction_combine="mean"), policy)


def test_nonfinite_world_ends_as_a_fall_and_is_reset(env):
    """A world whose physics blows up ends as a failed episode (a fall, no bootstrap), pays no reward,
    is counted in extras["nonfinite"] and starts over inside the same step; the others are untouched."""
    env.reset()
    env.step(torch.zeros(N, 9))
    env.core.sim.t.qvel[1, :] = float("nan")
    obs, rew, done, extras = env.step(torch.zeros(N, 9))
    assert extras["nonfinite"].tolist() == [0, 1, 0, 0]
    assert bool(done[1]) and not bool(extras["time_outs"][1]) and not done[[0, 2, 3]].any()
    assert float(rew[1].abs().sum()) == 0.0 and torch.isfinite(rew).all()
    assert int(env.last_outcome_t[1]) == OUTCOME_FALL and float(env.last_sum_t[1].abs().sum()) == 0.0
    assert torch.isfinite(obs["critic"]).all() and torch.isfinite(env.core.sim.t.qpos).all()
    assert int(env.episode_step_t[1]) == 0 and bool(env.fresh_t[1])
    assert all(torch.isfinite(v).all() for v in extras["episode"].values())
