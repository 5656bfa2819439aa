"""scripts/device/pick_planner.sh on the CPU, with push_vs_time.py and eval_push.py stubbed: which
candidates it scores, that Table I runs on the pick under the run's label, and what it packs (the
two Python scripts themselves are tested in tests/eval)."""

import json
import os
import subprocess
import sys
import tarfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RUN = "planner_tilt_penalty_no_entropy_bonus"

PVT_STUB = """import json, os, shutil, sys
from pathlib import Path
src, out = Path(sys.argv[1]), Path(sys.argv[sys.argv.index('--out') + 1])
open(os.environ['OUT'] + '/pvt_args', 'w').write(repr(sys.argv[1:]))
its = sorted(int(d.name[3:]) for d in src.glob('it_*'))
(out / 'selected').parent.mkdir(parents=True, exist_ok=True)
shutil.copytree(src / f'it_{its[-2]}', out / 'selected')  # the stub picks the one before the last
json.dump({'candidates': its}, open(out / 'push_vs_time.json', 'w'))
"""
EVAL_STUB = "import os, sys\nopen(os.environ['OUT'] + '/eval_args', 'a').write(repr(sys.argv[1:]) + '\\n')\n"


def _tree(tmp_path, snapshots, committed=True):
    dev = tmp_path / "scripts/device"
    dev.mkdir(parents=True)
    (dev / "pick_planner.sh").write_text((ROOT / "scripts/device/pick_planner.sh").read_text())
    # a `python` that imports helom, as the real env.sh gives one (PYTHONPATH): the rows are named by it
    (dev / "env.sh").write_text(
        f"export PATH={Path(sys.executable).parent}:$PATH\nsave_warp_cache() {{ :; }}\n"
    )
    (tmp_path / "scripts/push_vs_time.py").write_text(PVT_STUB)
    (tmp_path / "scripts/eval_push.py").write_text(EVAL_STUB)
    for it in snapshots:
        d = tmp_path / "runs" / RUN / "snapshots" / f"it_{it}"
        d.mkdir(parents=True)
        (d / "policy.pt").write_bytes(f"snap {it}".encode())
        (d / "snapshot.json").write_text(json.dumps({"iteration": it, "env_steps": it, "wall_s": 1.0}))
    if committed:
        run = tmp_path / "assets/checkpoints" / RUN
        (run / "export").mkdir(parents=True)
        (run / "export/policy.pt").write_bytes(b"start")
        (run / "export/policy.json").write_text("{}")
        line = {"iteration_end": 3630, "env_steps_end": 1427374080}
        (run / "ledger.jsonl").write_text(
            json.dumps({"iteration_end": 3280}) + "\n" + json.dumps(line) + "\n"
        )
    out = tmp_path / "out"
    out.mkdir()
    env = {**os.environ, "OUT": str(out), "RUNS_ROOT": str(tmp_path / "runs"), "PICK_ROOT": str(tmp_path)}
    return out, env


def test_scores_the_start_every_stride_and_the_last_then_table_i_on_the_pick(tmp_path):
    out, env = _tree(tmp_path, (3680, 3730, 3780, 3830, 3880, 3910))
    env.update(RUN=RUN, PASSES="2")
    r = subprocess.run(
        ["bash", "scripts/device/pick_planner.sh"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    # the committed export at the ledger's last iteration, every 100 after it, and the last snapshot
    assert "candidates: it_3630 it_3730 it_3830 it_3910" in r.stdout, r.stdout
    start = tmp_path / "pick/candidates/it_3630"
    assert (start / "policy.pt").read_bytes() == b"start"
    assert json.loads((start / "snapshot.json").read_text())["env_steps"] == 1427374080
    assert (
        "'--disturb'" in (out / "pvt_args").read_text()
        and "'--device', 'cuda'" in (out / "pvt_args").read_text()
    )
    calls = (out / "eval_args").read_text().splitlines()
    assert len(calls) == 4  # two passes at seed 2024 (the first disturbed), then seeds 2025 and 2026
    assert all(f"'--policy', '{tmp_path}/pick/pvt/selected'" in c for c in calls)
    assert all("'--label', 'HeLoM + tilt penalty, no entropy bonus'" in c for c in calls)
    assert "'--disturb'" in calls[0] and not any("--disturb" in c for c in calls[1:])
    assert "'--seed', '2025'" in calls[2] and "'--seed', '2026'" in calls[3] and "--seed" not in calls[1]
    assert (tmp_path / "pick/pvt/selected/policy.pt").read_bytes() == b"snap 3830"
    with tarfile.open(out / "pick.tar.gz") as t:
        assert "pick/pvt/selected/policy.pt" in t.getnames()


def test_without_snapshots_it_stops_and_without_a_committed_run_starts_at_the_first(tmp_path):
    out, env = _tree(tmp_path, (), committed=False)
    env.update(RUN=RUN)
    cmd = ["bash", "scripts/device/pick_planner.sh"]
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "has no snapshots: train" in r.stdout and not (out / "pvt_args").exists()
    for it in (50, 100, 150):
        d = tmp_path / "runs" / RUN / "snapshots" / f"it_{it}"
        d.mkdir(parents=True)
        (d / "policy.pt").write_bytes(b"s")
        (d / "snapshot.json").write_text("{}")
    env.update(STRIDE="100", SEEDS="", PASSES="1")
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "candidates: it_50 it_150 " in r.stdout, r.stdout + r.stderr
    assert len((out / "eval_args").read_text().splitlines()) == 1


def test_run_label_names_helom_the_variants_and_else_the_folder():
    from helom.eval.push import TABLE_I, VARIANTS, run_label

    assert run_label("planner") == TABLE_I["helom"][0] == "HeLoM"
    assert all(run_label(f"planner_{k}") == v for k, v in VARIANTS.items())
    assert run_label("planner_no_smoothness") == TABLE_I["no_smoothness"][0] == "HeLoM w/o smoothness loss"
    assert run_label("planner_elsewhere") == "planner_elsewhere"  # not a Table I row: the folder name


def test_an_ablation_evaluated_on_its_own_is_held_to_its_own_paper_row():
    from helom.eval.push import TABLE_I, paper_numbers

    assert paper_numbers("HeLoM w/o curriculum") == (49.3, 21.4)
    assert paper_numbers("HeLoM + tilt penalty") == TABLE_I["helom"][1:] == (95.6, 12.5)
