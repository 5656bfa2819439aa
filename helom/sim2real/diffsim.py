"""Differentiable actuator + joint simulator (Warp under wp.Tape) that reproduces MuJoCo's replay.

Each row of a batch is one joint of one segment of one recording under one parameter set, so all
candidate effects, initial guesses and segments are simulated in one kernel launch per physics
step. A row's parameters (columns P_*) are the MuJoCo fields the effect library writes, so a
fitted row maps one-to-one onto an updated MJCF:

- servo: position actuator kp, kv (on the joint, or on the rotor when a transmission is present),
  optional velocity actuator kv (on qd_cmd - qd), both clamped to +-tau_max (`forcerange`);
- joint: damping (implicit, as in `implicitfast`), friction loss as MuJoCo's soft constraint row
  (same solref/solimp formula), armature added to the tabulated inertia;
- command delay read from the command history by linear interpolation (MuJoCo `delay`,
  `interp="linear"`);
- mode 1/2: a rotor of inertia Jm coupled to the link by a fixed tendon whose spring has stiffness
  k outside a dead band of width w (series elasticity: w = 0; backlash: mode 2, stiff contact);
- whole-robot recordings (load.py): the link inertia of the measured pose and the load torque the
  rest of the robot puts on the joint (ground reaction, coupling) as data streams; benches use the
  inertia tabulated over q and no load.

The integrator is MuJoCo's semi-implicit `implicitfast` for these terms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

P_KP, P_KVP, P_KVV, P_TAUMAX, P_DAMP, P_FRIC, P_ARM, P_DELAY, P_JM, P_KS, P_W, P_CT, P_DQM0, P_FB, P_FD = (
    range(15)
)
NP = 15
"""P_DQM0: the rotor's initial offset from static balance, a per-segment nuisance parameter.
P_FB, P_FD: friction-loss constraint damping b = 2 / (dmax timeconst) and impedance d (solref/solimp)."""
C_FRIC_B, C_FRIC_D, C_INVW0 = range(3)
NC = 3
NO_LIMIT = 1.0e9
BACKLASH_OMEGA_H = 0.3
_BACKLASH_OMEGA_H = wp.constant(BACKLASH_OMEGA_H)
"""Backlash contact stiffness is set so that the contact oscillation has omega * timestep = 0.3:
as stiff as the explicit spring allows at the model's timestep."""


@wp.func
def _lerp_stream(x: wp.array[float], off: int, length: int, pos: float) -> float:
    p = wp.clamp(pos, 0.0, float(length - 1))
    i0 = int(wp.floor(p))
    i1 = wp.min(i0 + 1, length - 1)
    f = p - float(i0)
    return (1.0 - f) * x[off + i0] + f * x[off + i1]


@wp.func
def _table(tab: wp.array2d[float], t: int, lo: float, step: float, q: float) -> float:
    n = tab.shape[1]
    x = wp.clamp((q - lo) / step, 0.0, float(n - 1) - 0.001)
    i = int(wp.floor(x))
    f = x - float(i)
    return (1.0 - f) * tab[t, i] + f * tab[t, i + 1]


@wp.func
def _link_inertia(
    tab: wp.array2d[float], t: int, lo: float, step: float, q: float, pose_inertia: float
) -> float:
    # a whole-robot recording gives the inertia at the measured pose (> 0): the table holds the other
    # joints at a reference pose, far from a walking robot's
    if pose_inertia > 0.0:
        return pose_inertia
    return _table(tab, t, lo, step, q)


@wp.func
def _friction_row(fmax: float, a0: float, v: float, inv_m: float, r_hat: float, b: float) -> float:
    # MuJoCo friction loss: f = clip((aref - a_unconstrained) / (A + R), -F, F), aref = -b v.
    if fmax <= 0.0:
        return 0.0
    return wp.clamp((-b * v - a0) / (inv_m + r_hat), -fmax, fmax)


