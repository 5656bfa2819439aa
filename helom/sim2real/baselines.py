"""Fixed effect sets fitted without selection, for the real-data comparison: BAM's friction model
family (Rhoban, "Better Actuator Models") as the anchor, and the plain Coulomb + viscous fit the
workflow must beat.

BAM's models, as its paper and code describe them (quoted from memory, not re-checked here):
M1 Coulomb + viscous friction; M2 Stribeck friction; M3 load-dependent friction (friction grows with
the torque through the gearbox); M4 Stribeck + load-dependent; M5 and M6 add a directional
(motor-driving vs driven) split and a quadratic load term. BAM identifies them with its own motor
model (torque constant, resistance, armature, back-EMF) on the same pendulum benches. Here each is the
matching set of library effects (M5 and M6 have no library effect and are not fitted), optionally
with `gain_scale` (the servo's torque constant x firmware gain, which the datasheet-based kp of
benches.py only approximates), fitted by the workflow's own simulator on all training segments and
scored by the same MuJoCo replay of the held-out recordings.
"""

from __future__ import annotations

import time

from helom.sim2real import show
from helom.sim2real.recording import load_recordings
from helom.sim2real.segments import auto_segment

BAM_FAMILY = {
    "M1 (Coulomb + viscous)": ("coulomb_friction", "viscous_damping"),
    "M1 + kp scale": ("coulomb_friction", "viscous_damping", "gain_scale"),
    "M2 + kp scale (Stribeck)": ("coulomb_friction", "viscous_damping", "stribeck_friction", "gain_scale"),
    "M3 + kp scale (load-dependent)": ("coulomb_friction", "viscous_damping", "load_friction", "gain_scale"),
    "M4 + kp scale (Stribeck + load)": (
        "coulomb_friction",
        "viscous_damping",
        "stribeck_friction",
        "load_friction",
        "gain_scale",
    ),
}


def fit_fixed(train_paths, test_paths, effects: tuple[str, ...], opts, log=print) -> dict:
    """Fit `effects` on every segment of the training recordings; held-out RMSE of the MuJoCo
    replays (whole recordings from their first measured state, and `opts.window` s windows)."""
    from helom.sim2real.workflow import engine_for

    t0 = time.time()
    recs = load_recordings(list(train_paths) + list(test_paths))
    train, test = recs[: len(train_paths)], recs[len(train_paths) :]
    engine = engine_for(train, opts.state_step_scale)
    data = engine.data
    ids = list(range(len(data.recs)))
    scales = data.scales(ids)
    seg = opts.segment or auto_segment(scales)
    problem = engine.problem(data.segments(ids, seg), opts.burn_in)
    problem.eps2 = max(show.noise_floor(recs), 1e-6) ** 2
    cfg = {}
    if effects:
        cfg = engine.fit(problem, [(tuple(effects), {})], scales, iters=opts.iters, lr=opts.lr)[0].config
    held = [show.HeldOut(r, 0, len(r.t)) for r in test]
    models = show.Models(train[0].joint_names)
    meas = [h.rec.q for h in held]
    sims = show.replay_all(models, held, cfg)
    wins = [show.windows(h, opts.window) for h in held]
    out = {
        "effects": list(effects),
        "config": cfg,
        "heldout_rmse": show.pooled_rmse([s["q"] - m for s, m in zip(sims, meas, strict=True)]),
        "heldout_rmse_windowed": show.pooled_rmse(show.replay_windows(models, wins, cfg)),
        "seconds": time.time() - t0,
    }
    log(f"{'+'.join(effects) or 'nominal'}: held-out {out['heldout_rmse']:.4g} rad ({out['seconds']:.0f} s)")
    return out


def summary_params(cfg: dict) -> str:
    """One line of fitted values (one joint)."""
    if not cfg:
        return "-"
    (joint,) = cfg
    return "; ".join(
        f"{e}: " + ", ".join(f"{p} {v:.3g}" for p, v in ps.items()) for e, ps in cfg[joint].items()
    )
