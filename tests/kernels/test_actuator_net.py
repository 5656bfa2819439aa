"""The Warp actuator-network kernels against the torch MLP (helom.sim2real.actuator_net)."""

import numpy as np
import torch
import warp as wp

from helom.sim2real.actuator_net import ActuatorNet
from kernels.actuator_net import (
    ActuatorNetWeights,
    actuator_history_kernel,
    actuator_torque_to_qfrc_kernel,
    launch_actuator_net,
)

NWORLD, NACT, H = 4, 5, 3


def _nets():
    net = ActuatorNet(3, history=H, hidden=(16, 8), seed=1)  # networks for 3 of the 5 actuators
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.3 * torch.randn_like(p))
        net.in_scale.uniform_(0.5, 2.0)
        net.out_scale.uniform_(1.0, 5.0)
    return net


def test_kernel_matches_torch():
    net = _nets()
    w = ActuatorNetWeights.from_numpy([net.numpy_weights()])
    rng = np.random.default_rng(0)
    hist = rng.normal(size=(NWORLD, NACT, 2 * H)).astype(np.float32)
    net_id = np.array([0, -1, 2, 1, -1], np.int32)
    kp = rng.uniform(10, 100, size=(NWORLD, NACT)).astype(np.float32)  # per-world PD gains
    kd = rng.uniform(0.5, 2, size=(1, NACT)).astype(np.float32)  # one row for all worlds
    limit = np.full((1, NACT), 0.0, np.float32)
    limit[0, 2] = 0.5
    torque = wp.zeros((NWORLD, NACT), dtype=float)
    hidden = wp.zeros((NWORLD, NACT, w.hidden), dtype=float)
    launch_actuator_net(
        w,
        wp.array(net_id, dtype=wp.int32),
        wp.array(kp),
        wp.array(kd),
        wp.array(limit),
        wp.array(hist),
        hidden,
        torque,
    )
    out = torque.numpy()
    with torch.no_grad():
        ref = net(
            torch.from_numpy(hist.astype(np.float64)).reshape(NWORLD * NACT, 1, 2 * H).expand(-1, 3, -1)
        )
    ref = ref.numpy().reshape(NWORLD, NACT, 3)
    for a, nid in enumerate(net_id):
        if nid >= 0:
            exp = ref[:, a, nid]
            if limit[0, a] > 0:
                exp = np.clip(exp, -limit[0, a], limit[0, a])
        else:
            exp = kp[:, a] * hist[:, a, 0] - kd[0, a] * hist[:, a, H]
        np.testing.assert_allclose(out[:, a], exp, rtol=1e-4, atol=1e-5)


def test_history_shift_and_scatter():
    rng = np.random.default_rng(1)
    nq = nv = 7
    qpos = rng.normal(size=(NWORLD, nq)).astype(np.float32)
    qvel = rng.normal(size=(NWORLD, nv)).astype(np.float32)
    target = rng.normal(size=(NWORLD, NACT)).astype(np.float32)
    qadr = np.array([0, 2, 3, 5, 6], np.int32)
    hist0 = rng.normal(size=(NWORLD, NACT, 2 * H)).astype(np.float32)
    hist = wp.array(hist0)
    wp.launch(
        actuator_history_kernel,
        dim=(NWORLD, NACT),
        inputs=[
            wp.array(qadr, dtype=wp.int32),
            wp.array(qadr, dtype=wp.int32),
            wp.array(qpos),
            wp.array(qvel),
            wp.array(target),
            hist,
        ],
        outputs=[hist],
    )
    h = hist.numpy()
    np.testing.assert_allclose(h[:, :, 0], target - qpos[:, qadr], rtol=1e-6)
    np.testing.assert_allclose(h[:, :, H], qvel[:, qadr], rtol=1e-6)
    np.testing.assert_array_equal(h[:, :, 1:H], hist0[:, :, 0 : H - 1])
    np.testing.assert_array_equal(h[:, :, H + 1 :], hist0[:, :, H : 2 * H - 1])
    qfrc = wp.zeros((NWORLD, nv), dtype=float)
    tq = rng.normal(size=(NWORLD, NACT)).astype(np.float32)
    wp.launch(
        actuator_torque_to_qfrc_kernel,
        dim=(NWORLD, NACT),
        inputs=[wp.array(qadr, dtype=wp.int32), wp.array(tq)],
        outputs=[qfrc],
    )
    np.testing.assert_array_equal(qfrc.numpy()[:, qadr], tq)
