"""Batched mujoco_warp simulator on Warp's CPU device."""

import mujoco
import numpy as np
import pytest
import torch
import warp as wp

from helom.sim.batched import BatchedSim, SimConfig, SimOverflowError
from helom.sim.device import DeviceError, resolve_device


@pytest.fixture(scope="module")
def sim() -> BatchedSim:
    return BatchedSim(SimConfig(nworld=3))


def test_views_are_zero_copy(sim):
    assert sim.t.qpos.data_ptr() == sim.d.qpos.ptr
    assert sim.t.ctrl.data_ptr() == sim.d.ctrl.ptr
    assert sim.t.qpos.shape == (3, sim.mjm.nq)
    ptr = sim.t.qpos.data_ptr()
    sim.step()
    assert sim.t.qpos.data_ptr() == ptr  # never rebound


def test_matches_plain_mujoco(sim):
    """One world of the batch follows plain MuJoCo stepping from the same state and controls."""
    sim.reset()
    rng = np.random.default_rng(1)
    ctrl = sim.mjm.key_ctrl[0] + rng.uniform(-0.1, 0.1, sim.mjm.nu)
    sim.t.ctrl[:] = torch.as_tensor(ctrl, dtype=torch.float32)
    mjd = mujoco.MjData(sim.mjm)
    mujoco.mj_resetDataKeyframe(sim.mjm, mjd, 0)
    mjd.ctrl[:] = ctrl
    for _ in range(10):
        sim.step()
        for _ in range(sim.cfg.decimation):
            mujoco.mj_step(sim.mjm, mjd)
    np.testing.assert_allclose(sim.t.qpos[0].numpy(), mjd.qpos, atol=2e-3)
    np.testing.assert_allclose(sim.t.qpos[2].numpy(), mjd.qpos, atol=2e-3)


def test_reset_subset_and_per_world_params(sim):
    sim.reset()
    sim.t.ctrl[:, 1] += 0.3  # move a shoulder in every world
    for _ in range(5):
        sim.step()
    moved = sim.t.qpos.clone()
    sim.reset(torch.tensor([0, 1, 0]))
    home = torch.as_tensor(sim.mjm.key_qpos[0], dtype=torch.float32)
    torch.testing.assert_close(sim.t.qpos[1], home)
    torch.testing.assert_close(sim.t.qpos[0], moved[0])
    assert torch.all(sim.t.qvel[1] == 0)
    # per-world model parameters: a heavier chassis in world 2 sinks further under the same PD
    mass = sim.model_view("body_mass")
    assert mass.shape == (3, sim.mjm.nbody)
    base = sim.name2id(mujoco.mjtObj.mjOBJ_BODY, "base")
    mass[2, base] *= 3.0
    sim.reset()
    for _ in range(25):
        sim.step()
    assert sim.t.qpos[2, 2] < sim.t.qpos[0, 2] - 0.005
    mass[2, base] /= 3.0


def test_overflow_is_raised():
    # home has 11 contacts (6 feet, the parked object's box and cylinder); drop the object onto the
    # front legs so that a world needs more contacts than the 11 allocated
    small = BatchedSim(SimConfig(nworld=2, nconmax=11))
    qpos = small.t.qpos.clone()
    obj = small.mjm.jnt_qposadr[small.name2id(mujoco.mjtObj.mjOBJ_JOINT, "object_root")]
    qpos[:, obj : obj + 3] = torch.tensor([0.45, 0.0, 0.2])
    small.reset(qpos=qpos)
    small.step()
    with pytest.raises(SimOverflowError, match="nconmax"):
        small.check_overflow()


def test_cuda_request_without_gpu():
    if wp.get_cuda_device_count() > 0:
        pytest.skip("this machine has a GPU")
    with pytest.raises(DeviceError, match="no CUDA GPU"):
        resolve_device("cuda")
    with pytest.raises(DeviceError, match="expected 'cpu'"):
        resolve_device("tpu")


def test_cuda_graph_switch(monkeypatch):
    from helom.sim.device import cuda_graphs_enabled

    assert not cuda_graphs_enabled("cpu")
    assert cuda_graphs_enabled("cuda:0")
    monkeypatch.setenv("HELOM_CUDA_GRAPH", "0")
    assert not cuda_graphs_enabled("cuda:0")
