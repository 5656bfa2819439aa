"""The sim-to-real gap workflow: replay, find, name, add, show.

- replay: plain MuJoCo, nominal model, recorded commands, from the first measured state;
- find: residual per joint and signal, by regime (regimes.py) and worst time windows;
- name: fit every library effect on training segments through a fitting simulator as faithful as the
  replay (fixed-base models: the Warp chain simulator, diffsim.py, gradients by wp.Tape; floating-base
  whole-robot logs: MuJoCo itself, mjfit.py), then decide which effects the data supports on
  held-out segments and held-out operating points (selection.py states the criterion); nothing is
  named on data the nominal model explains;
- add: updated MJCF per nominal model + actuator-parameter JSON (model_writer.py);
- show: MuJoCo replay of held-out data (other recordings, or each recording's last `holdout_frac`)
  with nominal and updated models, whole recordings and `window`-second windows (show.py).
If the named effects explain less than half of the validation gap, no effect is named and the
learned actuator model (actuator_net.py) is trained and scored instead.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from helom.sim2real import show
from helom.sim2real.dataset import Dataset, Problem, cfg_effects
from helom.sim2real.fit import fit, polish_fits, refine
from helom.sim2real.limits import unbound_limits, unbound_note
from helom.sim2real.model_writer import write_actuator_params, write_updated_model
from helom.sim2real.recording import load_recordings
from helom.sim2real.regimes import coverage_notes
from helom.sim2real.selection import Engine, Selector
from helom.sim2real.show import MIN_WINDOW_SAMPLES, HeldOut, Models, windows

__all__ = ["MIN_WINDOW_SAMPLES", "HeldOut", "Models", "OptionError", "Options", "run_workflow", "windows"]


@dataclass
class Options:
    """Options of one workflow run (command-line flags of scripts/sim2real_gap.py)."""

    holdout_frac: float = 0.3
    """Without --test, the last fraction of every recording is held out."""
    segment: float | None = None
    """s, fitting segment length; None: two natural periods of servo + load, 0.5-2 s."""
    burn_in: float = 0.05
    """s at the start of each segment left out of the loss."""
    iters: int = 80
    """Adam iterations per full fit (the MuJoCo backend: iters / 5 Levenberg-Marquardt iterations)."""
    screen_iters: int = 25
    """Adam iterations of the screening fit every candidate of a round gets."""
    finalists: int = 2
    """Candidates of a round (by penalised screening objective) refined by a full fit."""
    max_segments: int = 32
    """At most this many fit and as many validation segments (evenly spread over the recordings)."""
    val_split: int = 1
    """Score each validation segment (and each held-out operating point's) as this many consecutive
    parts, each replayed from its measured start (`segments.split_segments`); the fits keep `segment`."""
    final_refit: bool = False
    """Refit the named set on every training segment (the fit and the validation segments),
    warm-started from its selection fit, and keep the refit if its whole-recording replays of the
    training data are no worse (selection.Selector.final_refit): selection decides on held-out
    segments; the parameters it reports need not come from half of the data."""
    lr: float = 0.2
    """Adam step on log parameters."""
    max_effects: int = 4
    """Most effects a model may be given."""
    pair_top: int = 3
    """When no single effect passes a round, every pair of the round's this many best singles (by
    validation improvement) is tried as one step, by the same criterion (0 or 1: no pairs). On since
    the 20-seed tuning benchmark of 2026-12-18 (docs/sim2real/README.md section 2)."""
    resume: bool = True
    """After the held-out operating-point test drops an effect, forward selection resumes from what
    stays with the dropped effects out of the library (selection.py, step 2)."""
    effects: tuple[str, ...] = ()
    """Restrict the library to these effects (empty: all of effects.EFFECT_NAMES)."""
    long_tolerance: float = 0.0
    """A step may worsen whole-recording replays of the training data this much (relative MSE; 0: an
    added effect must not worsen them; floating-base logs skip the check: a walking robot's
    whole-recording replay drifts whatever the model)."""
    stop_ratio: float = 1.2
    """Stop adding effects once validation RMSE is this close to the noise floor (its estimate from the
    positions can be high at low sample rates: the significance test does the stopping otherwise)."""
    rel_min: float = 0.10
    """Least relative improvement of geometric-mean segment MSE for an effect to count."""
    alpha: float = 0.01
    """Significance level of the one-sided paired t-tests (the held-out operating-point test; forward
    selection too when the recordings hold one operating point)."""
    screen_alpha: float = 0.05
    """Significance level of forward selection when a held-out operating-point test follows it (the
    recordings span several gains or signal types): there the operating-point test, at `alpha`, is
    the confirmation. An effect that acts on a few segments only (a torque limit that binds on some)
    cannot reach p <= 0.01 on 20-32 validation segments whatever its size; it can on the pooled
    segments of every held-out point."""
    penalty: float = 0.05
    """Relative score penalty per fitted parameter (parsimony among equals)."""
    explain_min: float = 0.5
    """The named set must explain this share of the nominal validation error above the noise floor
    (the validation score of a perfect model, eps2 = sigma^2; selection.py, step 3)."""
    net_history: int = 3
    """Actuator network: samples of history."""
    net_steps: int = 1500
    """Actuator network: training steps."""
    actuator_net: bool = False
    """Also train and score the actuator network when effects explain the gap."""
    plots: bool = True
    """Write the report's PNG figures."""
    window: float = 0.5
    """s, windowed held-out score: each window replayed from its measured start."""
    state_step_scale: float = 1.0
    """Scale of the Adam step of the segments' initial-velocity offsets (the nuisance parameters of
    every fit and score; `dataset.Problem.state_step`: 2 % of the recordings' 95th-percentile speed at
    1). Adam moves every offset by about its step from the first iteration, whatever its gradient: on
    a backlash chain (tuning seed 868) the full step made the nuisance fit of the true model worse
    than none (log MSE -9.68 -> -8.96 in 20 iterations), while 0.25 improved it (-9.92). Not the
    default: on 16 backlash chains of the tuning seeds 0.25 gained 3 of 70 parameters, lost one cut
    across the 70 % line and took 25 % longer (docs/sim2real/README.md section 3). The MuJoCo fitting
    simulator (whole-robot logs, Levenberg-Marquardt) does not read it."""
    polish_rounds: int = 2
    """Rounds of block-coordinate descent on the named model once selection is done
    (selection.Selector.polish, fit.polish_fits: the segments' offsets at fixed parameters, then the
    parameters at fixed offsets); 0: the selection fit's parameters as they are. The names never
    change by it. The MuJoCo fitting simulator (Levenberg-Marquardt, no offsets) has no polish."""


