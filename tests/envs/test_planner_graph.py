"""PlannerEnv steps from graphs against eager steps: Warp's CPU graphs ("segments"), a failed capture
(eager fallback with a warning) and, on a GPU, the whole step as one CUDA graph, the training
disturbance inside it."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import warp as wp
from capture_stubs import FailingCapture
from planner_common import N

from helom.envs.planner import PlannerEnv, PlannerEnvConfig
from helom.envs.planner_train import load_frozen_policy
from kernels.planner_rewards import PlannerTerminationConfig


@pytest.mark.parametrize("fail", [False, True], ids=["captured", "capture_fails"])
def test_graph_steps_match_eager_steps(controller_dir, monkeypatch, fail):
    """The step run from graphs (Warp's CPU graphs here: the "segments" mode, the network eager between
    the captured Warp parts) gives bit-identical states; a failed capture costs a warning, not the run,
    and the step's work is still done once per call."""
    policy = load_frozen_policy(controller_dir)
    cfg = PlannerEnvConfig(
        num_envs=N,
        seed=5,
        termination=PlannerTerminationConfig(episode_length_s=0.06),
        stagger_episodes=False,  # every world resets on the same step (below)
    )
    a = torch.randn(5, N, 9, generator=torch.Generator().manual_seed(2))
    runs = []
    for graph in (False, True):
        monkeypatch.setenv("HELOM_CUDA_GRAPH", "cpu" if graph else "1")
        e = PlannerEnv(cfg, policy)
        assert e.graph_mode == ("segments" if graph else "eager")
        e.reset()
        states = []
        for k in range(5):  # 3-step episodes: every world resets at the third step
            if graph and fail and k == 0:
                monkeypatch.setattr(wp, "ScopedCapture", FailingCapture)
                with pytest.warns(RuntimeWarning, match="'segments' capture failed"):
                    e.step(a[k])
                assert e.graph_mode == "eager" and not e.uses_cuda_graphs
                monkeypatch.undo()
                continue
            obs, rew, done, _ = e.step(a[k])
            states.append([x.clone() for x in (obs["critic"], rew, done, e.core.sim.t.qpos)])
        if graph and not fail:
            assert e.graph_mode == "segments"
        runs.append(states[-4:])
    assert any(bool(s[2].all()) for s in runs[0])  # the compared window holds a reset
    for xs, ys in zip(*runs, strict=True):
        for x, y in zip(xs, ys, strict=True):
            torch.testing.assert_close(x, y, rtol=0, atol=0)


def _eager_then_graph(monkeypatch, cfg, policy, steps: int, prepare=lambda e: None) -> list[PlannerEnv]:
    """The same seeded steps eager and as CUDA graph(s); their observations, rewards, dones and states
    agree. `prepare(env)` runs after reset (a scripted state). Returns the two envs."""
    a = torch.randn(steps, N, 9, generator=torch.Generator().manual_seed(2)).cuda()
    runs, envs = [], []
    for graph in (False, True):
        monkeypatch.setenv("HELOM_CUDA_GRAPH", "1" if graph else "0")
        e = PlannerEnv(cfg, policy)
        e.reset()
        prepare(e)
        out = []
        for k in range(steps):
            obs, rew, done, _ = e.step(a[k])
            out.append([t.detach().cpu().clone() for t in (obs["critic"], rew, done, e.core.sim.t.qpos)])
        assert e.uses_cuda_graphs == graph
        runs.append(out)
        envs.append(e)
    for xs, ys in zip(*runs, strict=True):
        for x, y in zip(xs, ys, strict=True):
            torch.testing.assert_close(x, y, rtol=1e-4, atol=1e-4)
    return envs


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_whole_planner_step_is_one_graph(controller_dir, monkeypatch):
    """On a GPU the whole step (planner kernels, frozen network, physics) is one torch CUDA graph and
    steps as the eager launches do."""
    cfg = PlannerEnvConfig(
        num_envs=N, seed=5, device="cuda", termination=PlannerTerminationConfig(episode_length_s=0.06)
    )
    eager, graph = _eager_then_graph(monkeypatch, cfg, load_frozen_policy(controller_dir, "cuda"), 5)
    assert eager.graph_mode == "eager" and graph.graph_mode == "graph"


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_training_disturbance_inside_the_graph(controller_dir, monkeypatch):
    """With disturb_prob the disturbance runs inside the captured step and moves the objects as the
    eager step does."""
    cfg = PlannerEnvConfig(num_envs=N, seed=5, device="cuda", disturb_prob=1.0)

    def near_the_latest_step(e):  # the disturbance fires at step 400
        e.episode_step.assign(np.full(N, 398, np.int32))

    envs = _eager_then_graph(
        monkeypatch, cfg, load_frozen_policy(controller_dir, "cuda"), 4, near_the_latest_step
    )
    assert all((e.disturbed.numpy() == 1).all() for e in envs)
