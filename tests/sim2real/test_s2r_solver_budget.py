"""The constraint solver's budget and replays from a logged state.

With Daisy's walking options (10 Newton iterations) the solver stops early when feet touch down or
joints stick in friction, so a step depends on the solver's warm start, which no log holds: a replay
started from a logged state then misses even a perfect model's own noise-free motion. The benchmark's
Daisy plants therefore use MuJoCo's default budget (plants._daisy_spec), and the workflow notes a
recorded model whose replays hit the limit (show.solver_note)."""

import dataclasses

import mujoco

import helom.sim2real.benchmark as B
from helom.sim2real import show
from helom.sim2real.recording import load_recording
from helom.sim2real.replay import replay_signals

SEED = 101  # a tuning seed (whole robot, Coulomb friction): benchmark.HELDOUT_SEEDS are never used here
# measured (MuJoCo 4.0.1, seed 101, full length): the truth's 0.5 s windows replayed from its
# noise-free states miss them by 3e-8 rad with the default budget, 5.8e-3 rad with 10 iterations
TRUTH_MAX = 1e-5


def test_benchmark_truth_replays_its_own_noise_free_whole_robot_log(tmp_path, monkeypatch):
    sims = []
    simulate = B.simulate

    def keep(*a, **k):
        sims.append(simulate(*a, **k))
        return sims[-1]

    monkeypatch.setattr(B, "simulate", keep)
    case = B.draw_case(SEED, tmp_path / "data", duration=1.5)
    assert case.family == "whole_robot"
    n = 6 * len(case.names)  # the visibility check's runs follow the six recordings' own
    clean = sims[-(n + 6) : -n]
    res, capped = [], []
    for i, p in enumerate(case.test):
        rec = load_recording(p)
        s = clean[4 + i]
        rec = dataclasses.replace(rec, q=s["q"], qd=s["qd"])
        m = mujoco.MjModel.from_xml_path(str(tmp_path / "data_truth" / f"truth_g{rec.meta['gain']:g}.xml"))
        for w in show.windows(show.HeldOut(rec, 0, len(rec.t)), 0.5):
            r = replay_signals(m, rec, w.i0, w.i1)
            res.append(r["q"] - s["q"][w.i0 : w.i1])
            capped.append(r)
    err = show.pooled_rmse(res)
    print(f"truth windows from noise-free states: {err:.3g} rad")
    assert err < TRUTH_MAX
    assert show.solver_note(capped) is None


def test_solver_note_names_a_model_whose_solver_stops_at_its_limit(tmp_path):
    case = B.draw_case(SEED, tmp_path / "data", duration=1.5)
    rec = load_recording(case.test[1])
    m = mujoco.MjModel.from_xml_path(str(tmp_path / "data_truth" / f"truth_g{rec.meta['gain']:g}.xml"))
    r = replay_signals(m, rec, 10, len(rec.t))
    assert r["solver_capped"] == 0.0 and show.solver_note([r]) is None
    # Daisy's walking options: the truth's friction makes the solver stop early (measured 20 %)
    m.opt.iterations, m.opt.ls_iterations = 10, 20
    r = replay_signals(m, rec, 10, len(rec.t))
    note = show.solver_note([r])
    assert r["solver_capped"] > show.SOLVER_CAPPED_MAX
    assert note is not None and "iteration limit" in note
