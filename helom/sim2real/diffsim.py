"""Differentiable fitting simulator: coupled multibody dynamics of serial chains in Warp (float64,
adjoint by wp.Tape), reproducing MuJoCo's replay of the written MJCF.

Each row of a batch is one chain (chain.py) of one segment of one recording under one parameter
set, so every candidate effect, initial guess and segment is simulated in one kernel launch. Per
physics step and row the kernel computes, as MuJoCo does for the same model:

- the chain's mass matrix M(q) and bias forces c(q, qd) (gravity, Coriolis, centrifugal) from its
  bodies, by one root-to-tip sweep in world coordinates (body Jacobians J_k; M = sum J_k' I_k J_k,
  c = sum J_k' f_k with f_k the Newton-Euler force of body k at zero joint acceleration), plus
  armature on the diagonal;
- per joint, the columns P_* of the row's parameters, which are the MuJoCo fields the effect library
  writes, so a fitted row maps one-to-one onto an updated MJCF: servo kp, kv (on the joint, or on
  the rotor when a transmission is present), velocity actuator kv, both clamped to +-tau_max
  (`forcerange`); the command read from its history by linear interpolation (`delay`); joint damping
  and spring; the friction loss, as MuJoCo's soft constraint (solref/solimp; R from invweight0 at
  qpos0) with all rows of a chain solved together (projected Gauss-Seidel on the dual, warm-started
  from the previous step); its magnitude may vary with speed and load (Stribeck and load-dependent
  friction, which the replay applies the same way, replay.py);
- mode 1/2 joints: a rotor of inertia Jm carrying the servo, coupled to the link by a spring of
  stiffness k outside a dead band of width w (series elasticity: w = 0; backlash: mode 2, stiff
  contact spring); the rotor body the writer adds weighs 1e-13 kg with its centre on the axis, so
  it adds nothing to the chain;
- integration as MuJoCo's `implicitfast`: the constraint force from M, then
  (M + h D) qacc = qfrc_smooth + qfrc_constraint with D the joint damping and the servos'
  velocity gains, semi-implicit Euler for positions.
Chains are padded to the batch's joint count with massless slide joints of zero axis. The kernels
are in chain_kernels.py.
"""

from dataclasses import dataclass

import numpy as np
import warp as wp

from helom.sim2real.chain import SLIDE, Chain
from helom.sim2real.chain_kernels import (  # noqa: F401  (the parameter columns are used as diffsim.P_*)
    BACKLASH_OMEGA_H,
    MAX_JOINTS,
    NO_LIMIT,
    NP,
    P_ARM,
    P_CHI,
    P_CLO,
    P_DAMP,
    P_DELAY,
    P_DQM0,
    P_FB,
    P_FD,
    P_FRIC,
    P_FS,
    P_JM,
    P_KL,
    P_KP,
    P_KS,
    P_KVP,
    P_KVV,
    P_SPREF,
    P_STIFF,
    P_TAUMAX,
    P_VS,
    P_W,
    PGS_ITERS,
    F,
    kernels,
)


def rotor_from_link(q: float, tau_link: float, k: float, w: float) -> float:
    """Rotor position whose transmission spring (stiffness k, dead band w) gives the link the
    torque `tau_link`: the starting rotor state (the kernel computes the same)."""
    return q + tau_link / max(k, 1e-12) + 0.5 * w * float(np.sign(tau_link))


@dataclass
class Stream:
    """Commands of one joint of one recording on the physics-step grid (ZOH of the logged samples)."""

    cmd_pos: np.ndarray
    cmd_vel: np.ndarray
    tau_ff: np.ndarray
    servo_on: np.ndarray


@dataclass
class Row:
    chain: int  # index into the batch's chains
    streams: list[int]  # stream of each chain joint
    start: int  # physics step of the streams where the row's simulation starts
    modes: list[int]  # per chain joint: 0 rigid, 1 spring transmission, 2 backlash
    q0: np.ndarray  # (n,) measured state at the start
    v0: np.ndarray
    a0: np.ndarray  # measured acceleration at the start (for a transmission's initial deflection)


