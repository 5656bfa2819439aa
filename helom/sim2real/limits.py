"""Torque limits the training data cannot decide.

A torque limit is one effect with a value per joint (effects.py), so naming it for the joints whose
servo saturates also fits one for joints whose servo never does. On those the fit is free above the
largest torque their servo gives: every value there replays the training recordings the same, and
the fitted number is wherever the optimiser stopped (tuning seed 379's first joint: 65 Nm fitted,
11.1 Nm true, never reached; docs/sim2real/README.md section 3). What the data do say is a lower
bound, the largest drive torque of the fitted model's replays of the training recordings, and the
report gives that instead of pretending to a value.
"""

from __future__ import annotations

import numpy as np

from helom.sim2real.dataset import Config

BINDS = 0.99
"""A limit binds when a training replay's drive torque reaches this share of it (the replay's torque
is sampled at the recording's rate, so a brief saturation between samples reads a little lower)."""


def unbound_limits(
    cfg: Config, joint_names: list[str], sims: list[dict], times: list[np.ndarray], burn_in: float
) -> dict[str, dict]:
    """{joint: {"tau_max_fitted", "largest_torque"}} for every joint whose fitted torque limit (cfg)
    the drive torque never reaches in `sims` (replay_signals dicts of the training recordings, replayed
    under cfg from their first samples, at `times`; columns in joint_names order), leaving out each
    replay's first `burn_in` seconds as the fits' loss does: a replay starts from an estimated velocity,
    and its servo's first torques answer that estimate (tuning seed 379: 33 Nm at t = 0, at most 8.6 Nm
    after 0.05 s, on a joint whose true limit is 11.1 Nm)."""
    out = {}
    keep = [t - t[0] >= burn_in for t in times]
    for j, jn in enumerate(joint_names):
        p = cfg.get(jn, {}).get("torque_limit")
        if not p or "tau_max" not in p or not any(k.any() for k in keep):
            continue
        peak = max(float(np.max(np.abs(s["tau"][k, j]))) for s, k in zip(sims, keep, strict=True) if k.any())
        if peak < BINDS * p["tau_max"]:
            out[jn] = {"tau_max_fitted": float(p["tau_max"]), "largest_torque": peak}
    return out


def unbound_note(jn: str, u: dict) -> str:
    return (
        f"torque_limit on {jn} never binds in the training replays (largest drive torque "
        f"{u['largest_torque']:.3g} Nm, fitted limit {u['tau_max_fitted']:.3g} Nm): the data bound it only "
        f"from below, tau_max >= {u['largest_torque']:.3g} Nm; the fitted value is not a measurement"
    )
