"""Localising a sim-to-real disagreement: in which regime of the motion is the residual large?

Regimes are defined from the measured data alone (never from a model), per joint:
- reversal: within 30 ms of a sign change of the measured velocity (friction, backlash);
- high_speed: |qd| above its 80th percentile (damping, torque-speed limits);
- high_load: servo torque (measured if logged, else kp |q_cmd - q| of the nominal) above its
  80th percentile (saturation, elasticity);
- fast_command: within 100 ms after the command's rate was in its top 10 % (delay, gains);
- holding: command and joint both still for at least 150 ms (friction, backlash, gravity sag).
"""

from __future__ import annotations

import numpy as np

from helom.sim2real.nominal import velocity_estimate

REGIMES = ("reversal", "high_speed", "high_load", "fast_command", "holding")


def _dilate(mask: np.ndarray, t: np.ndarray, before: float, after: float) -> np.ndarray:
    out = np.zeros_like(mask)
    for i in np.nonzero(mask)[0]:
        out |= (t >= t[i] - before) & (t <= t[i] + after)
    return out


def regime_masks(
    t: np.ndarray, q: np.ndarray, q_cmd: np.ndarray, qd: np.ndarray | None, load: np.ndarray
) -> dict:
    """{regime: (T, J) bool}; `load` is a (T, J) servo-torque magnitude."""
    v = velocity_estimate(t, q, qd)
    T, J = q.shape
    out = {r: np.zeros((T, J), bool) for r in REGIMES}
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
    for r in ("all",) + REGIMES:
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