@wp.func
def _step(
    h: float,
    n: int,
    r: int,
    params: wp.array2d[float],
    consts: wp.array2d[float],
    mode: int,
    t: int,
    inertia_table: wp.array2d[float],
    torque_table: wp.array2d[float],
    table_lo: wp.array[float],
    table_step: wp.array[float],
    off: int,
    start: int,
    length: int,
    cmd_pos_in: wp.array[float],
    cmd_vel_in: wp.array[float],
    tau_ff_in: wp.array[float],
    servo_on_in: wp.array[float],
    inertia_in: wp.array[float],
    tau_load_in: wp.array[float],
    q: float,
    v: float,
    qm: float,
    vm: float,
) -> wp.vec4:
    kp = params[r, 0]
    kvp = params[r, 1]
    kvv = params[r, 2]
    tmax = params[r, 3]
    damp = params[r, 4]
    fric = params[r, 5]
    arm = params[r, 6]
    delay = params[r, 7]

    x = float(start + n) - delay / h
    c = _lerp_stream(cmd_pos_in, off, length, x)
    vc = _lerp_stream(cmd_vel_in, off, length, x)
    idx = wp.min(start + n, length - 1)
    tff = tau_ff_in[off + idx]
    on = servo_on_in[off + idx]

    il = _link_inertia(inertia_table, t, table_lo[t], table_step[t], q, inertia_in[off + idx]) + arm
    # the load of the rest of the robot (data, not a parameter) adds to the joint's own gravity/passive
    g = _table(torque_table, t, table_lo[t], table_step[t], q) + tau_load_in[off + idx]
    fb = params[r, 13]
    fd = params[r, 14]
    r_hat = (1.0 - fd) / fd / (1.0 / consts[r, 2] + arm)

    qa = q
    va = v
    if mode > 0:
        qa = qm
        va = vm
    fp = kp * (c - qa) - kvp * va
    dp = kvp
    if fp > tmax:
        fp = tmax
        dp = 0.0
    if fp < -tmax:
        fp = -tmax
        dp = 0.0
    fv = kvv * (vc - va)
    dv = kvv
    if fv > tmax:
        fv = tmax
        dv = 0.0
    if fv < -tmax:
        fv = -tmax
        dv = 0.0
    fa = on * (fp + fv) + tff
    da = on * (dp + dv)
    fl = g - damp * v

    out = wp.vec4()
    if mode == 0:
        fl = fl + fa
        f = _friction_row(fric, fl / il, v, 1.0 / il, r_hat, fb)
        vn = v + h * (fl + f) / (il + h * (damp + da))
        qn = q + h * vn
        out = wp.vec4(qn, vn, qn, vn)
    else:
        jm = params[r, 8]
        k = params[r, 9]
        hw = 0.5 * params[r, 10]
        ct = params[r, 11]
        if mode == 2:
            k = _BACKLASH_OMEGA_H * _BACKLASH_OMEGA_H * jm * il / (jm + il) / (h * h)
        s = q - qm
        fs = wp.float32(0.0)
        if s > hw:
            fs = -k * (s - hw)
        if s < -hw:
            fs = -k * (s + hw)
        fdmp = -ct * (v - vm)
        fl = fl + fs + fdmp
        fm = fa - fs - fdmp
        f = _friction_row(fric, fl / il, v, 1.0 / il, r_hat, fb)
        m11 = il + h * (damp + ct)
        m12 = -h * ct
        m22 = jm + h * (ct + da)
        b1 = fl + f
        b2 = fm
        det = m11 * m22 - m12 * m12
        vn = v + h * (m22 * b1 - m12 * b2) / det
        vmn = vm + h * (m11 * b2 - m12 * b1) / det
        out = wp.vec4(q + h * vn, vn, qm + h * vmn, vmn)
    return out


@wp.kernel
def diffsim_rollout_kernel(
    # Model:
    timestep: float,
    n_steps: int,
    params: wp.array2d[float],
    consts: wp.array2d[float],
    row_mode: wp.array[int],
    row_table: wp.array[int],
    inertia_table: wp.array2d[float],
    torque_table: wp.array2d[float],
    table_lo: wp.array[float],
    table_step: wp.array[float],
    # Data in:
    row_offset: wp.array[int],
    row_start: wp.array[int],
    row_length: wp.array[int],
    row_qacc_in: wp.array[float],
    cmd_pos_in: wp.array[float],
    cmd_vel_in: wp.array[float],
    tau_ff_in: wp.array[float],
    servo_on_in: wp.array[float],
    inertia_in: wp.array[float],
    tau_load_in: wp.array[float],
    # Data out (row 0 is the initial state, written by the host):
    qpos_out: wp.array2d[float],
    qvel_out: wp.array2d[float],
    rotor_qpos_out: wp.array2d[float],
    rotor_qvel_out: wp.array2d[float],
):
    # One thread runs one row through all steps; states live in (step, row) arrays, never in
    # loop-carried locals, so Warp's adjoint of the loop (replayed in reverse) is exact.
    r = wp.tid()
    mode = row_mode[r]
    t = row_table[r]
    off = row_offset[r]
    start = row_start[r]
    length = row_length[r]
    if mode > 0:
        # the rotor starts where the transmission spring gives the link the torque its measured
        # motion needs (link inverse dynamics), on the loaded side of the dead band
        q0 = qpos_out[0, r]
        v0 = qvel_out[0, r]
        i0 = off + wp.min(start, length - 1)
        il0 = _link_inertia(inertia_table, t, table_lo[t], table_step[t], q0, inertia_in[i0]) + params[r, 6]
        g0 = _table(torque_table, t, table_lo[t], table_step[t], q0) + tau_load_in[i0]
        k = params[r, 9]
        if mode == 2:
            jm0 = params[r, 8]
            k = _BACKLASH_OMEGA_H * _BACKLASH_OMEGA_H * jm0 * il0 / (jm0 + il0) / (timestep * timestep)
        tau_link = il0 * row_qacc_in[r] - g0 + params[r, 4] * v0
        hw = 0.5 * params[r, 10] * wp.sign(tau_link)
        rotor_qpos_out[0, r] = q0 + tau_link / wp.max(k, 1.0e-12) + hw + params[r, 12]
    for n in range(n_steps):
        s = _step(
            timestep,
            n,
            r,
            params,
            consts,
            mode,
            t,
            inertia_table,
            torque_table,
            table_lo,
            table_step,
            off,
            start,
            length,
            cmd_pos_in,
            cmd_vel_in,
            tau_ff_in,
            servo_on_in,
            inertia_in,
            tau_load_in,
            qpos_out[n, r],
            qvel_out[n, r],
            rotor_qpos_out[n, r],
            rotor_qvel_out[n, r],
        )
        qpos_out[n + 1, r] = s[0]
        qvel_out[n + 1, r] = s[1]
        rotor_qpos_out[n + 1, r] = s[2]
        rotor_qvel_out[n + 1, r] = s[3]


