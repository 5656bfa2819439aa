"""Bad input to the scripts: a plain error naming the option, the file or the field, before any
work, and nothing written (no output folder made for a call that fails)."""

from __future__ import annotations

from importlib import import_module

import pytest

from helom import REPO_ROOT

PLANNER = REPO_ROOT / "assets/checkpoints/planner/export/policy.pt"
CONTROLLER = REPO_ROOT / "assets/checkpoints/ctrl_axes_p/export/policy.pt"


@pytest.mark.parametrize(
    ("seeds", "message"),
    [("abc", "'abc' is not a seed or a range A-B"), ("5-2", "the range '5-2' is empty"), ("1,x-3", "'x-3'")],
)
def test_sim2real_benchmark_bad_seeds(tmp_path, capsys, seeds, message):
    out = tmp_path / "bench"
    assert import_module("scripts.sim2real_benchmark").main(["--seeds", seeds, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err and not out.exists()


def test_sim2real_benchmark_seed_ranges():
    parse = import_module("scripts.sim2real_benchmark").parse_seeds
    assert parse("0-2,7") == [0, 1, 2, 7] and parse("4") == [4]


def test_sim2real_bam_without_recordings_writes_nothing(tmp_path, capsys):
    bam = import_module("scripts.sim2real_bam")
    out = tmp_path / "bam"
    assert bam.main([str(tmp_path / "none"), "--out", str(out)]) == 2
    assert "no converted BAM recordings" in capsys.readouterr().err and not out.exists()
    assert bam.main([str(tmp_path), "--out", str(out), "--splits", "xl330_kp999"]) == 2
    assert "--splits: unknown ['xl330_kp999']" in capsys.readouterr().err and not out.exists()


def test_update_sidecar_missing_file(tmp_path, capsys):
    assert import_module("scripts.update_sidecar").main([str(tmp_path / "policy.json")]) == 2
    assert "policy.json: cannot read sidecar" in capsys.readouterr().err


def test_record_standin_checks_its_input_before_building_the_env(tmp_path):
    rec = import_module("scripts.record_standin")
    out = tmp_path / "rec"
    with pytest.raises(SystemExit, match="--policy .*: no such file"):
        rec.main(["--policy", str(tmp_path / "policy.pt"), "--out", str(out)])
    with pytest.raises(SystemExit, match="this is a planner policy, where a controller policy is expected"):
        rec.main(["--policy", str(PLANNER), "--out", str(out)])
    with pytest.raises(SystemExit, match="--config .*unexpected keyword argument 'bogus'"):
        rec.main(["--policy", str(CONTROLLER), "--config", '{"bogus": 1}', "--out", str(out)])
    assert not out.exists()


def test_tracking_vs_time_without_snapshots_writes_nothing(tmp_path):
    out = tmp_path / "tvt"
    with pytest.raises(SystemExit, match="no it_<N>/ folders"):
        import_module("scripts.tracking_vs_time").main([str(tmp_path / "snapshots"), "--out", str(out)])
    assert not out.exists()
