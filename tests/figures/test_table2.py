"""Table II (helom/figures/table2.py) on the measured-robot stand-in, quick sizes cut down, Warp CPU.

The hybrid checkpoint points at a missing file ("not available" cells); the AcNet-only one at a copy of
the committed PD controller, so that column is measured too and must equal the PD-only stand-in column
(same policy, same seed, same commands): a check that every stand-in column runs the same evaluation.
One world per command draw (a single batched pass per column), one plain-MuJoCo episode per draw.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import pytest
import torch

from helom.eval.rows import PAPER_ROWS, PER_AXIS_ROWS
from helom.figures import table2
from helom.figures.checkpoints import CONTROLLER
from helom.figures.common import Context, sizes_for

pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")
TINY = {
    "tracking_envs": 17,
    "tracking_seconds": 0.6,
    "tracking_hold": 0.3,
    "tracking_settle": 0.1,
    "tracking_mujoco_episodes": 1,
}
MEASURED = ("pd_only_mujoco", "pd_only_sim", "pd_only_standin", "acnet_only_standin")


@pytest.fixture(scope="module", autouse=True)
def _threads():
    import warp as wp

    wp.config.quiet = True
    torch.set_num_threads(1)


def _context(out: Path, hybrid: Path, acnet_all: Path, **sizes) -> Context:
    return Context(
        out=out,
        device="cpu",
        quick=True,
        seed=2024,
        sizes=dataclasses.replace(sizes_for(True, "cpu"), **{**TINY, **sizes}),
        controller=CONTROLLER,
        checkpoints=out / "no_checkpoints",
        planner=None,
        bam_log=None,
        argv=["--quick", "--only", "table2"],
        progress=False,
        controller_hybrid=hybrid,
        controller_acnet_all=acnet_all,
    )


def _table(md: str) -> list[list[str]]:
    """The body rows of the Markdown table, as cells."""
    lines = [line for line in md.splitlines() if line.startswith("| ")][1:]
    return [[c.strip() for c in line.strip("|").split("|")] for line in lines]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("table2")
    acnet = tmp / "controller_acnet_all" / "policy.pt"
    acnet.parent.mkdir()
    shutil.copy(CONTROLLER, acnet)
    shutil.copy(CONTROLLER.with_suffix(".json"), acnet.with_suffix(".json"))
    hybrid = tmp / "controller_hybrid" / "policy.pt"  # not there
    out = tmp / "out"
    res = table2.make(_context(out, hybrid, acnet))
    return out, res, hybrid, acnet


def test_standin_columns_measured_and_missing_not_available(run):
    out, res, hybrid, acnet = run
    assert res["files"] == ["table2.md", "table2.tex", "table2.json"]
    side = json.loads((out / "table2.json").read_text())
    rows, per_axis = side["rows"], side["per_axis_rows"]
    assert [r["key"] for r in rows] == [r.key for r in PAPER_ROWS]
    assert [r["key"] for r in per_axis] == [r.key for r in PER_AXIS_ROWS]
    for r in rows + per_axis:
        reason = r["helom_standin"]
        assert isinstance(reason, str) and reason.startswith(f"not available: no checkpoint at {hybrid}")
        assert "VARIANTS=controller_hybrid bash scripts/device/controllers.sh" in reason
        for col in MEASURED:
            m = r[col]
            assert isinstance(m, dict), (col, m)
            assert m["samples"] > 0 and all(math.isfinite(m[k]) for k in ("mean_abs", "min", "max"))
            assert m["falls"] == 0, (col, r["key"])
        # the stand-in is attached: its numbers differ from the nominal simulator's
        assert r["pd_only_standin"]["mean_abs"] != r["pd_only_sim"]["mean_abs"], r["key"]
        # plain MuJoCo is another simulator (and starts from the keyframe): other numbers again
        assert r["pd_only_mujoco"]["mean_abs"] != r["pd_only_sim"]["mean_abs"], r["key"]
        # same policy, same seed and commands on the stand-in: the same numbers
        assert r["acnet_only_standin"] == r["pd_only_standin"], r["key"]
    # per-axis rows: the paper's pooled value in parentheses (its per-axis target)
    pa = {r["key"]: r for r in per_axis}
    assert pa["vy_0.4_neg"]["paper"] == {"helom": "(0.044)", "pd_only": "(0.067)", "acnet_only": "-"}
    assert pa["wz_0.5_pos"]["paper"] == {"helom": "(0.105)", "pd_only": "(0.146)", "acnet_only": "(0.204)"}
    assert pa["vx_0.2"]["axis"] == "vx" and pa["vx_0.2"]["sign"] == "both"
    # the paper's yaw rows are the per-axis yaw both-signs rows
    assert rows[2]["pd_only_sim"] == pa["wz_0.5"]["pd_only_sim"]

    assert side["standin"]["torque_speed"] is False and side["domain_randomization"] is False
    assert side["mujoco_episodes_per_draw"] == 1 and side["falls"]["pd_only_mujoco"] == 0
    assert set(side["checkpoints"]) == {"controller", "controller_acnet_all"}
    ck = side["checkpoints"]
    assert ck["controller"]["sha256"] and ck["controller"]["sha256"] == ck["controller_acnet_all"]["sha256"]
    ctl = side["controllers"]
    assert ctl["helom"]["found"] is False and ctl["pd_only"]["found"] and ctl["acnet_only"]["found"]
    assert side["evaluated_on"]["pd_only_sim"].startswith("nominal simulator")
    assert side["evaluated_on"]["pd_only_mujoco"].startswith("plain MuJoCo through helom.deploy")
    assert side["evaluated_on"]["pd_only_standin"] == "measured-robot stand-in"

    md = (out / "table2.md").read_text()
    body = _table(md)
    assert len(body) == 7 + 18
    for cells, r in zip(body, rows + per_axis, strict=True):
        assert len(cells) == 10
        assert cells[:2] == [r["metric"], r["range"]]
        assert cells[2] == "not available: no checkpoint"
        for i, col in ((4, "pd_only_mujoco"), (5, "pd_only_sim"), (6, "pd_only_standin")):
            m = r[col]
            assert cells[i] == f"{m['mean_abs']:.3f} [{m['min']:.3f}, {m['max']:.3f}]", col
        assert cells[8] == cells[6]
        assert (cells[3], cells[7], cells[9]) == tuple(r["paper"].values())
    assert "StandInConfig(torque_speed=False)" in md and "falls within 0.5 s" in md
    assert "NOMINAL simulator" in md and "quick run: 17 envs split among the 17 command draws (1 pass" in md
    assert "HeLoM (hybrid): not available: no checkpoint at" in md and "plain MuJoCo" in md
    tex = (out / "table2.tex").read_text()
    assert "not available: no checkpoint" in tex and "\\label{tab:tracking_comparison}" in tex


def test_torque_speed_curve_counts_falls(tmp_path, monkeypatch):
    """With the torque-speed curve on the PD controller falls (docs/STANDIN.md): the fall count sees it;
    the nominal simulator has none. Both other controllers missing: only the PD columns run, and no
    plain-MuJoCo episodes asked for: that column is "not measured"."""
    monkeypatch.setattr(table2, "STANDIN", {"torque_speed": True})
    missing = tmp_path / "none" / "policy.pt"
    table2.make(_context(tmp_path, missing, missing, tracking_mujoco_episodes=0))
    side = json.loads((tmp_path / "table2.json").read_text())
    assert side["standin"]["torque_speed"] is True
    rows = side["rows"] + side["per_axis_rows"]
    assert all(r["acnet_only_standin"].startswith("not available:") for r in rows)
    assert all(r["pd_only_mujoco"].startswith("not measured") for r in rows)
    assert sum(r["pd_only_standin"]["falls"] for r in side["rows"]) > 0
    assert side["falls"]["pd_only_standin"] > 0 and side["falls"]["pd_only_sim"] == 0
    assert sum(r["pd_only_sim"]["falls"] for r in rows) == 0
    md = (tmp_path / "table2.md").read_text()
    assert "the torque-speed curve on" in md and "| not measured |" in md
