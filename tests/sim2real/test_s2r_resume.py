"""The resume step of the selection (selection.py, step 2): after the held-out operating-point test
drops an effect, forward selection goes on from what stays, with the dropped effect out of the
library, and whatever it adds faces the same test.

The selection's two steps are scripted here (the fits behind them are tested in test_s2r_workflow.py
and test_s2r_pairs.py): this checks the control flow that joins them, on the path the BAM XL330 kp200
bench took (a torque limit passed the screen beside Coulomb friction, was dropped on unseen gains, and
the gain scale that had also passed that round was never tried again)."""

from types import SimpleNamespace

import numpy as np

from helom.sim2real.fit import FitResult
from helom.sim2real.selection import Selector


class Scripted(Selector):
    """A Selector whose forward selection and held-out-point test follow a script."""

    def __init__(self, forwards, keeps, resume=True, final_refit=False):
        # no polish of the scripted fits (Selector.polish has its own tests: test_s2r_polish.py)
        self.opts = SimpleNamespace(resume=resume, explain_min=0.5, final_refit=final_refit, polish_rounds=0)
        self.eps2 = 0.01  # the noise floor's square: the score of a perfect model
        self.log = lambda *a: None
        self.forwards, self.keeps = list(forwards), dict(keeps)
        self.calls = []
        self.engine = SimpleNamespace(refine=lambda pv, cfgs: (np.zeros(1), None))
        self.pv = None
        self.kept_fit = None

    def gm(self, sse):
        return np.array([0.1])  # validation MSE of any named set (nominal: 1.0)

    def forward(self, start=None, banned=()):
        self.calls.append((None if start is None else tuple(start.effects), tuple(banned)))
        named = self.forwards.pop(0)
        return named, {"j0": {e: {} for e in named}}, 1.0, 0.1

    def heldout_points(self, current, cfg):
        kept = self.keeps.get(tuple(current), tuple(current))
        self.kept_fit = FitResult(kept, {"j0": {e: {} for e in kept}}, 0.0, len(kept), [])
        tests = [{"set": list(current), "effects": []}]
        return (
            kept,
            self.kept_fit.config if kept != tuple(current) else cfg,
            {"tests": tests, "kept": list(kept)},
        )


def test_resumes_without_the_dropped_effect_and_retests_what_it_adds():
    sel = Scripted(
        forwards=[("coulomb_friction", "torque_limit"), ("coulomb_friction", "gain_scale")],
        keeps={("coulomb_friction", "torque_limit"): ("coulomb_friction",)},
    )
    res = sel.run()
    assert sel.calls == [(None, ()), (("coulomb_friction",), ("torque_limit",))]
    assert res["named"] == ["coulomb_friction", "gain_scale"]
    assert res["tried"] == ["coulomb_friction", "torque_limit", "gain_scale"]
    ops = res["operating_points"]
    assert [t["set"] for t in ops["tests"]] == [
        ["coulomb_friction", "torque_limit"],
        ["coulomb_friction", "gain_scale"],
    ]
    assert ops["kept"] == ["coulomb_friction", "gain_scale"]
    assert ops["resumed"] == [
        {
            "from": ["coulomb_friction"],
            "without": ["torque_limit"],
            "named": ["coulomb_friction", "gain_scale"],
        }
    ]


def test_banned_effects_accumulate_until_nothing_is_dropped():
    sel = Scripted(
        forwards=[("delay",), ("backlash",), ()],
        keeps={("delay",): (), ("backlash",): ()},
    )
    res = sel.run()
    # from nothing each time, each pass without every effect dropped so far
    assert sel.calls == [(None, ()), ((), ("delay",)), ((), ("delay", "backlash"))]
    assert res["named"] == [] and res["config"] == {}
    assert [r["named"] for r in res["operating_points"]["resumed"]] == [["backlash"], []]


def test_without_resume_the_kept_set_stands():
    sel = Scripted(
        forwards=[("coulomb_friction", "torque_limit")],
        keeps={("coulomb_friction", "torque_limit"): ("coulomb_friction",)},
        resume=False,
    )
    res = sel.run()
    assert sel.calls == [(None, ())]
    assert res["named"] == ["coulomb_friction"] and res["operating_points"]["resumed"] == []


def test_the_explained_share_is_of_the_error_above_the_noise_floor():
    """A perfect model (validation score eps2) explains all of a gap at twice the floor: measured of
    the whole score it was 50 %, at the threshold, however good the model."""
    sel = Scripted(forwards=[("delay",)], keeps={})
    sel.eps2 = 0.05  # nominal score 1.0 (forward), named set 0.1 (gm)
    res = sel.run()
    assert abs(res["explained"] - (1 - (0.1 - 0.05) / (1.0 - 0.05))) < 1e-12 and res["named"] == ["delay"]
    sel = Scripted(forwards=[("delay",)], keeps={})
    sel.eps2, sel.gm = 0.5, lambda sse: np.array([0.5])  # nominal 2 eps2, the named set at the floor
    res = sel.run()
    assert res["explained"] == 1.0 and res["explains_well"] and res["named"] == ["delay"]
    sel = Scripted(forwards=[("delay",)], keeps={})
    sel.eps2, sel.gm = 0.5, lambda sse: np.array([0.8])  # 40 % of the excess: not named
    res = sel.run()
    assert abs(res["explained"] - 0.4) < 1e-12 and res["named"] == [] and not res["explains_well"]


class Refitting(Scripted):
    """A Scripted selection whose final refit (Options.final_refit) fits `refit_value` with
    whole-recording training MSE `long_after` (the selected fit's: 1.0)."""

    def __init__(self, refit_value, long_after):
        super().__init__(forwards=[("delay",)], keeps={}, final_refit=True)
        self.opts.burn_in, self.opts.iters, self.opts.lr = 0.05, 80, 0.2
        self.fit_s, self.val_whole, self.scales, self.long_tol = ["f0", "f1"], ["v0"], None, 0.0
        self.fit_calls = []

        def fit(problem, starts, scales, **kw):
            self.fit_calls.append((problem, starts, kw))
            cfg = {"j0": {"delay": {"tau": refit_value}}}
            return [FitResult(("delay",), cfg, 0.0, 1, [])]

        self.engine.problem = lambda segs, burn_in: SimpleNamespace(segs=list(segs), eps2=None)
        self.engine.fit = fit
        self.long_mse = lambda cfg: long_after if cfg["j0"]["delay"] else 1.0


def test_the_final_refit_fits_every_training_segment_and_is_kept_only_if_no_worse():
    sel = Refitting(refit_value=0.02, long_after=0.5)
    res = sel.run()
    ((problem, starts, kw),) = sel.fit_calls
    # one warm-started fit of the named set on the fit and the whole validation segments
    assert problem.segs == ["f0", "f1", "v0"] and problem.eps2 == sel.eps2
    assert starts == [(("delay",), {"j0": {"delay": {}}})] and kw["fresh"] is False
    assert res["named"] == ["delay"] and res["config"] == {"j0": {"delay": {"tau": 0.02}}}
    assert res["final_refit"] == {"kept": True, "long_before": 1.0, "long_after": 0.5}
    assert sel.cur_long == 0.5
    # a refit that replays the training recordings worse is not kept
    sel = Refitting(refit_value=0.02, long_after=2.0)
    res = sel.run()
    assert res["config"] == {"j0": {"delay": {}}} and res["final_refit"]["kept"] is False
    # off (the default): no refit
    sel = Scripted(forwards=[("delay",)], keeps={})
    sel.engine.fit = None
    assert sel.run()["final_refit"] is None
