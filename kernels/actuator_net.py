"""Actuator networks (Hwangbo et al. 2019) inside a batched simulator's substeps, in place of PD.

Per actuator a network id picks one MLP (softsign activations, as Hwangbo et al.) or, with id -1,
the PD law; so walking legs can use learned actuators while the pushing legs keep PD (the paper's
hybrid). Kernels are launched with shape (nworld, nactuator), read qpos/qvel/targets from the
simulator's arrays and write torques; no host round trip, so they can sit inside a captured CUDA
graph together with the physics substeps.

Layouts
- history (nworld, nact, 2 H): [e_t, e_{t-1}, ..., e_{t-H+1}, v_t, ..., v_{t-H+1}], e = target - q,
  v = qvel; actuator_history_kernel shifts it and writes the newest sample (call it once per history
  interval, e.g. every substep when the network was trained at the substep period).
- For a history interval of `lag` substeps evaluated at every substep (helom/sim/actuator_net.py):
  a ring of per-substep samples (nworld, nact, 2 L), L = lag (H - 1) + 1, in the history layout,
  shifted every substep by actuator_history_kernel; actuator_net_sample_kernel picks every lag-th
  sample of it into the network input. actuator_net_latch_kernel, launched first, takes ctrl over as
  kernels/actuator_torque_mode.py describes and refills the ring of a reset world.
- weights, stacked over nnet networks: w1 (nnet, H1, 2H), b1 (nnet, H1), w2 (nnet, H2, H1),
  b2 (nnet, H2), w3 (nnet, H2), b3 (nnet,), in_scale (nnet, 2H), out_scale (nnet,);
  torque = out_scale * (w3 . softsign(w2 softsign(w1 (x * in_scale) + b1) + b2) + b3).
- kp, kd, torque_limit (nworld or 1, nact): per-world rows indexed worldid % shape[0]; a limit <= 0
  means none.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from kernels.actuator_torque_mode import in_position_mode, just_reset, latch_target, set_torque_mode
from kernels.math import vec10

wp.set_module_options({"enable_backward": False})  # evaluated in the simulator, never differentiated


@wp.kernel
def actuator_history_kernel(
    # In:
    act_qposadr: wp.array[int],
    act_dofadr: wp.array[int],
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    # In:
    target_in: wp.array2d[float],
    history_in: wp.array3d[float],
    # Out:
    history_out: wp.array3d[float],
):
    worldid, actid = wp.tid()
    H = history_in.shape[2] // 2
    for i in range(H - 1):
        k = H - 1 - i  # oldest first, so an in-place shift reads before it overwrites
        history_out[worldid, actid, k] = history_in[worldid, actid, k - 1]
        history_out[worldid, actid, H + k] = history_in[worldid, actid, H + k - 1]
    history_out[worldid, actid, 0] = target_in[worldid, actid] - qpos_in[worldid, act_qposadr[actid]]
    history_out[worldid, actid, H] = qvel_in[worldid, act_dofadr[actid]]


@wp.kernel
def actuator_net_latch_kernel(
    # In:
    act_id: wp.array[int],
    act_qposadr: wp.array[int],
    act_dofadr: wp.array[int],
    target_range: wp.array2d[float],
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    qacc_warmstart_in: wp.array2d[float],
    ctrl_in: wp.array2d[float],
    # In:
    torque_in: wp.array2d[float],
    # Model:
    biasprm_in: wp.array2d[vec10],
    # Out:
    target_out: wp.array2d[float],
    ring_out: wp.array3d[float],
    gainprm_out: wp.array2d[vec10],
    biasprm_out: wp.array2d[vec10],
):
    """Latch the target of actuator i from ctrl (torque_in: what was written last); target_range (nact, 2)
    clips it as the position servo's ctrlrange would (lo > hi: no clip). A reset world's ring is
    filled with its current error and zero velocity, as if it had rested there."""
    worldid, i = wp.tid()
    a = act_id[i]
    dof = act_dofadr[i]
    if in_position_mode(biasprm_in[worldid % biasprm_in.shape[0], a]):
        set_torque_mode(worldid, a, gainprm_out, biasprm_out)
    reset = just_reset(worldid, dof, qvel_in, qacc_warmstart_in)
    tgt = latch_target(reset, ctrl_in[worldid, a], torque_in[worldid, i], target_out[worldid, i])
    lo = target_range[i, 0]
    hi = target_range[i, 1]
    if lo <= hi:
        tgt = wp.clamp(tgt, lo, hi)
    target_out[worldid, i] = tgt
    if reset:
        L = ring_out.shape[2] // 2
        e = tgt - qpos_in[worldid, act_qposadr[i]]
        for k in range(L):
            ring_out[worldid, i, k] = e
            ring_out[worldid, i, L + k] = 0.0


@wp.kernel
def actuator_net_sample_kernel(
    # In:
    lag: int,
    ring_in: wp.array3d[float],
    # Out:
    history_out: wp.array3d[float],
):
    """history[.., k] = ring[.., k lag] for the errors and the velocities (newest first in both)."""
    worldid, actid = wp.tid()
    H = history_out.shape[2] // 2
    L = ring_in.shape[2] // 2
    for k in range(H):
        history_out[worldid, actid, k] = ring_in[worldid, actid, k * lag]
        history_out[worldid, actid, H + k] = ring_in[worldid, actid, L + k * lag]


@wp.func
def _softsign(x: float) -> float:
    return x / (1.0 + wp.abs(x))


@wp.kernel
def actuator_net_torque_kernel(
    # In:
    net_id: wp.array[int],
    kp: wp.array2d[float],
    kd: wp.array2d[float],
    torque_limit: wp.array2d[float],
    w1: wp.array3d[float],
    b1: wp.array2d[float],
    w2: wp.array3d[float],
    b2: wp.array2d[float],
    w3: wp.array2d[float],
    b3: wp.array[float],
    in_scale: wp.array2d[float],
    out_scale: wp.array[float],
    history_in: wp.array3d[float],
    # Out:
    hidden_out: wp.array3d[float],
    torque_out: wp.array2d[float],
):
    worldid, actid = wp.tid()
    H = history_in.shape[2] // 2
    nid = net_id[actid]
    tau = 0.0
    if nid < 0:
        kpw = kp[worldid % kp.shape[0], actid]
        kdw = kd[worldid % kd.shape[0], actid]
        tau = kpw * history_in[worldid, actid, 0] - kdw * history_in[worldid, actid, H]
    else:
        n_in = w1.shape[2]
        n1 = w1.shape[1]
        n2 = w2.shape[1]
        for j in range(n1):
            s = b1[nid, j]
            for i in range(n_in):
                s += w1[nid, j, i] * history_in[worldid, actid, i] * in_scale[nid, i]
            hidden_out[worldid, actid, j] = _softsign(s)
        y = b3[nid]
        for k in range(n2):
            s2 = b2[nid, k]
            for j in range(n1):
                s2 += w2[nid, k, j] * hidden_out[worldid, actid, j]
            y += w3[nid, k] * _softsign(s2)
        tau = y * out_scale[nid]
    lim = torque_limit[worldid % torque_limit.shape[0], actid]
    if lim > 0.0:
        tau = wp.clamp(tau, -lim, lim)
    torque_out[worldid, actid] = tau


@wp.kernel
def actuator_torque_to_qfrc_kernel(
    # In:
    act_dofadr: wp.array[int],
    torque_in: wp.array2d[float],
    # Out:
    qfrc_out: wp.array2d[float],
):
    worldid, actid = wp.tid()
    qfrc_out[worldid, act_dofadr[actid]] = torque_in[worldid, actid]


@dataclass
class ActuatorNetWeights:
    """Weights of nnet networks as Warp arrays (see the module docstring for the layout)."""

    w1: wp.array
    b1: wp.array
    w2: wp.array
    b2: wp.array
    w3: wp.array
    b3: wp.array
    in_scale: wp.array
    out_scale: wp.array

    @staticmethod
    def from_numpy(nets: list[dict[str, np.ndarray]], device=None) -> ActuatorNetWeights:
        """Stack networks given as dicts of W1, b1, W2, b2, W3, b3, in_scale, out_scale. Each dict may
        hold several actuators' networks (a leading axis), as a trained per-actuator model does."""

        def stack(key: str) -> wp.array:
            parts = [np.asarray(n[key], np.float32) for n in nets]
            lead = {"W1": 3, "b1": 2, "W2": 3, "b2": 2, "W3": 2, "b3": 1, "in_scale": 2, "out_scale": 1}[key]
            parts = [p if p.ndim == lead else p[None] for p in parts]
            return wp.array(np.concatenate(parts), dtype=float, device=device)

        return ActuatorNetWeights(
            *(stack(k) for k in ("W1", "b1", "W2", "b2", "W3", "b3", "in_scale", "out_scale"))
        )

    @property
    def hidden(self) -> int:
        return self.w1.shape[1]


def launch_actuator_net(
    weights: ActuatorNetWeights,
    net_id: wp.array,
    kp: wp.array,
    kd: wp.array,
    torque_limit: wp.array,
    history: wp.array,
    hidden: wp.array,
    torque: wp.array,
) -> None:
    """Torques of all (world, actuator) pairs from the current history."""
    nworld, nact = torque.shape
    wp.launch(
        actuator_net_torque_kernel,
        dim=(nworld, nact),
        inputs=[
            net_id,
            kp,
            kd,
            torque_limit,
            weights.w1,
            weights.b1,
            weights.w2,
            weights.b2,
            weights.w3,
            weights.b3,
            weights.in_scale,
            weights.out_scale,
            history,
        ],
        outputs=[hidden, torque],
        device=torque.device,
    )
