"""Actuator network after Hwangbo et al. 2019 (paper section III-C.1): one MLP per actuator from a
short history of position error (q_cmd - q) and velocity to the joint torque.

Training targets are the logged torque `tau` when the recording has one, else the torque the
drive must have given, by MuJoCo inverse dynamics of the nominal model on the smoothed measured
motion (the pendulum benches: I qdd - gravity). Samples are taken on a uniform grid of
`history_dt`, the interval at which the simulator updates the history (kernels/actuator_net.py).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import torch

from helom.sim2real.nominal import extract, velocity_estimate, zoh_index
from helom.sim2real.recording import Recording


class ActuatorNet(torch.nn.Module):
    """`n_act` independent MLPs (softsign, as Hwangbo et al.) evaluated together.

    Input per actuator: [e_t, e_{t-1}, ..., v_t, v_{t-1}, ...] (2 * history values), scaled by
    `in_scale`; output torque = MLP(x) * out_scale."""

    def __init__(self, n_act: int, history: int = 3, hidden: tuple[int, int] = (32, 32), seed: int = 0):
        super().__init__()
        g = torch.Generator().manual_seed(seed)
        n_in, h1, h2 = 2 * history, hidden[0], hidden[1]
        self.history = history

        def init(*shape, fan_in):
            return torch.nn.Parameter(torch.randn(*shape, generator=g, dtype=torch.float64) / np.sqrt(fan_in))

        self.W1 = init(n_act, h1, n_in, fan_in=n_in)
        self.b1 = torch.nn.Parameter(torch.zeros(n_act, h1, dtype=torch.float64))
        self.W2 = init(n_act, h2, h1, fan_in=h1)
        self.b2 = torch.nn.Parameter(torch.zeros(n_act, h2, dtype=torch.float64))
        self.W3 = init(n_act, h2, fan_in=h2)
        self.b3 = torch.nn.Parameter(torch.zeros(n_act, dtype=torch.float64))
        self.register_buffer("in_scale", torch.ones(n_act, n_in, dtype=torch.float64))
        self.register_buffer("out_scale", torch.ones(n_act, dtype=torch.float64))

    @staticmethod
    def softsign(x: torch.Tensor) -> torch.Tensor:
        return x / (1 + x.abs())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x (B, A, 2H) -> torque (B, A)."""
        xa = (x * self.in_scale).transpose(0, 1)  # (A, B, 2H): one batched matmul per layer
        h1 = self.softsign(torch.baddbmm(self.b1[:, None, :], xa, self.W1.transpose(1, 2)))
        h2 = self.softsign(torch.baddbmm(self.b2[:, None, :], h1, self.W2.transpose(1, 2)))
        y = torch.bmm(h2, self.W3[:, :, None])[..., 0] + self.b3[:, None]
        return y.transpose(0, 1) * self.out_scale

    def numpy_weights(self) -> dict[str, np.ndarray]:
        return {k: v.detach().cpu().numpy().copy() for k, v in self.state_dict().items()}


@dataclass
class TorqueData:
    x: np.ndarray  # (N, J, 2H)
    tau: np.ndarray  # (N, J)
    e: np.ndarray  # (N, J) current position error
    v: np.ndarray  # (N, J)
    vc: np.ndarray  # (N, J) velocity command (0 if none)
    source: str  # "logged" or "inverse_dynamics"


def drive_torque(rec: Recording) -> tuple[np.ndarray, str]:
    """(T, J) torque the drive gave: logged, or inverse dynamics of the nominal model."""
    if rec.tau is not None:
        return rec.tau, "logged"
    m = mujoco.MjModel.from_xml_path(str(rec.model_path))
    d = mujoco.MjData(m)
    nom = extract(m, rec.joint_names)
    v = velocity_estimate(rec.t, rec.q, None, half=6)
    a = velocity_estimate(rec.t, v, None, half=6)
    tau = np.zeros_like(rec.q)
    for k in range(len(rec.t)):
        d.qpos[:] = m.qpos0
        d.qvel[:] = 0
        d.qacc[:] = 0
        for j, jn in enumerate(nom.joints):
            d.qpos[jn.qadr] = rec.q[k, j]
            d.qvel[jn.dofadr] = v[k, j]
            d.qacc[jn.dofadr] = a[k, j]
        mujoco.mj_inverse(m, d)
        for j, jn in enumerate(nom.joints):
            tau[k, j] = d.qfrc_inverse[jn.dofadr]
    return tau, "inverse_dynamics"