FIT_STEP_OPTIONS = ("state_step_scale", "polish_rounds")
"""The Options of the fit's steps both command lines (scripts/sim2real_gap.py, sim2real_benchmark.py)
take, as --state-step-scale and --polish-rounds (add_fit_step_arguments)."""


def add_fit_step_arguments(ap) -> None:
    """--state-step-scale and --polish-rounds on an argparse parser, defaults from Options; the parsed
    values are `{name: getattr(args, name) for name in FIT_STEP_OPTIONS}`."""
    d = Options()
    ap.add_argument(
        "--state-step-scale",
        type=float,
        default=d.state_step_scale,
        help="scale of the Adam step of the segments' initial-velocity offsets (Options.state_step_scale)",
    )
    ap.add_argument(
        "--polish-rounds",
        type=int,
        default=d.polish_rounds,
        help="offset / parameter alternations on the named model after selection "
        "(Options.polish_rounds; 0: none)",
    )


class OptionError(ValueError):
    """A bad option value: the message names the option (and its command-line flag)."""

    def __init__(self, name: str, value, problem: str):
        flag = "--" + name.replace("_", "-")
        super().__init__(f"option {name} ({flag}) = {value!r}: {problem}")


def check_options(opts: Options) -> None:
    """Option values that need no data, checked before anything is read or written."""
    from helom.sim2real.effects import EFFECT_NAMES

    w = opts.window
    if isinstance(w, bool) or not isinstance(w, int | float) or not np.isfinite(w) or w <= 0:
        raise OptionError("window", w, "expected a positive number of seconds")
    seg = opts.segment
    if seg is not None and (
        isinstance(seg, bool) or not isinstance(seg, int | float) or not np.isfinite(seg) or seg <= 0
    ):
        raise OptionError("segment", seg, "expected a positive number of seconds (or None: per recording)")
    for name in ("max_segments", "val_split"):
        n = getattr(opts, name)
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise OptionError(name, n, "expected a positive whole number")
    n = opts.polish_rounds
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise OptionError("polish_rounds", n, "expected a whole number >= 0")
    v = opts.state_step_scale
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v <= 0:
        raise OptionError("state_step_scale", v, "expected a positive number")
    for name in ("alpha", "screen_alpha"):
        v = getattr(opts, name)
        if isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v < 1:
            raise OptionError(name, v, "expected a significance level in (0, 1)")
    if opts.screen_alpha < opts.alpha:
        raise OptionError(
            "screen_alpha",
            opts.screen_alpha,
            f"below alpha {opts.alpha}: the screen may not be stricter than the confirmation",
        )
    bad = [e for e in opts.effects if e not in EFFECT_NAMES]
    if bad:
        raise OptionError(
            "effects", list(opts.effects), f"unknown {bad}; the library has {list(EFFECT_NAMES)}"
        )


