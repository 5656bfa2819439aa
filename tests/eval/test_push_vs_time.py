"""scripts/push_vs_time.py on snapshot folders (copies of committed planners), tiny sizes on the CPU."""

from __future__ import annotations

import json
import shutil
from importlib import import_module

import pytest

from helom import REPO_ROOT

pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")
PLANNER = REPO_ROOT / "assets/checkpoints/planner_tilt_penalty/export"


def _snapshots(root, its):
    for it in its:
        d = root / f"it_{it}"
        d.mkdir(parents=True)
        for f in ("policy.pt", "policy.json"):
            shutil.copy(PLANNER / f, d / f)
        (d / "snapshot.json").write_text(
            json.dumps({"iteration": it, "env_steps": it * 10, "wall_s": it / 10})
        )


def test_picks_the_best_validation_score_and_resumes(tmp_path, monkeypatch):
    import warp as wp

    wp.config.quiet = True
    pvt = import_module("scripts.push_vs_time")
    root, out = tmp_path / "snapshots", tmp_path / "out"
    _snapshots(root, (50, 100, 150))
    args = [str(root), "--out", str(out), "--episodes", "2", "--episode-seconds", "0.1", "--disturb"]
    summary = pvt.main(args)
    pts = summary["points"]
    assert [p["iteration"] for p in pts] == [50, 100, 150]
    assert summary["settings"]["seed"] == 7 and summary["settings"]["disturb"]
    for p in pts:  # the same policy and episodes: the same numbers, and the score is their mean
        assert p["plain"]["outcomes"] == pts[0]["plain"]["outcomes"]
        assert p["score"] == pytest.approx((p["plain"]["success_rate"] + p["disturbed"]["success_rate"]) / 2)
    assert summary["selected"]["iteration"] == 150  # ties go to the later snapshot
    assert (out / "selected" / "policy.pt").is_file() and (out / "push_vs_time.png").stat().st_size > 5000

    # a rerun reuses every eval file; a different score picks its best (not the latest)
    stored = json.loads((out / "eval_it_100.json").read_text())
    stored["plain"]["success_rate"] = 100.0
    (out / "eval_it_100.json").write_text(json.dumps(stored))
    calls = []

    def stub(policy, a):
        calls.append(policy)
        zero = {"success_rate": 0.0, "avg_time_s": None, "outcomes": {}}
        return {"settings": pvt.settings(a), "plain": zero, "disturbed": zero}

    monkeypatch.setattr(pvt, "evaluate_snapshot", stub)
    again = pvt.main(args)
    assert calls == [] and again["selected"]["iteration"] == 100
    assert json.loads((out / "selected" / "snapshot.json").read_text())["iteration"] == 100
    only = pvt.main([*args, "--every", "100"])  # a subset: reused too
    assert calls == [] and [p["iteration"] for p in only["points"]] == [100]
    # other settings are evaluated again
    other = pvt.main([*args[:-2], "0.2", "--disturb"])
    assert calls == [root / f"it_{it}" / "policy.pt" for it in (50, 100, 150)]
    assert other["selected"]["iteration"] == 150 and other["settings"]["episode_seconds"] == 0.2


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--seed", "2024"], "one of the seeds Table I reports"),
        (["--every", "7"], "no snapshot at a multiple"),
        (["--episodes", "0"], "--episodes and --every must be >= 1"),
    ],
)
def test_refuses_reported_seeds_and_empty_selections(tmp_path, extra, match):
    pvt = import_module("scripts.push_vs_time")
    _snapshots(tmp_path / "s", (50,))
    with pytest.raises(SystemExit, match=match):
        pvt.main([str(tmp_path / "s"), "--out", str(tmp_path / "o"), *extra])
    assert not (tmp_path / "o").exists()


def test_leaves_autograd_as_it_found_it(tmp_path):
    # it ran with torch.set_grad_enabled(False) once, and every later test in the process that trains failed
    import torch

    pvt = import_module("scripts.push_vs_time")
    _snapshots(tmp_path / "s", (50,))
    pvt.main(
        [str(tmp_path / "s"), "--out", str(tmp_path / "o"), "--episodes", "1", "--episode-seconds", "0.05"]
    )
    assert torch.is_grad_enabled()
