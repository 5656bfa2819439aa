"""Stub trees for the device-script tests (test_device_scripts.py, test_device_planners.py,
test_bench_update.py): the script under test with what it sources, a stubbed env.sh and runs.sh."""

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def stub_device_tree(tmp_path, script):
    """A tree with `script` and stubs for env.sh and runs.sh (runs.sh records the runs it was given)."""
    dev = tmp_path / "scripts/device"
    dev.mkdir(parents=True)
    for name in {script, "eval_planner.sh", "seed_parent.sh"}:  # what planners.sh runs and sources
        (dev / name).write_text((ROOT / "scripts/device" / name).read_text())
    # a `python` that imports helom, as the real env.sh gives one (PYTHONPATH): the rows are named by it
    (dev / "env.sh").write_text(
        f"export PATH={Path(sys.executable).parent}:$PATH\nsave_warp_cache() {{ :; }}\n"
    )
    (dev / "runs.sh").write_text('printf "%s\\n" "$@" > "$OUT/runs_args"\n')
    out = tmp_path / "out"
    out.mkdir()
    return out


def committed_controller(tmp_path, name, foot_y_error, light=True):
    d = tmp_path / "assets/checkpoints" / name
    (d / "export").mkdir(parents=True)
    (d / "export/policy.pt").write_bytes(b"policy")
    rows = [{"mean_abs": 0.01, "paper_mean_abs": 0.035}, {"mean_abs": foot_y_error, "paper_mean_abs": 0.01}]
    per_axis = [{"mean_abs": 0.02, "paper_mean_abs": 0.035}]
    (d / "eval_peraxis_nominal.json").write_text(json.dumps({"rows": rows, "per_axis_rows": per_axis}))
    if light:
        (d / "model_light.pt").write_bytes(b"light")
        args = "--num-envs 4096 --env rewards.sigma_p=0.005 --env commands.stand_prob=0.1"
        (d / "ledger.jsonl").write_text(
            json.dumps({"args": "old"}) + "\n" + json.dumps({"args": args}) + "\n"
        )
