"""The workflow's "show" step: held-out replays in MuJoCo (whole recordings and windows), their scores,
the residual by regime (also the "find" step's), and the actuator network's evaluation.

A walking robot's replay drifts from the log within a second or two whatever its actuator model
(contact dynamics amplify any difference), so for whole-robot logs the windowed score (each window
replayed from the measured state at its start) is the headline and the whole-recording replay a
secondary number; bench logs keep the whole-recording headline.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from helom.sim2real import actuator_net as an
from helom.sim2real.dataset import Config
from helom.sim2real.model_writer import updated_model
from helom.sim2real.nominal import extract, velocity_estimate
from helom.sim2real.recording import Recording
from helom.sim2real.regimes import regime_masks, regime_table, worst_windows
from helom.sim2real.replay import replay_signals
from helom.sim2real.selection import significance

MIN_WINDOW_SAMPLES = 5
"""A window must span at least this many samples: its first sample is the measured start state
(error 0 by construction), so a shorter window mostly scores its own initial condition."""


@dataclass
class HeldOut:
    rec: Recording
    i0: int
    i1: int


def windows(h: HeldOut, window: float) -> list[HeldOut]:
    """Consecutive windows of `window` s tiling the held-out part h. A last window shorter than half a
    window or than MIN_WINDOW_SAMPLES samples (a recording cut at a fall, or one not a multiple of
    the window) is merged into the one before; a part shorter than one window is a single window."""
    t = h.rec.t[h.i0 : h.i1]
    n_edges = int(np.floor((t[-1] - t[0]) / window + 1e-9)) + 1
    # the small margin keeps a sample that lies on an edge up to rounding in the window it starts
    starts = np.unique(np.searchsorted(t, t[0] + window * np.arange(n_edges) - 1e-6 * window))
    bounds = [h.i0 + int(a) for a in starts if a < len(t)] + [h.i1]
    out: list[HeldOut] = []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        short = b - a < MIN_WINDOW_SAMPLES or (b == h.i1 and h.rec.t[b - 1] - h.rec.t[a] < 0.5 * window)
        if out and short:
            out[-1] = HeldOut(h.rec, out[-1].i0, b)
        else:
            out.append(HeldOut(h.rec, a, b))
    return out


def noise_floor(recs: list[Recording]) -> float:
    """Sensor noise + quantisation RMS of the measured positions. White noise of variance s^2 gives
    4th differences of variance 70 s^2; the motion adds to them wherever it is fast for the sample
    rate, so the median of the squared 4th differences is used (0.455 s^2 x 70 for Gaussian noise:
    robust while the motion dominates fewer than half the samples; the mean overestimated a 100 Hz
    log of a fast arm 10x). An encoder's quantisation (most position steps whole multiples of the
    smallest) is at least tick / sqrt(12)."""
    vals = []
    for r in recs:
        d4 = np.diff(r.q, n=4, axis=0)
        s2 = np.median(d4**2, axis=0) / (70.0 * 0.455)
        for j in range(r.q.shape[1]):
            dq = np.abs(np.diff(r.q[:, j]))
            dq = dq[dq > 1e-12]
            if len(dq) > 10:
                tick = float(np.percentile(dq, 1))
                if np.mean(np.abs(dq / tick - np.round(dq / tick)) < 0.02) > 0.9:
                    s2[j] = max(s2[j], tick**2 / 12)
        vals.append(np.mean(s2))
    return float(np.sqrt(np.mean(vals)))


def split(recs: list[Recording], test: list[Recording] | None, frac: float):
    if test:
        return recs, [HeldOut(r, 0, len(r.t)) for r in test]
    train, held = [], []
    for r in recs:
        cut = r.t[0] + (1 - frac) * (r.t[-1] - r.t[0])
        i = int(np.searchsorted(r.t, cut))
        train.append(r.slice(0, i))
        held.append(HeldOut(r, i, len(r.t)))
    return train, held


def pooled_rmse(res: list[np.ndarray]) -> float:
    a = np.concatenate([r.ravel() for r in res])
    return float(np.sqrt(np.mean(a**2)))


class Models:
    """Nominal and updated MuJoCo models per nominal MJCF (recordings may use several)."""

    def __init__(self, joint_names: list[str]):
        self.joint_names = joint_names
        self.nominal: dict[Path, mujoco.MjModel] = {}

    def get(self, path: Path, cfg: Config | None) -> mujoco.MjModel:
        if not cfg or not any(cfg.values()):
            if path not in self.nominal:
                self.nominal[path] = mujoco.MjModel.from_xml_path(str(path))
            return self.nominal[path]
        return updated_model(path, self.joint_names, cfg)


def replay_one(m: mujoco.MjModel, h: HeldOut, torque_nets=None) -> dict:
    tm = None
    if torque_nets is not None:
        net, hdt = torque_nets
        v = velocity_estimate(h.rec.t, h.rec.q, h.rec.qd)
        tm = an.NetTorqueModel(net, hdt, m.opt.timestep, h.rec.q[h.i0], v[h.i0], h.rec.q_cmd[h.i0])
    return replay_signals(m, h.rec, h.i0, h.i1, torque_model=tm)


def replay_all(models: Models, held: list[HeldOut], cfg: Config | None, torque_nets=None) -> list[dict]:
    return [replay_one(models.get(h.rec.model_path, cfg), h, torque_nets) for h in held]


SOLVER_CAPPED_MAX = 0.01
"""Share of replay steps whose constraint solver may stop at its iteration limit before the report
says so (solver_note)."""


def solver_note(sims: list[dict]) -> str | None:
    """A note when a replay's constraint solver stopped at the model's iteration limit on more than
    SOLVER_CAPPED_MAX of its physics steps: such a step depends on the solver's warm start,
    which no log holds, so a replay started from a logged state misses even a perfect model's own
    motion (Daisy's walking options, 10 iterations: 5e-3 rad in 0.5 s windows, docs/sim2real)."""
    share = max((float(s["solver_capped"]) for s in sims), default=0.0)
    if share <= SOLVER_CAPPED_MAX:
        return None
    return (
        f"the constraint solver stopped at the model's iteration limit on up to {100 * share:.0f} % of "
        "a replay's steps: those steps depend on the solver's warm start, which no recording holds, so "
        "gaps and fits carry that error too; raise <option iterations> (MuJoCo's default 100) in the "
        "recorded model"
    )


def replay_windows(
    models: Models, wins: list[list[HeldOut]], cfg: Config | None, torque_nets=None
) -> list[np.ndarray]:
    """Residuals (simulated - measured q) of every window, each replayed from its own first sample's
    measured state (whole robot: base and other joints too, as replay_signals starts any replay);
    the model is built once per held-out part."""
    out = []
    for ws in wins:
        m = models.get(ws[0].rec.model_path, cfg)
        out += [replay_one(m, w, torque_nets)["q"] - w.rec.q[w.i0 : w.i1] for w in ws]
    return out


def window_mse(res: list[np.ndarray]) -> np.ndarray:
    return np.array([float(np.mean(r**2)) for r in res])


def windowed_score(
    wins: list[list[HeldOut]],
    res_nominal: list[np.ndarray],
    res_updated: list[np.ndarray],
    eps2: float,
    alpha: float,
) -> dict:
    """Pooled RMSE over all windows, nominal and updated, and the paired test over windows (as for
    the validation segments: geometric-mean window MSE improvement, one-sided p)."""
    mse_n, mse_u = window_mse(res_nominal), window_mse(res_updated)
    rel, p = significance(mse_n, mse_u, eps2)
    flat = [w for ws in wins for w in ws]
    return {
        "windows": len(flat),
        "gap_before": pooled_rmse(res_nominal),
        "gap_after": pooled_rmse(res_updated),
        "improvement": rel,
        "p_value": p,
        "significant": bool(rel > 0 and p <= alpha),
        "per_window": [
            {
                "recording": w.rec.name,
                "samples": [w.i0, w.i1],
                "t": [float(w.rec.t[w.i0]), float(w.rec.t[w.i1 - 1])],
                "nominal_rmse": float(np.sqrt(a)),
                "updated_rmse": float(np.sqrt(b)),
            }
            for w, a, b in zip(flat, mse_n, mse_u, strict=True)
        ],
    }


def headline(held: list[HeldOut], gap_before: float, gap_after: float, win: dict, window: float) -> dict:
    """The held-out gap the report leads with: windowed where any held-out part is a whole-robot log
    (its one-start replay drifts whatever the model), else the whole-recording replay."""
    if any(h.rec.whole_robot for h in held):
        return {
            "score": "windowed",
            "gap_before": win["gap_before"],
            "gap_after": win["gap_after"],
            "why": f"whole-robot logs: {window:g} s windows, each replayed from its measured state",
        }
    return {
        "score": "whole_recording",
        "gap_before": gap_before,
        "gap_after": gap_after,
        "why": "bench logs: each held-out part replayed from its first measured state",
    }


def servo_load(rec: Recording, nom) -> np.ndarray:
    """Servo torque magnitude: logged, else the nominal PD torque (a load proxy)."""
    if rec.tau is not None:
        return np.abs(rec.tau)
    kp = np.array([j.kp for j in nom.joints])
    return np.abs(kp * (rec.q_cmd - rec.q))


def find(train: list[Recording], sims: list[dict], models: Models) -> dict:
    """Disagreement per joint and signal, by regime, on the training recordings (nominal replay)."""
    per_joint: dict[str, dict] = {}
    res_all, masks_all = [], {}
    worst = []
    logged = any(r.servo_on is not None for r in train)
    for rec, sim in zip(train, sims, strict=True):
        nom = extract(models.get(rec.model_path, None), rec.joint_names)
        res = rec.q - sim["q"]
        masks = regime_masks(rec.t, rec.q, rec.q_cmd, rec.qd, servo_load(rec, nom), rec.servo_on, logged)
        res_all.append(res)
        for k, v in masks.items():
            masks_all.setdefault(k, []).append(v)
        for w in worst_windows(rec.t - rec.t[0], res):
            worst.append(dict(w, recording=rec.name))
        for j, jn in enumerate(rec.joint_names):
            pj = per_joint.setdefault(jn, {"q": [], "qd": [], "tau": []})
            pj["q"].append(res[:, j])
            if rec.qd is not None:
                pj["qd"].append(rec.qd[:, j] - sim["qd"][:, j])
            if rec.tau is not None:
                pj["tau"].append(rec.tau[:, j] - sim["tau"][:, j])
    signals = {
        jn: {s: (float(np.sqrt(np.mean(np.concatenate(v) ** 2))) if v else None) for s, v in d.items()}
        for jn, d in per_joint.items()
    }
    res = np.concatenate(res_all)
    masks = {k: np.concatenate(v) for k, v in masks_all.items()}
    table = regime_table({"nominal": res}, masks)
    overall = table["all"]["nominal"] or 1e-12
    ranked = sorted(
        ((k, v["nominal"] / overall) for k, v in table.items() if k != "all" and v["nominal"] is not None),
        key=lambda x: -x[1],
    )
    worst.sort(key=lambda w: -w["rmse"])
    return {
        "rmse_by_signal": signals,
        "units": {"q": "rad", "qd": "rad/s", "tau": "Nm"},
        "regimes": table,
        "regimes_ranked": [{"regime": k, "ratio_to_overall": r} for k, r in ranked],
        "worst_windows": worst[:5],
    }


def regimes_heldout(held, nominal_held, updated_held, models) -> dict:
    res_n, res_u, masks_all = [], [], {}
    logged = any(h.rec.servo_on is not None for h in held)
    for h, sn, su in zip(held, nominal_held, updated_held, strict=True):
        r = h.rec.slice(h.i0, h.i1)
        nom = extract(models.get(r.model_path, None), r.joint_names)
        res_n.append(r.q - sn["q"])
        res_u.append(r.q - su["q"])
        masks = regime_masks(r.t, r.q, r.q_cmd, r.qd, servo_load(r, nom), r.servo_on, logged)
        for k, v in masks.items():
            masks_all.setdefault(k, []).append(v)
    masks = {k: np.concatenate(v) for k, v in masks_all.items()}
    return regime_table({"nominal": np.concatenate(res_n), "updated": np.concatenate(res_u)}, masks)


def actuator_net_eval(train, held, wins, models, meas, opts, out_dir: Path) -> dict:
    """Part 4: the actuator network trained on the training data, scored on the held-out data."""
    import torch

    hdt = float(np.median([r.control_dt for r in train]))
    hist = opts.net_history
    tr = an.torque_dataset(train, hist, hdt)
    net = an.train(tr, hist, steps=opts.net_steps)
    an.save(net, out_dir / "actuator_net.npz", train[0].joint_names, hdt)
    err = {"ideal_pd": [], "fitted_pd": [], "actuator_net": []}
    for h in held:
        te = an.torque_dataset([h.rec.slice(h.i0, h.i1)], hist, hdt)
        nom = extract(models.get(h.rec.model_path, None), h.rec.joint_names)
        gains = [np.array([getattr(j, k) for j in nom.joints]) for k in ("kp", "kvp", "kvv")]
        with torch.no_grad():
            pred = net(torch.from_numpy(te.x)).numpy()
        err["ideal_pd"].append(an.pd_torque(te, *gains) - te.tau)
        err["fitted_pd"].append(an.fitted_pd(tr, te) - te.tau)
        err["actuator_net"].append(pred - te.tau)
    sims = replay_all(models, held, None, torque_nets=(net, hdt))
    gap_net = pooled_rmse([s["q"] - m for s, m in zip(sims, meas, strict=True)])
    gap_net_win = pooled_rmse(replay_windows(models, wins, None, torque_nets=(net, hdt)))
    return {
        "model": "actuator_net",
        "torque_source": tr.source,
        "heldout_torque_rmse": {k: pooled_rmse(v) for k, v in err.items()},
        "gap_after_actuator_net": gap_net,
        "gap_after_actuator_net_windowed": gap_net_win,
        "weights": str(out_dir / "actuator_net.npz"),
    }
