"""Warp kernels of the fitting simulator (diffsim.py): coupled dynamics of serial chains in float64.

`kernels(nd)` builds, once per chain size nd (closures over nd: the per-joint loops unroll), the
rollout kernel (one thread per row runs all physics steps; states in (step, row) arrays so that the
adjoint of the dynamic step loop is exact) and the loss kernel. diffsim.py documents the model.
"""

# no `from __future__ import annotations`: Warp reads the kernels' closure types from annotations
import functools

import warp as wp

from helom.sim2real.chain import SLIDE

F = wp.float64
(
    P_KP,
    P_KVP,
    P_KVV,
    P_TAUMAX,
    P_DAMP,
    P_FRIC,
    P_ARM,
    P_DELAY,
    P_JM,
    P_KS,
    P_W,
    P_DQM0,
    P_FB,
    P_FD,
    P_FS,
    P_VS,
    P_KL,
    P_CLO,
    P_CHI,
    P_STIFF,
    P_SPREF,
) = range(21)
NP = 21
"""P_DQM0: the rotor's initial offset from static balance (a per-segment nuisance parameter).
P_FB, P_FD: friction-loss constraint damping b = 2 / (dmax timeconst) and impedance d (solref/solimp).
P_FS, P_VS: Stribeck friction: extra friction loss P_FS exp(-(qd / P_VS)^2). P_KL: load-dependent
friction loss P_KL |servo torque| (the servo torque of the previous physics step; the first step's
own at the start). P_CLO, P_CHI: the
command's ctrlrange. P_STIFF, P_SPREF: joint spring stiffness and rest position."""
NO_LIMIT = 1.0e9
BACKLASH_OMEGA_H = 0.3
"""Backlash contact stiffness is set so that the contact oscillation has omega * timestep = 0.3:
as stiff as the explicit spring allows at the model's timestep."""
PGS_ITERS = 24
"""Projected Gauss-Seidel sweeps over a chain's friction rows per step (warm-started; skipped when
the chain has no friction). MuJoCo's own solver must converge for the two to agree: Newton with its
default iterations does (1e-10 rad on a 3-joint arm whose joints all stick); Daisy's walking options
(iterations 10, ls_iterations 20) stop it early when several joints stick (up to 5e-3 rad)."""
MAX_JOINTS = 4


@wp.func
def _lerp_stream(x: wp.array[F], off: int, length: int, pos: F) -> F:
    p = wp.clamp(pos, F(0.0), F(float(length - 1)))
    i0 = int(wp.floor(p))
    i1 = wp.min(i0 + 1, length - 1)
    f = p - F(float(i0))
    return (F(1.0) - f) * x[off + i0] + f * x[off + i1]


@wp.func
def _rot(axis: wp.vec3d, angle: F) -> wp.mat33d:
    return wp.quat_to_matrix(wp.quat_from_axis_angle(axis, angle))


@wp.func
def _clip(x: F, lo: F, hi: F) -> F:
    return wp.min(wp.max(x, lo), hi)


