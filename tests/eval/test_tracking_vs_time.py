"""scripts/tracking_vs_time.py on two snapshot folders (copies of the committed controller), tiny sizes."""

from __future__ import annotations

import json
import shutil
from importlib import import_module

import pytest

from helom import REPO_ROOT
from helom.eval.rows import PAPER_ROWS, PER_AXIS_ROWS

POLICY = REPO_ROOT / "assets/checkpoints/controller/policy.pt"
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")


def test_rows_per_axis_over_snapshots_and_resume(tmp_path):
    import torch
    import warp as wp

    wp.config.quiet = True
    torch.set_num_threads(1)
    root = tmp_path / "snapshots"
    for it, wall in ((10, 60.0), (20, 120.0)):
        d = root / f"it_{it}"
        d.mkdir(parents=True)
        shutil.copy(POLICY, d / "policy.pt")
        shutil.copy(POLICY.with_suffix(".json"), d / "policy.json")
        (d / "snapshot.json").write_text(
            json.dumps({"iteration": it, "env_steps": it * 1000, "wall_s": wall})
        )
    out = tmp_path / "out"
    tvt = import_module("scripts.tracking_vs_time")
    args = [str(root), "--out", str(out), "--num-envs", "17", "--seconds", "0.2", "--hold", "0.1"]
    args += ["--settle", "0.02", "--no-domain-rand", "--backend", "both", "--episodes", "1"]
    summary = tvt.main(args)
    assert (out / "tracking_vs_time.png").stat().st_size > 10_000
    assert json.loads((out / "tracking_vs_time.json").read_text()) == summary
    pts = summary["points"]
    assert [p["iteration"] for p in pts] == [10, 20]
    keys = [r.key for r in PAPER_ROWS + PER_AXIS_ROWS]
    for p in pts:
        for backend in ("sim", "mujoco"):
            rows = p[f"{backend}_rows"]
            assert [r["key"] for r in rows] == keys
            assert {r["axis"] for r in rows if r["group"] == "per_axis"} == {"vx", "vy", "wz"}
        every = [r["meets_paper"] for b in ("sim", "mujoco") for r in p[f"{b}_rows"]]
        assert p["meets_all"] == (all(every) and p["sim_falls"] == 0 and p["mujoco_falls"] == 0)
    # the same policy, settings and seed: the same numbers at both snapshots
    assert pts[0]["sim_rows"] == pts[1]["sim_rows"] and pts[0]["mujoco_rows"] == pts[1]["mujoco_rows"]
    first = next((p for p in pts if p["meets_all"]), None)
    assert summary["first_meeting_all"] == (None if first is None else {k: first[k] for k in
                                            ("iteration", "env_steps", "wall_s")})  # fmt: skip

    # resumable: a rerun with the same settings reuses the files; other settings evaluate again
    before = {f.name: f.stat().st_mtime_ns for f in out.glob("eval_it_*.json")}
    tvt.main(args)
    assert {f.name: f.stat().st_mtime_ns for f in out.glob("eval_it_*.json")} == before
    tvt.main([*args[:-4], "--backend", "sim"])
    assert all(f.stat().st_mtime_ns != before[f.name] for f in out.glob("eval_it_*.json"))
    assert "mujoco" not in json.loads((out / "eval_it_10.json").read_text())