def torque_dataset(recs: list[Recording], history: int, history_dt: float) -> TorqueData:
    xs, taus, es, vs, vcs = [], [], [], [], []
    source = "logged"
    for rec in recs:
        tau, source = drive_torque(rec)
        grid = np.arange(rec.t[0] + (history - 1) * history_dt, rec.t[-1], history_dt)
        v_all = velocity_estimate(rec.t, rec.q, rec.qd)

        def q(tt: np.ndarray, a: np.ndarray, t=rec.t) -> np.ndarray:
            return np.stack([np.interp(tt, t, a[:, j]) for j in range(a.shape[1])], 1)

        cmd = [rec.q_cmd[zoh_index(rec.t, grid - k * history_dt)] for k in range(history)]
        e_h = [cmd[k] - q(grid - k * history_dt, rec.q) for k in range(history)]
        v_h = [q(grid - k * history_dt, v_all) for k in range(history)]
        x = np.stack(e_h + v_h, axis=2)  # (N, J, 2H)
        keep = np.ones(len(grid), bool)
        if rec.servo_on is not None:
            keep = rec.servo_on[zoh_index(rec.t, grid)].min(axis=1) > 0
        xs.append(x[keep])
        taus.append(q(grid, tau)[keep])
        es.append(e_h[0][keep])
        vs.append(v_h[0][keep])
        vc = np.zeros_like(e_h[0]) if rec.qd_cmd is None else rec.qd_cmd[zoh_index(rec.t, grid)]
        vcs.append(vc[keep])
    cat = np.concatenate
    return TorqueData(cat(xs), cat(taus), cat(es), cat(vs), cat(vcs), source)


def train(
    data: TorqueData, history: int, hidden: tuple[int, int] = (32, 32), steps: int = 1500, seed: int = 0
) -> ActuatorNet:
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny matmuls: OpenMP threads only contend (10x slower on 2 busy cores)
    try:
        return _train(data, history, hidden, steps, seed)
    finally:
        torch.set_num_threads(threads)


def _train(data: TorqueData, history: int, hidden: tuple[int, int], steps: int, seed: int) -> ActuatorNet:
    J = data.x.shape[1]
    net = ActuatorNet(J, history, hidden, seed)
    with torch.no_grad():
        net.in_scale[:] = torch.from_numpy(1.0 / np.maximum(data.x.std(axis=0), 1e-6))
        net.out_scale[:] = torch.from_numpy(np.maximum(data.tau.std(axis=0), 1e-6))
    x = torch.from_numpy(data.x)
    y = torch.from_numpy(data.tau) / net.out_scale
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)
    for _ in range(steps):
        opt.zero_grad()
        loss = ((net(x) / net.out_scale - y) ** 2).mean()
        loss.backward()
        opt.step()
        sched.step()
    return net


def pd_torque(data: TorqueData, kp: np.ndarray, kvp: np.ndarray, kvv: np.ndarray) -> np.ndarray:
    """The ideal servo's torque on the same samples."""
    return kp * data.e + kvv * (data.vc - data.v) - kvp * data.v


def fitted_pd(train_data: TorqueData, test_data: TorqueData) -> np.ndarray:
    """Least-squares PD + offset per joint (a stronger baseline than the nominal gains)."""
    out = np.zeros_like(test_data.tau)
    for j in range(train_data.tau.shape[1]):
        A = np.stack([train_data.e[:, j], train_data.v[:, j], np.ones(len(train_data.e))], 1)
        c = np.linalg.lstsq(A, train_data.tau[:, j], rcond=None)[0]
        out[:, j] = c[0] * test_data.e[:, j] + c[1] * test_data.v[:, j] + c[2]
    return out


class NetTorqueModel:
    """Replay hook (replay.TorqueModel): the network replaces the servo. It is evaluated every physics
    step on samples `history_dt` apart (a ring buffer of per-step errors and velocities), so the
    torque is not held over a whole history interval."""

    def __init__(self, net: ActuatorNet, history_dt: float, timestep: float, q0, v0, c0):
        self.w = net.numpy_weights()
        self.H = net.history
        self.lag = max(1, int(round(history_dt / timestep)))
        n = self.lag * (self.H - 1) + 1
        self.e = np.tile(np.asarray(c0, float) - np.asarray(q0, float), (n, 1))
        self.v = np.tile(np.asarray(v0, float), (n, 1))

    def __call__(self, n: int, q: np.ndarray, qd: np.ndarray, q_cmd: np.ndarray) -> np.ndarray:
        self.e = np.roll(self.e, 1, axis=0)
        self.v = np.roll(self.v, 1, axis=0)
        self.e[0], self.v[0] = q_cmd - q, qd
        idx = self.lag * np.arange(self.H)
        x = np.concatenate([self.e[idx].T, self.v[idx].T], axis=1)  # (J, 2H)
        return mlp_numpy(self.w, x)


def mlp_numpy(w: dict[str, np.ndarray], x: np.ndarray) -> np.ndarray:
    """x (J, 2H) -> (J,), the same computation as ActuatorNet.forward for one sample."""
    ss = lambda z: z / (1 + np.abs(z))  # noqa: E731
    x = x * w["in_scale"]
    h1 = ss(np.einsum("aji,ai->aj", w["W1"], x) + w["b1"])
    h2 = ss(np.einsum("akj,aj->ak", w["W2"], h1) + w["b2"])
    return (np.einsum("ak,ak->a", w["W3"], h2) + w["b3"]) * w["out_scale"]


def save(net: ActuatorNet, path: Path, joint_names: list[str], history_dt: float) -> Path:
    """Weights as .npz (the layout kernels/actuator_net.py loads) plus a JSON description."""
    path = Path(path)
    w = net.numpy_weights()
    np.savez(path, **w)
    path.with_suffix(".json").write_text(
        json.dumps(
            {
                "joint_names": joint_names,
                "history": net.history,
                "history_dt": history_dt,
                "activation": "softsign",
            },
            indent=2,
        )
    )
    return path