@wp.kernel
def diffsim_loss_kernel(
    # Data in:
    qpos_in: wp.array2d[float],
    sample_row: wp.array[int],
    sample_step: wp.array[int],
    sample_frac: wp.array[float],
    sample_value: wp.array[float],
    sample_weight: wp.array[float],
    # Data out:
    row_loss_out: wp.array[float],
    loss_out: wp.array[float],
):
    k = wp.tid()
    r = sample_row[k]
    n = sample_step[k]
    f = sample_frac[k]
    e = (1.0 - f) * qpos_in[n, r] + f * qpos_in[n + 1, r] - sample_value[k]
    val = sample_weight[k] * e * e
    wp.atomic_add(row_loss_out, r, val)
    wp.atomic_add(loss_out, 0, val)


def rotor_from_link(q: float, tau_link: float, k: float, w: float) -> float:
    """Rotor position whose transmission spring (stiffness k, dead band w) gives the link the
    torque `tau_link`: the starting rotor state (the kernel computes the same)."""
    return q + tau_link / max(k, 1e-12) + 0.5 * w * float(np.sign(tau_link))


@dataclass
class Stream:
    """Commands of one joint of one recording on the physics-step grid (ZOH of the logged samples);
    for a whole-robot recording also the link inertia of the measured pose and the load torque from
    the rest of the robot (load.py; interpolated). None: the table's inertia, no load."""

    cmd_pos: np.ndarray
    cmd_vel: np.ndarray
    tau_ff: np.ndarray
    servo_on: np.ndarray
    inertia: np.ndarray | None = None
    tau_load: np.ndarray | None = None


@dataclass
class Row:
    table: int  # index into the batch's tables (one per model x joint)
    stream: int
    start: int  # physics step of the stream where the row's simulation starts
    mode: int  # 0 rigid, 1 spring transmission, 2 backlash
    q0: float
    v0: float
    a0: float  # measured acceleration at the start (for the transmission's initial deflection)
    consts: tuple[float, float, float]  # friction b, d, invweight0 of the nominal joint


