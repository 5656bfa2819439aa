"""The Fig. 5 disturbance of PlannerEnv (helom/envs/planner/disturb.py) on Warp's CPU device: the
evaluation's mid-push shift and turn, the training episodes' share (PlannerEnvConfig.disturb_prob), and
where the object lands relative to the front feet. Inside a CUDA graph: test_planner_graph.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import warp as wp
from planner_common import N
from planner_common import to_np as _np
from planner_common import wrap as _wrap
from planner_common import yaw as _yaw

from helom.envs.planner import PlannerEnv, PlannerEnvConfig
from helom.envs.planner_train import load_frozen_policy


@pytest.fixture(scope="module")
def env(controller_dir) -> PlannerEnv:
    return PlannerEnv(PlannerEnvConfig(num_envs=N, seed=3), load_frozen_policy(controller_dir))


def test_disturbance_shifts_and_turns_the_object(env):
    env.reset()
    env.step(torch.zeros(N, 9))
    qpos0 = _np(env.core.sim.t.qpos)
    oq = env.object_qposadr
    env.disturbed.zero_()
    env.disturb_midway(seed=1, fraction=100.0)  # fires at once
    qpos1 = _np(env.core.sim.t.qpos)
    assert (env.disturbed.numpy() == 1).all()
    shift = qpos1[:, oq : oq + 2] - qpos0[:, oq : oq + 2]
    # shift = sideways (perpendicular to object -> target) + k 5 cm away from the robot base, k in 0..8
    to_target = _np(env.target_t[:, :2]) - qpos0[:, oq : oq + 2]
    perp = np.stack([-to_target[:, 1], to_target[:, 0]], 1) / np.linalg.norm(to_target, axis=1)[:, None]
    bq = env.core.base_qposadr
    away = qpos0[:, oq : oq + 2] - qpos0[:, bq : bq + 2]
    away /= np.linalg.norm(away, axis=1)[:, None]
    for w in range(N):
        side, k = np.linalg.solve(np.stack([perp[w], 0.05 * away[w]], 1), shift[w])
        assert 0.2 - 1e-4 <= abs(side) <= 0.4 + 1e-4
        assert abs(k - round(k)) < 1e-3 and 0 <= round(k) <= 8
    turn = np.abs(_wrap(_yaw(qpos1[:, oq + 3 : oq + 7]) - _yaw(qpos0[:, oq + 3 : oq + 7])))
    assert ((turn >= math.radians(20) - 1e-4) & (turn <= math.radians(45) + 1e-4)).all()
    env.disturb_midway(seed=1, fraction=100.0)  # once per arming
    np.testing.assert_allclose(_np(env.core.sim.t.qpos), qpos1)


def test_training_episodes_meet_the_disturbance_at_their_share(controller_dir, env):
    # PlannerEnvConfig.disturb_prob: armed per episode at reset, applied inside the step (at the
    # latest at step 400); the evaluations' env (disturb_prob 0) never arms nor fires it itself
    with pytest.raises(ValueError, match="PlannerEnvConfig.disturb_prob: 1.5"):
        PlannerEnv(PlannerEnvConfig(num_envs=N, disturb_prob=1.5), load_frozen_policy(controller_dir))
    denv = PlannerEnv(
        PlannerEnvConfig(num_envs=N, seed=3, disturb_prob=1.0), load_frozen_policy(controller_dir)
    )
    denv.reset()
    assert (denv.disturbed.numpy() == 0).all() and (denv.disturb_draw.numpy() == 1).all()
    oq = denv.object_qposadr
    denv.episode_step.assign(np.full(N, 398, np.int32))  # the next step is the 399th: not yet
    denv.step(torch.zeros(N, 9))
    assert (denv.disturbed.numpy() == 0).all()
    before = _np(denv.core.sim.t.qpos)[:, oq : oq + 2]
    obs, *_ = denv.step(torch.zeros(N, 9))
    moved = np.linalg.norm(_np(denv.core.sim.t.qpos)[:, oq : oq + 2] - before, axis=1)
    assert (denv.disturbed.numpy() == 1).all() and (moved >= 0.2 - 1e-4).all()
    # the step's observation already sees the moved object: recomputed from the state, it is the same
    seen = obs["policy"].clone()
    denv.observe()
    np.testing.assert_allclose(_np(denv.obs.obs_torch), _np(seen), atol=1e-6)
    # a share of the episodes: about half of 64 new episodes armed at 0.5, drawn anew at each reset
    half = PlannerEnv(
        PlannerEnvConfig(num_envs=64, seed=3, disturb_prob=0.5), load_frozen_policy(controller_dir)
    )
    half.reset()
    first = half.disturbed.numpy().copy()
    assert 20 <= (first == 0).sum() <= 44 and (half.disturb_draw.numpy() == 1).all()
    half.reset()
    assert (half.disturb_draw.numpy() == 2).all() and (half.disturbed.numpy() != first).any()
    # disturb_prob 0 (every evaluation): resets leave the flag and the draw counter alone
    env.disturbed.fill_(1)
    env.reset()
    env.step(torch.zeros(N, 9))
    assert (env.disturbed.numpy() == 1).all() and (env.disturb_draw.numpy() == 0).all()


def test_disturbance_lands_clear_of_the_front_feet():
    # One world, kernels alone: base at the origin, a 0.4 x 0.35 box at (1, 0), target (3, 0), the
    # sideways jump 0.3 m, no turn; two point probes ("feet"). A probe by the drawn spot sends the
    # object to the other side; probes on both sides, further away.
    from helom.envs.planner.disturb import disturb_object_midway

    def land(feet, turn=0.0):
        qpos = np.zeros((1, 14), np.float32)
        qpos[0, 3] = qpos[0, 10] = 1.0  # unit quaternions
        qpos[0, 7] = 1.0
        q = wp.array(qpos, dtype=float)
        xpos = wp.array(np.array([[[x, y, 0.02] for x, y in feet]], np.float32), dtype=wp.vec3)
        probes = [wp.array([0, 1], dtype=int), wp.zeros(2, dtype=wp.vec3), wp.zeros(2, dtype=float)]
        ins = [5, 0, 7, 6, *probes, 100.0, 400, wp.vec2(0.3, 0.3), wp.vec2(turn, turn)]
        ins += [0.05, 0.05, 8, wp.array([[3.0, 0.0, 0.0]], dtype=float), wp.array([2.0], dtype=float)]
        size = wp.array([wp.vec3(0.4, 0.35, 0.5)], dtype=wp.vec3)
        ins += [wp.array([10], dtype=int), wp.array([0], dtype=int), size, wp.zeros(1, dtype=int)]
        outs = [q, wp.zeros((1, 12), dtype=float), wp.zeros(1, dtype=int)]
        xmat = wp.array(np.tile(np.eye(3, dtype=np.float32), (1, 2, 1, 1)), dtype=wp.mat33)
        wp.launch(disturb_object_midway, dim=1, inputs=[*ins, xpos, xmat], outputs=outs)
        return q.numpy()[0, 7:9]

    free = land([(-1.0, 0.0), (-1.0, 0.1)])  # feet far behind: the drawn side, as drawn
    np.testing.assert_allclose([free[0], abs(free[1])], [1.0, 0.3], atol=1e-5)
    np.testing.assert_allclose(land([(0.9, 0.3), (-1.0, 0.0)]), [1.0, -0.3], atol=1e-5)  # +y blocked
    np.testing.assert_allclose(land([(-1.0, 0.0), (0.9, -0.3)]), [1.0, 0.3], atol=1e-5)  # -y blocked
    both = land([(0.78, 0.3), (0.78, -0.3)])  # both sides blocked until 5 cm further away
    np.testing.assert_allclose([both[0], abs(both[1])], [1.05, 0.3], atol=1e-5)
    # the landing check uses the turned footprint: 5.5 cm behind the box turned 90 deg (its 0.35 m side
    # along x) is clear, 3 cm behind the unturned one is not (it goes 5 cm further away)
    wide = [(0.77, 0.3), (0.77, -0.3)]
    np.testing.assert_allclose(land(wide)[0], 1.05, atol=1e-5)
    turned = land(wide, turn=math.pi / 2)
    np.testing.assert_allclose([turned[0], abs(turned[1])], [1.0, 0.3], atol=1e-5)
