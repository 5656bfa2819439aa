"""Localising a sim-to-real disagreement: in which regime of the motion is the residual large?

Regimes are defined from the measured data alone (never from a model), per joint:
- reversal: within 30 ms of a sign change of the measured velocity (friction, backlash);
- high_speed: |qd| above its 80th percentile (damping, torque-speed limits);
- high_load: servo torque (measured if logged, else kp |q_cmd - q| of the nominal) above its
  80th percentile (saturation, elasticity);
- fast_command: within 100 ms after the command's rate was in its top 10 % (delay, gains);
- holding: command and joint both still for at least 150 ms (friction, backlash, gravity sag);
- servo_off: the servo is unpowered (servo_on 0; a row only for recordings that log servo_on). The
  effects are fitted where the servo is on; a torque-off free swing tests only the joint's own
  effects (damping, friction, armature), so a held-out residual that concentrates there, with no
  servo-off training samples, is an extrapolation the selection could not check (`coverage_notes`).
"""

from __future__ import annotations

import numpy as np

from helom.sim2real.effects import SERVO_OFF_MIN, servo_off_share
from helom.sim2real.nominal import velocity_estimate

REGIMES = ("reversal", "high_speed", "high_load", "fast_command", "holding")
SERVO_OFF = "servo_off"


def _dilate(mask: np.ndarray, t: np.ndarray, before: float, after: float) -> np.ndarray:
    out = np.zeros_like(mask)
    for i in np.nonzero(mask)[0]:
        out |= (t >= t[i] - before) & (t <= t[i] + after)
    return out


def regime_masks(
    t: np.ndarray,
    q: np.ndarray,
    q_cmd: np.ndarray,
    qd: np.ndarray | None,
    load: np.ndarray,
    servo_on: np.ndarray | None = None,
    with_servo_off: bool = False,
) -> dict:
    """{regime: (T, J) bool}; `load` is a (T, J) servo-torque magnitude. With `with_servo_off`, also
    the servo_off mask (servo_on 0; all False where `servo_on` is None)."""
    v = velocity_estimate(t, q, qd)
    T, J = q.shape
    out = {r: np.zeros((T, J), bool) for r in REGIMES}
    if with_servo_off:
        out[SERVO_OFF] = np.zeros((T, J), bool) if servo_on is None else np.asarray(servo_on) == 0
    cmd_rate = np.abs(np.gradient(q_cmd, t, axis=0))
    for j in range(J):
        vj = v[:, j]
        vscale = max(np.percentile(np.abs(vj), 80), 1e-6)
        sign_change = np.zeros(T, bool)
        moving = np.abs(vj) > 0.05 * vscale
        s = np.sign(vj) * moving
        nz = np.nonzero(s)[0]
        flips = nz[1:][s[nz[1:]] != s[nz[:-1]]]
        sign_change[flips] = True
        out["reversal"][:, j] = _dilate(sign_change, t, 0.03, 0.03)
        out["high_speed"][:, j] = np.abs(vj) >= np.percentile(np.abs(vj), 80)
        out["high_load"][:, j] = load[:, j] >= np.percentile(load[:, j], 80)
        fast = cmd_rate[:, j] >= max(np.percentile(cmd_rate[:, j], 90), 1e-9)
        out["fast_command"][:, j] = _dilate(fast, t, 0.0, 0.1)
        still = (cmd_rate[:, j] < 0.05 * max(np.percentile(cmd_rate[:, j], 90), 1e-9)) & ~moving
        # keep runs of stillness that last >= 150 ms
        hold = np.zeros(T, bool)
        i = 0
        while i < T:
            if still[i]:
                k = i
                while k < T and still[k]:
                    k += 1
                if t[k - 1] - t[i] >= 0.15:
                    hold[i:k] = True
                i = k
            else:
                i += 1
        out["holding"][:, j] = hold
    return out


def regime_table(residual: dict[str, np.ndarray], masks: dict[str, np.ndarray]) -> dict:
    """RMSE of each model's position residual (T, J) in each regime, pooled over joints, with the
    share of samples; `residual` maps model name -> residual."""
    table = {}
    for r in ("all",) + REGIMES + ((SERVO_OFF,) if SERVO_OFF in masks else ()):
        row = {}
        for name, res in residual.items():
            m = np.ones_like(res, bool) if r == "all" else masks[r]
            row[name] = float(np.sqrt(np.mean(res[m] ** 2))) if m.any() else None
        m = np.ones_like(next(iter(residual.values())), bool) if r == "all" else masks[r]
        row["share"] = float(m.mean())
        table[r] = row
    return table


def worst_windows(t: np.ndarray, residual: np.ndarray, width: float = 0.25, n: int = 3) -> list[dict]:
    """The `n` non-overlapping time windows with the largest residual RMSE (joints pooled)."""
    e2 = (residual**2).mean(axis=1)
    starts = np.arange(t[0], max(t[-1] - width, t[0]) + 1e-9, width / 2)
    scored = []
    for s in starts:
        m = (t >= s) & (t < s + width)
        if m.any():
            scored.append((float(np.sqrt(e2[m].mean())), float(s)))
    scored.sort(reverse=True)
    out: list[dict] = []
    for rmse, s in scored:
        if all(abs(s - o["t0"]) >= width for o in out):
            out.append({"t0": s, "t1": s + width, "rmse": rmse})
        if len(out) == n:
            break
    return out


def _speeds(rec) -> np.ndarray:
    """(T, J) |joint velocity| with the servo on (NaN where it is off)."""
    v = np.abs(velocity_estimate(rec.t, rec.q, getattr(rec, "qd", None)))
    on = getattr(rec, "servo_on", None)
    return v if on is None else np.where(np.asarray(on) > 0, v, np.nan)


def coverage_notes(train, held) -> list[str]:
    """Notes on what the held-out data hold and the training data do not (the selection decides on
    training segments only, so there its effects are extrapolated): servo-off samples
    (effects.SERVO_OFF_MIN of the held-out samples, fewer in training), and per joint servo-on speeds
    whose held-out 99th percentile exceeds the fastest training sample."""
    notes = []
    off_t, off_h = servo_off_share(train), servo_off_share(held)
    if off_h >= SERVO_OFF_MIN and off_t < SERVO_OFF_MIN:
        notes.append(
            f"{100 * off_h:.0f} % of the held-out samples have the servo off, against "
            f"{100 * off_t:.1f} % of the training samples: every effect was fitted and selected with "
            "the servo on, so the held-out torque-off motion (a free swing: joint damping, friction, "
            "armature only) is an extrapolation the selection could not check (the servo_off row of "
            "the held-out regime table)"
        )
    if train and held:
        v_t = np.concatenate([_speeds(r) for r in train])
        v_h = np.concatenate([_speeds(r) for r in held])
        for j, name in enumerate(getattr(held[0], "joint_names", None) or range(v_h.shape[1])):
            if np.isnan(v_t[:, j]).all() or np.isnan(v_h[:, j]).all():
                continue
            top, p99 = float(np.nanmax(v_t[:, j])), float(np.nanpercentile(v_h[:, j], 99))
            if p99 > top:
                notes.append(
                    f"joint {name}: the held-out speeds reach {p99:.3g} rad/s (99th percentile, servo on), "
                    f"beyond the fastest training sample ({top:.3g} rad/s): what acts at speed (torque "
                    "limit, damping, the torque-speed line) is extrapolated there"
                )
    return notes
