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

wp.set_module_options({"enable_backward": False})  # evaluated in the simulator, never differentiated


@wp.kernel
def actuator_history_kernel(
    # Model:
    act_qposadr: wp.array[int],
    act_dofadr: wp.array[int],
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    target_in: wp.array2d[float],
    history_in: wp.array3d[float],
    # Data out:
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


@wp.func
def _softsign(x: float) -> float:
    return x / (1.0 + wp.abs(x))


@wp.kernel
def actuator_net_torque_kernel(
    # Model:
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
    # Data in:
    history_in: wp.array3d[float],
    # Data out:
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
    # Model:
    act_dofadr: wp.array[int],
    # Data in:
    torque_in: wp.array2d[float],
    # Data out:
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