class DiffSim:
    """A fixed set of rows simulated for `n_steps`; `run` gives per-row losses and dL/dparams."""

    def __init__(
        self,
        timestep: float,
        n_steps: int,
        gravity: np.ndarray,
        rows: list[Row],
        streams: list[Stream],
        chains: list[Chain],
        samples: tuple[np.ndarray, ...] | None = None,
        device: str = "cpu",
    ):
        if device != "cpu":
            raise NotImplementedError("DiffSim fits run on Warp's CPU device")
        self.h, self.L, self.R, self.device = float(timestep), int(n_steps), len(rows), device
        self.nd = nd = max(ch.n for ch in chains)
        if nd > MAX_JOINTS:
            raise ValueError(f"a chain of {nd} joints: the fitting simulator takes at most {MAX_JOINTS}")
        self.rollout, self.loss_k, self.VecN, self.MatN = kernels(nd)
        self.rows = rows
        lens = [len(s.cmd_pos) for s in streams]
        offs = np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int32)
        fa = lambda x, dt=F: wp.array(np.asarray(x, np.float64), dtype=dt, device=device)  # noqa: E731
        ia = lambda x: wp.array(np.asarray(x, np.int32), dtype=wp.int32, device=device)  # noqa: E731
        cat = lambda attr: np.concatenate([getattr(s, attr) for s in streams])  # noqa: E731
        self.streams = [fa(cat(a)) for a in ("cmd_pos", "cmd_vel", "tau_ff", "servo_on")]

        def pad(x: np.ndarray, n: int, fill=0.0) -> np.ndarray:
            out = np.full((nd,) + x.shape[1:], fill, dtype=x.dtype)
            out[:n] = x[:n]
            return out

        C = len(chains)
        self.chain_arrays = [
            ia(np.stack([pad(ch.jtype, ch.n, SLIDE) for ch in chains])),
            wp.array(np.stack([pad(ch.fix_pos, ch.n) for ch in chains]), dtype=wp.vec3d, device=device),
            wp.array(np.stack([pad(ch.fix_rot, ch.n) for ch in chains]), dtype=wp.mat33d, device=device),
            wp.array(np.stack([pad(ch.axis, ch.n) for ch in chains]), dtype=wp.vec3d, device=device),
            wp.array(np.stack([pad(ch.jpos, ch.n) for ch in chains]), dtype=wp.vec3d, device=device),
            wp.array(np.stack([pad(ch.ref, ch.n) for ch in chains]), dtype=F, device=device),
            wp.array(np.stack([pad(ch.mass, ch.n) for ch in chains]), dtype=F, device=device),
            wp.array(np.stack([pad(ch.com, ch.n) for ch in chains]), dtype=wp.vec3d, device=device),
            wp.array(np.stack([pad(ch.inertia, ch.n) for ch in chains]), dtype=wp.mat33d, device=device),
        ]
        M0 = np.tile(np.eye(nd), (C, 1, 1))  # padded joints: unit inertia, never driven
        for i, ch in enumerate(chains):
            M0[i, : ch.n, : ch.n] = ch.M0
        self.chain_M0 = wp.array(M0, dtype=self.MatN, device=device)
        self.gravity = wp.vec3d(*np.asarray(gravity, np.float64))
        self.n_of_row = np.array([chains[r.chain].n for r in rows])
        off = np.zeros((self.R, nd), np.int32)
        mode = np.zeros((self.R, nd), np.int32)
        for i, r in enumerate(rows):
            n = len(r.streams)
            off[i, :n] = offs[r.streams]
            off[i, n:] = offs[r.streams[0]]  # padded joints read a real stream (their gains are 0)
            mode[i, :n] = r.modes
        self.row_offset, self.row_mode = ia(off), ia(mode)
        self.row_length = ia([lens[r.streams[0]] for r in rows])
        self.row_start = ia([r.start for r in rows])
        self.row_chain = ia([r.chain for r in rows])
        self.q0, self.v0, a0 = (np.zeros((self.R, nd)) for _ in range(3))
        for i, r in enumerate(rows):
            n = len(r.streams)
            self.q0[i, :n], self.v0[i, :n], a0[i, :n] = r.q0, r.v0, r.a0
        self.row_qacc = wp.array(a0, dtype=self.VecN, device=device)
        shape = (self.L + 1, self.R)
        self.q, self.v, self.qm, self.vm, self.servo, self.fric = (
            wp.zeros(shape, dtype=self.VecN, device=device, requires_grad=True) for _ in range(6)
        )
        self.params = wp.zeros((self.R, nd, NP), dtype=F, device=device, requires_grad=True)
        self.row_loss = wp.zeros(self.R, dtype=F, device=device, requires_grad=True)
        self.loss = wp.zeros(1, dtype=F, device=device, requires_grad=True)
        self.samples = None
        if samples is not None:
            s_row, s_dof, s_step, s_frac, s_val, s_w = samples
            self.samples = (ia(s_row), ia(s_dof), ia(s_step), fa(s_frac), fa(s_val), fa(s_w))
            self.n_samples = len(s_row)

    def _initial_state(self, dv0: np.ndarray | None, dvm0: np.ndarray | None) -> None:
        """Links at the measured state, velocity offset by `dv0` (a fitted nuisance parameter: the
        measured velocity is noisy); rotor positions are set by the kernel."""
        v0 = self.v0 if dv0 is None else self.v0 + dv0
        vm0 = v0 if dvm0 is None else v0 + dvm0
        for arr in (self.q, self.v, self.qm, self.vm, self.servo, self.fric):
            arr.zero_()
        self.q.numpy()[0] = self.q0  # CPU arrays alias host memory
        self.v.numpy()[0] = v0
        self.vm.numpy()[0] = vm0

    def _launch(self) -> None:
        wp.launch(
            self.rollout,
            dim=self.R,
            inputs=[
                self.h,
                self.L,
                self.gravity,
                self.params,
                self.row_mode,
                self.row_chain,
                *self.chain_arrays,
                self.chain_M0,
                self.row_offset,
                self.row_start,
                self.row_length,
                self.row_qacc,
                *self.streams,
            ],
            outputs=[self.q, self.v, self.qm, self.vm, self.servo, self.fric],
            device=self.device,
        )

    def _launch_loss(self) -> None:
        wp.launch(
            self.loss_k,
            dim=self.n_samples,
            inputs=[self.q, *self.samples],
            outputs=[self.row_loss, self.loss],
            device=self.device,
        )

    def run(
        self, P: np.ndarray, grad: bool = False, dv0: np.ndarray | None = None, dvm0: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """Per-row sum of weighted squared position errors and, if `grad`, its gradients wrt P
        (R, nd, NP) and the initial-velocity offsets (R, nd, 2): link + rotor together, rotor alone."""
        self.params.numpy()[:] = P
        self._initial_state(dv0, dvm0)
        self.row_loss.zero_()
        self.loss.zero_()
        if not grad:
            self._launch()
            self._launch_loss()
            return self.row_loss.numpy().copy(), None, None
        tape = wp.Tape()
        with tape:
            self._launch()
            self._launch_loss()
        tape.backward(loss=self.loss)
        g = self.params.grad.numpy().copy()
        gvm = self.vm.grad.numpy()[0].copy()
        gv = np.stack([self.v.grad.numpy()[0] + gvm, gvm], axis=2)
        loss = self.row_loss.numpy().copy()
        tape.zero()
        return loss, g, gv

    def trajectory(self, P: np.ndarray, dv0: np.ndarray | None = None) -> np.ndarray:
        """Simulated link positions (n_steps + 1, rows, nd)."""
        self.params.numpy()[:] = P
        self._initial_state(dv0, None)
        self._launch()
        return self.q.numpy().copy()