def check_window(held: list[HeldOut], window: float) -> None:
    """The window must hold MIN_WINDOW_SAMPLES samples of every held-out part it cuts (a part
    shorter than one window is one window, whatever its length)."""
    for h in held:
        t = h.rec.t[h.i0 : h.i1]
        if len(t) < 2 or t[-1] - t[0] < window:
            continue
        dt = float(np.median(np.diff(t)))
        if window < MIN_WINDOW_SAMPLES * dt * (1 - 1e-6):
            raise OptionError(
                "window",
                window,
                f"shorter than {MIN_WINDOW_SAMPLES} samples of {h.rec.name} (sample period {dt:.3g} s): "
                f"give at least {MIN_WINDOW_SAMPLES * dt:.3g} s",
            )


def engine_for(train, state_scale: float = 1.0) -> Engine:
    """The fitting simulator for these recordings: MuJoCo itself for floating-base (whole-robot)
    models, whose contacts no chain simulator reproduces; the Warp chain simulator otherwise.
    `state_scale`: Options.state_step_scale (the chain simulator's nuisance fits)."""
    import mujoco

    from helom.sim2real.recording import free_joint

    paths = {r.model_path for r in train}
    if any(free_joint(mujoco.MjModel.from_xml_path(str(p))) >= 0 for p in paths):
        from helom.sim2real import mjfit

        data = mjfit.MjDataset(train)
        return Engine("mujoco", data, lambda segs, b: mjfit.MjProblem(data, segs, b), mjfit.fit, mjfit.refine)
    data = Dataset(train)
    return Engine(
        "warp_chain", data, lambda segs, b: Problem(data, segs, b, state_scale), fit, refine, polish_fits
    )