class DiffSim:
    """A fixed set of rows simulated for `n_steps`; `run` gives per-row losses and dL/dparams."""

    def __init__(
        self,
        timestep: float,
        n_steps: int,
        rows: list[Row],
        streams: list[Stream],
        tables: list[tuple[np.ndarray, np.ndarray, float, float]],
        samples: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
        device: str = "cpu",
    ):
        self.h, self.L, self.R, self.device = float(timestep), int(n_steps), len(rows), device
        self.rows = rows
        lens = [len(s.cmd_pos) for s in streams]
        offs = np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int32)

        def cat(attr: str) -> wp.array:
            # a missing stream is zeros: inertia 0 selects the table, load 0 is none
            cols = [
                np.zeros(n) if getattr(s, attr) is None else getattr(s, attr)
                for s, n in zip(streams, lens, strict=True)
            ]
            return wp.array(np.concatenate(cols).astype(np.float32), device=device)

        self.cmd_pos, self.cmd_vel, self.tau_ff, self.servo_on, self.inertia, self.tau_load = (
            cat(a) for a in ("cmd_pos", "cmd_vel", "tau_ff", "servo_on", "inertia", "tau_load")
        )
        ia = lambda x: wp.array(np.asarray(x, np.int32), dtype=wp.int32, device=device)  # noqa: E731
        self.row_offset = ia([offs[r.stream] for r in rows])
        self.row_length = ia([lens[r.stream] for r in rows])
        self.row_start = ia([r.start for r in rows])
        self.row_mode = ia([r.mode for r in rows])
        self.row_qacc = wp.array(np.array([r.a0 for r in rows], np.float32), device=device)
        self.row_table = ia([r.table for r in rows])
        self.consts = wp.array(np.array([r.consts for r in rows], np.float32).reshape(-1, NC), device=device)
        self.inertia_table = wp.array(np.stack([t[0] for t in tables]).astype(np.float32), device=device)
        self.torque_table = wp.array(np.stack([t[1] for t in tables]).astype(np.float32), device=device)
        self.table_lo = wp.array(np.array([t[2] for t in tables], np.float32), device=device)
        self.table_step = wp.array(np.array([t[3] for t in tables], np.float32), device=device)
        shape = (self.L + 1, self.R)
        self.q, self.v, self.qm, self.vm = (
            wp.zeros(shape, dtype=float, device=device, requires_grad=True) for _ in range(4)
        )
        self.params = wp.zeros((self.R, NP), dtype=float, device=device, requires_grad=True)
        self.row_loss = wp.zeros(self.R, dtype=float, device=device, requires_grad=True)
        self.loss = wp.zeros(1, dtype=float, device=device, requires_grad=True)
        self.samples = None
        if samples is not None:
            s_row, s_step, s_frac, s_val, s_w = samples
            self.samples = (
                ia(s_row),
                ia(s_step),
                wp.array(np.asarray(s_frac, np.float32), device=device),
                wp.array(np.asarray(s_val, np.float32), device=device),
                wp.array(np.asarray(s_w, np.float32), device=device),
            )
            self.n_samples = len(s_row)
        self.q0 = np.array([r.q0 for r in rows])
        self.v0 = np.array([r.v0 for r in rows])

    def _initial_state(self, P: np.ndarray, dv0: np.ndarray | None, dvm0: np.ndarray | None = None) -> None:
        """Link at the measured state, velocity offset by `dv0` (a fitted nuisance parameter: the
        measured velocity is noisy); the rotor's position is set by the kernel."""
        if self.device != "cpu":
            raise NotImplementedError("DiffSim fits run on Warp's CPU device")
        q0, v0 = self.q0, self.v0 if dv0 is None else self.v0 + dv0
        vm0 = v0 if dvm0 is None else v0 + dvm0
        qm0 = q0.copy()  # rows with a rotor overwrite it in the kernel (static balance)
        for arr, val in ((self.q, q0), (self.v, v0), (self.qm, qm0), (self.vm, vm0)):
            arr.zero_()
            arr.numpy()[0, :] = val  # CPU arrays alias host memory

    def _launch_steps(self) -> None:
        wp.launch(
            diffsim_rollout_kernel,
            dim=self.R,
            inputs=[
                self.h,
                self.L,
                self.params,
                self.consts,
                self.row_mode,
                self.row_table,
                self.inertia_table,
                self.torque_table,
                self.table_lo,
                self.table_step,
                self.row_offset,
                self.row_start,
                self.row_length,
                self.row_qacc,
                self.cmd_pos,
                self.cmd_vel,
                self.tau_ff,
                self.servo_on,
                self.inertia,
                self.tau_load,
            ],
            outputs=[self.q, self.v, self.qm, self.vm],
            device=self.device,
        )

    def _launch_loss(self) -> None:
        wp.launch(
            diffsim_loss_kernel,
            dim=self.n_samples,
            inputs=[self.q, *self.samples],
            outputs=[self.row_loss, self.loss],
            device=self.device,
        )

    def run(
        self, P: np.ndarray, grad: bool = False, dv0: np.ndarray | None = None, dvm0: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """Per-row sum of weighted squared position errors and, if `grad`, its gradients wrt P and
        the initial-velocity offsets (link + rotor together, rotor alone): (R, 2)."""
        self.params.numpy()[:] = P
        self._initial_state(P, dv0, dvm0)
        self.row_loss.zero_()
        self.loss.zero_()
        if not grad:
            self._launch_steps()
            self._launch_loss()
            return self.row_loss.numpy().astype(np.float64).copy(), None, None
        tape = wp.Tape()
        with tape:
            self._launch_steps()
            self._launch_loss()
        tape.backward(loss=self.loss)
        g = self.params.grad.numpy().astype(np.float64).copy()
        gvm = self.vm.grad.numpy()[0].astype(np.float64)
        gv = np.stack([self.v.grad.numpy()[0] + gvm, gvm], axis=1)
        loss = self.row_loss.numpy().astype(np.float64).copy()
        tape.zero()
        return loss, g, gv

    def trajectory(self, P: np.ndarray, dv0: np.ndarray | None = None) -> np.ndarray:
        """Simulated link positions (n_steps + 1, rows)."""
        self.params.numpy()[:] = P
        self._initial_state(P, dv0)
        self._launch_steps()
        return self.q.numpy().astype(np.float64).copy()