@functools.cache
def kernels(nd: int):
    """Rollout and loss kernels for chains of (at most) nd joints."""
    VecN = wp.types.vector(nd, F)
    MatN = wp.types.matrix((nd, nd), F)
    MatN3 = wp.types.matrix((nd, 3), F)

    @wp.func
    def unit(i: int) -> VecN:
        v = VecN()
        v[i] = F(1.0)
        return v

    @wp.func
    def solve(A: MatN, b: VecN) -> VecN:
        if wp.static(nd == 1):
            return VecN(b[0] / A[0, 0])
        else:
            return wp.inverse(A) @ b

    @wp.func
    def inverse(A: MatN) -> MatN:
        if wp.static(nd == 1):
            return MatN(F(1.0) / A[0, 0])
        else:
            return wp.inverse(A)

    @wp.func
    def dynamics(
        c: int,
        q: VecN,
        v: VecN,
        gravity: wp.vec3d,
        jtype: wp.array2d[int],
        fix_pos: wp.array2d[wp.vec3d],
        fix_rot: wp.array2d[wp.mat33d],
        axis: wp.array2d[wp.vec3d],
        jpos: wp.array2d[wp.vec3d],
        ref: wp.array2d[F],
        mass: wp.array2d[F],
        com: wp.array2d[wp.vec3d],
        inertia: wp.array2d[wp.mat33d],
    ):
        # root-to-tip sweep in world coordinates; spatial velocities (w, vO) are of the body point at
        # the world origin, so a joint's motion subspace is (axis, anchor x axis) for a hinge
        R = wp.identity(n=3, dtype=F)
        p = wp.vec3d()
        w = wp.vec3d()
        vO = wp.vec3d()
        aw = wp.vec3d()
        aO = -gravity  # the base accelerates up at g: inertial forces then include gravity
        JA = MatN3()
        JB = MatN3()
        M = MatN()
        bias = VecN()
        for k in range(nd):
            R0 = R @ fix_rot[c, k]
            p0 = p + R @ fix_pos[c, k]
            ax = R0 @ axis[c, k]
            th = q[k] - ref[c, k]
            Rk = R0
            pk = p0 + ax * th
            Sa = wp.vec3d()
            Sl = ax
            if jtype[c, k] != SLIDE:
                Rk = R0 @ _rot(axis[c, k], th)
                anchor = p0 + R0 @ jpos[c, k]
                pk = anchor - Rk @ jpos[c, k]
                Sa = ax
                Sl = wp.cross(anchor, ax)
            qd = v[k]
            w = w + Sa * qd
            vO = vO + Sl * qd
            aw = aw + wp.cross(w, Sa) * qd
            aO = aO + (wp.cross(w, Sl) + wp.cross(vO, Sa)) * qd
            JA = JA + wp.outer(unit(k), Sa)
            JB = JB + wp.outer(unit(k), Sl)
            m = mass[c, k]
            cw = pk + Rk @ com[c, k]
            Iw = Rk @ inertia[c, k] @ wp.transpose(Rk)
            vc = vO + wp.cross(w, cw)
            ac = aO + wp.cross(aw, cw) + wp.cross(w, vc)
            fl = ac * m
            nO = Iw @ aw + wp.cross(w, Iw @ w) + wp.cross(cw, fl)
            bias = bias + JA @ nO + JB @ fl
            C = wp.skew(cw)
            Io = Iw + (C @ wp.transpose(C)) * m
            X = (JA @ C @ wp.transpose(JB)) * m
            M = M + JA @ Io @ wp.transpose(JA) + X + wp.transpose(X) + (JB @ wp.transpose(JB)) * m
            R = Rk
            p = pk
        return M, bias

    @wp.kernel(module="unique")
    def rollout_kernel(
        # Model:
        timestep: F,
        n_steps: int,
        gravity: wp.vec3d,
        params: wp.array3d[F],
        row_mode: wp.array2d[int],
        row_chain: wp.array[int],
        jtype: wp.array2d[int],
        fix_pos: wp.array2d[wp.vec3d],
        fix_rot: wp.array2d[wp.mat33d],
        axis: wp.array2d[wp.vec3d],
        jpos: wp.array2d[wp.vec3d],
        ref: wp.array2d[F],
        mass: wp.array2d[F],
        com: wp.array2d[wp.vec3d],
        inertia: wp.array2d[wp.mat33d],
        chain_M0: wp.array[MatN],
        # Data in:
        row_offset: wp.array2d[int],
        row_start: wp.array[int],
        row_length: wp.array[int],
        row_qacc_in: wp.array[VecN],
        cmd_pos_in: wp.array[F],
        cmd_vel_in: wp.array[F],
        tau_ff_in: wp.array[F],
        servo_on_in: wp.array[F],
        # Data out (step 0 of qpos/qvel/rotor_qvel is the initial state, written by the host):
        qpos_out: wp.array2d[VecN],
        qvel_out: wp.array2d[VecN],
        rotor_qpos_out: wp.array2d[VecN],
        rotor_qvel_out: wp.array2d[VecN],
        servo_out: wp.array2d[VecN],
        friction_out: wp.array2d[VecN],
    ):
        # One thread runs one row through all steps; states live in (step, row) arrays, never in
        # loop-carried locals, so Warp's adjoint of the dynamic loop (replayed in reverse) is exact.
        r = wp.tid()
        c = row_chain[r]
        start = row_start[r]
        length = row_length[r]
        h = timestep
        # constants of the row: invweight0 at qpos0 (MuJoCo's friction regulariser) and the
        # transmission stiffness (backlash: from the link inertia at qpos0)
        M0 = chain_M0[c]
        arm = VecN()
        for k in range(nd):
            arm = arm + unit(k) * params[r, k, P_ARM]
        M0i = inverse(M0 + wp.diag(arm))
        ks = VecN()
        for k in range(nd):
            kk = params[r, k, P_KS]
            if row_mode[r, k] == 2:
                jm = params[r, k, P_JM]
                il = M0[k, k] + params[r, k, P_ARM]
                kk = F(BACKLASH_OMEGA_H * BACKLASH_OMEGA_H) * jm * il / (jm + il) / (h * h)
            ks = ks + unit(k) * kk
        # rotors start where their springs give the links the torque the measured motion needs
        q0 = qpos_out[0, r]
        v0 = qvel_out[0, r]
        M, bias = dynamics(c, q0, v0, gravity, jtype, fix_pos, fix_rot, axis, jpos, ref, mass, com, inertia)
        tau0 = (M + wp.diag(arm)) @ row_qacc_in[r] + bias
        qm0 = VecN()
        for k in range(nd):
            qk = q0[k]
            if row_mode[r, k] > 0:
                tl = (
                    tau0[k]
                    + params[r, k, P_DAMP] * v0[k]
                    + params[r, k, P_STIFF] * (q0[k] - params[r, k, P_SPREF])
                )
                qk = q0[k] + tl / wp.max(ks[k], F(1.0e-12)) + F(0.5) * params[r, k, P_W] * wp.sign(tl)
                qk = qk + params[r, k, P_DQM0]
            qm0 = qm0 + unit(k) * qk
        rotor_qpos_out[0, r] = qm0
        for n in range(n_steps):
            q = qpos_out[n, r]
            v = qvel_out[n, r]
            qm = rotor_qpos_out[n, r]
            vm = rotor_qvel_out[n, r]
            Mn, bn = dynamics(c, q, v, gravity, jtype, fix_pos, fix_rot, axis, jpos, ref, mass, com, inertia)
            Mn = Mn + wp.diag(arm)
            f_link = -bn
            d_link = VecN()
            f_rot = VecN()
            d_rot = VecN()
            servo = VecN()
            fmax = VecN()
            aref = VecN()
            rreg = VecN()
            prev = servo_out[n, r]  # step n's servo torque is stored at n + 1: index 0 stays zero
            for k in range(nd):
                off = row_offset[r, k]
                x = F(float(start + n)) - params[r, k, P_DELAY] / h
                cpos = _clip(
                    _lerp_stream(cmd_pos_in, off, length, x), params[r, k, P_CLO], params[r, k, P_CHI]
                )
                vc = _lerp_stream(cmd_vel_in, off, length, x)
                idx = wp.min(start + n, length - 1)
                tff = tau_ff_in[off + idx]
                on = servo_on_in[off + idx]
                mode = row_mode[r, k]
                qa = q[k]
                va = v[k]
                if mode > 0:
                    qa = qm[k]
                    va = vm[k]
                tmax = params[r, k, P_TAUMAX]
                fp = params[r, k, P_KP] * (cpos - qa) - params[r, k, P_KVP] * va
                dp = params[r, k, P_KVP]
                if fp > tmax:
                    fp = tmax
                    dp = F(0.0)
                if fp < -tmax:
                    fp = -tmax
                    dp = F(0.0)
                fv = params[r, k, P_KVV] * (vc - va)
                dv = params[r, k, P_KVV]
                if fv > tmax:
                    fv = tmax
                    dv = F(0.0)
                if fv < -tmax:
                    fv = -tmax
                    dv = F(0.0)
                fa = on * (fp + fv)
                da = on * (dp + dv)
                damp = params[r, k, P_DAMP]
                fpass = -damp * v[k] - params[r, k, P_STIFF] * (q[k] - params[r, k, P_SPREF]) + tff
                if mode == 0:
                    f_link = f_link + unit(k) * (fpass + fa)
                    d_link = d_link + unit(k) * (damp + da)
                else:
                    hw = F(0.5) * params[r, k, P_W]
                    s = q[k] - qm[k]
                    fs = F(0.0)
                    if s > hw:
                        fs = -ks[k] * (s - hw)
                    if s < -hw:
                        fs = -ks[k] * (s + hw)
                    f_link = f_link + unit(k) * (fpass + fs)
                    d_link = d_link + unit(k) * damp
                    f_rot = f_rot + unit(k) * (fa - fs)
                    d_rot = d_rot + unit(k) * da
                servo = servo + unit(k) * fa
                # friction loss magnitude: constant + Stribeck + load-dependent (the previous step's servo
                # torque, as the replay applies it before each step)
                vs = wp.max(params[r, k, P_VS], F(1.0e-9))
                fk = params[r, k, P_FRIC] + params[r, k, P_FS] * wp.exp(-(v[k] / vs) * (v[k] / vs))
                pk = prev[k]
                if n == 0:
                    pk = fa  # the first step's own torque (the replay computes it the same way)
                fk = fk + params[r, k, P_KL] * wp.abs(pk)
                fmax = fmax + unit(k) * fk
                aref = aref + unit(k) * (-params[r, k, P_FB] * v[k])
                d = params[r, k, P_FD]
                rreg = rreg + unit(k) * ((F(1.0) - d) / d * M0i[k, k])
            Mi = inverse(Mn)
            a0 = Mi @ f_link
            f = friction_out[n, r]  # warm start (likewise shifted by one)
            if wp.max(fmax) > F(0.0):
                for _it in range(PGS_ITERS):
                    for k in range(nd):
                        g = wp.dot(Mi[k], f) + a0[k] - aref[k] + rreg[k] * f[k]
                        fk = _clip(f[k] - g / (Mi[k, k] + rreg[k]), -fmax[k], fmax[k])
                        f = f + unit(k) * (fk - f[k])
            vn = v + solve(Mn + wp.diag(d_link) * h, f_link + f) * h
            vmn = VecN()
            for k in range(nd):
                if row_mode[r, k] > 0:
                    vmn = vmn + unit(k) * (vm[k] + h * f_rot[k] / (params[r, k, P_JM] + h * d_rot[k]))
            qpos_out[n + 1, r] = q + vn * h
            qvel_out[n + 1, r] = vn
            rotor_qpos_out[n + 1, r] = qm + vmn * h
            rotor_qvel_out[n + 1, r] = vmn
            servo_out[n + 1, r] = servo
            friction_out[n + 1, r] = f

    @wp.kernel(module="unique")
    def loss_kernel(
        # Data in:
        qpos_in: wp.array2d[VecN],
        sample_row: wp.array[int],
        sample_dof: wp.array[int],
        sample_step: wp.array[int],
        sample_frac: wp.array[F],
        sample_value: wp.array[F],
        sample_weight: wp.array[F],
        # Data out:
        row_loss_out: wp.array[F],
        loss_out: wp.array[F],
    ):
        i = wp.tid()
        r = sample_row[i]
        k = sample_dof[i]
        n = sample_step[i]
        f = sample_frac[i]
        e = (F(1.0) - f) * qpos_in[n, r][k] + f * qpos_in[n + 1, r][k] - sample_value[i]
        val = sample_weight[i] * e * e
        wp.atomic_add(row_loss_out, r, val)
        wp.atomic_add(loss_out, 0, val)

    return rollout_kernel, loss_kernel, VecN, MatN