def run_workflow(
    paths: list[str | Path],
    out_dir: str | Path,
    test_paths: list[str | Path] | None = None,
    opts: Options | None = None,
    log=print,
) -> dict:
    """Run the workflow; writes DIR/report.json, report.md, plots, models/ and actuator_params.json."""
    opts = opts or Options()
    check_options(opts)
    t_start = time.time()
    recs = load_recordings(list(paths) + list(test_paths or []))  # all validated before any output
    test_recs = recs[len(paths) :] if test_paths else None
    recs = recs[: len(paths)]
    out_dir = Path(out_dir)
    joint_names = recs[0].joint_names
    train, held = show.split(recs, test_recs, opts.holdout_frac)
    check_window(held, opts.window)
    wins = [windows(h, opts.window) for h in held]
    models = Models(joint_names)
    sigma = show.noise_floor(recs + (test_recs or []))

    # -- replay + find ------------------------------------------------------------------------
    nominal_train = show.replay_all(models, [HeldOut(r, 0, len(r.t)) for r in train], None)
    nominal_held = show.replay_all(models, held, None)
    find = show.find(train, nominal_train, models)

    # -- name -----------------------------------------------------------------------------------
    engine = engine_for(train, opts.state_step_scale)
    for note in engine.data.notes:
        log(note)
    sel = Selector(engine, opts, sigma, log)
    res = sel.run()
    named, final_cfg = res["named"], res["config"]
    eps2 = sel.eps2
    gap_significant = np.sqrt(res["val_nominal"]) > 3 * sigma

    # -- add --------------------------------------------------------------------------------------
    out_dir.mkdir(parents=True, exist_ok=True)
    written, notes = {}, list(engine.data.notes)
    if named:
        for p in sorted({r.model_path for r in recs + (test_recs or [])}):
            path, nts = write_updated_model(
                p, joint_names, final_cfg, out_dir / "models" / f"{p.stem}_updated.xml"
            )
            written[p] = path
            notes += nts
    # held-out regimes the training data lack (servo off, faster motion): the report says so
    for cover in coverage_notes(train, [h.rec.slice(h.i0, h.i1) for h in held]):
        log(f"note: {cover}")
        notes.append(cover)
    write_actuator_params(out_dir / "actuator_params.json", joint_names, final_cfg, written)
    unbound = {}
    # a limit fitted where the servo never saturates is a bound, not a value (limits.py); not checked on
    # whole-robot logs (mjfit), whose joints of one actuator type share one limit
    if "torque_limit" in named and engine.name != "mujoco":
        whole = [HeldOut(r, 0, len(r.t)) for r in train]
        sims = show.replay_all(models, whole, final_cfg)
        unbound = unbound_limits(final_cfg, joint_names, sims, [r.t for r in train], opts.burn_in)
        for jn, u in unbound.items():
            log(f"note: {unbound_note(jn, u)}")
            notes.append(unbound_note(jn, u))

    # -- show -------------------------------------------------------------------------------------
    meas = [h.rec.q[h.i0 : h.i1] for h in held]
    updated_held = show.replay_all(models, held, final_cfg) if named else nominal_held
    # the updated model's replays too: a fitted friction can make the solver stop at its limit
    capped = show.solver_note(nominal_train + nominal_held + updated_held)
    if capped:
        log(f"note: {capped}")
        notes.append(capped)
    gap_before = show.pooled_rmse([s["q"] - m for s, m in zip(nominal_held, meas, strict=True)])
    gap_after = show.pooled_rmse([s["q"] - m for s, m in zip(updated_held, meas, strict=True)])
    win_nominal = show.replay_windows(models, wins, None)
    win_updated = show.replay_windows(models, wins, final_cfg) if named else win_nominal
    windowed = dict(
        window=opts.window, **show.windowed_score(wins, win_nominal, win_updated, eps2, opts.alpha)
    )
    headline = show.headline(held, gap_before, gap_after, windowed, opts.window)
    candidates = sel.candidates
    for entry, r in zip(candidates[: len(sel.round1)], sel.round1, strict=True):
        sims = show.replay_all(models, held, r.config)
        entry["heldout_rmse"] = show.pooled_rmse([s["q"] - m for s, m in zip(sims, meas, strict=True)])
        entry["heldout_rmse_windowed"] = show.pooled_rmse(show.replay_windows(models, wins, r.config))
    held_regimes = show.regimes_heldout(held, nominal_held, updated_held, models)

    fallback = net_eval = None
    explains_well = res["explains_well"]
    if gap_significant and not explains_well:
        log("no library effect explains the gap well: training the actuator network instead")
    if opts.actuator_net or (gap_significant and not explains_well):
        net_eval = show.actuator_net_eval(train, held, wins, models, meas, opts, out_dir)
        if gap_significant and not explains_well:
            fallback = net_eval

    report = {
        "recordings": [str(r.path) for r in recs],
        "heldout": [{"recording": str(h.rec.path), "samples": [h.i0, h.i1]} for h in held],
        "joint_names": joint_names,
        "effects": cfg_effects(final_cfg, named),
        "unbound_limits": unbound,
        "heldout_gap": headline,
        "gap_before": gap_before,
        "gap_after": gap_after,
        "gap_unit": "rad, held-out joint-position RMSE, all joints pooled (MuJoCo replay)",
        "gap_score": "whole_recording: each held-out part replayed from its first measured state",
        "windowed": windowed,
        "noise_floor": sigma,
        "gap_significant": bool(gap_significant),
        "fitting_simulator": engine.name,
        "validation": {
            "nominal_rmse": float(np.sqrt(res["val_nominal"])),
            "final_rmse": float(np.sqrt(res["val_final"])),
            "explained": float(res["explained"]),
            "explains_well": explains_well,
            "tried_effects": res["tried"],
            "library": sel.library,
            "alpha_forward": sel.alpha_forward,
            "not_offered": sel.not_offered,
            "segments_fit": len(sel.fit_s),
            "segments_val": len(sel.val_s),
            "segment_length": sel.seg_len,
            "train_long_rmse_nominal": float(np.sqrt(sel.long_nominal)),
            "train_long_rmse_final": float(np.sqrt(sel.cur_long)),
            "final_refit": res["final_refit"],
            "polish": res["polish"],
        },
        "operating_points": res["operating_points"],
        "candidates": candidates,
        "rounds": sel.rounds,
        "find": find,
        "heldout_regimes": held_regimes,
        "updated_models": {str(k): str(v) for k, v in written.items()},
        "notes": notes,
        "fallback": fallback,
        "actuator_net": net_eval,
        "options": vars(opts),
        "seconds": time.time() - t_start,
    }
    from helom.sim2real.report import write_report

    write_report(report, out_dir, held, meas, nominal_held, updated_held, opts.plots)
    log(summary(report))
    return report


def summary(report: dict) -> str:
    """The run's last log line: the headline gap first, the other score labelled."""
    w, hl = report["windowed"], report["heldout_gap"]
    win = (
        f"{w['gap_before']:.4g} -> {w['gap_after']:.4g} rad "
        f"({w['windows']} windows of {w['window']:g} s, p {w['p_value']:.2g})"
    )
    whole = f"{report['gap_before']:.4g} -> {report['gap_after']:.4g} rad"
    if hl["score"] == "windowed":
        gaps = f"held-out gap {win}; whole-recording replay {whole}"
    else:
        gaps = f"gap {whole}; windowed {win}"
    return f"{gaps}; effects {[e['name'] for e in report['effects']] or 'none'}; {report['seconds']:.1f} s"
