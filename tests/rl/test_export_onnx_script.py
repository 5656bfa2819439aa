"""scripts/export_onnx.py: ONNX of a committed TorchScript export, equal to it, recorded in the sidecar."""

import json
import shutil
from pathlib import Path

import pytest

from scripts import export_onnx

ROOT = Path(__file__).resolve().parents[2]


def test_planner_export_to_onnx_matches_and_is_recorded(tmp_path):
    onnx = pytest.importorskip("onnx")
    src = ROOT / "assets/checkpoints/planner"
    for name in ("policy.pt", "policy.json"):
        shutil.copy(src / name, tmp_path / name)
    assert export_onnx.main([str(tmp_path), "--batch", "4"]) == 0
    onnx.checker.check_model(onnx.load(str(tmp_path / "policy.onnx")))
    info = json.loads((tmp_path / "policy.json").read_text())["policy"]
    assert info["onnx"] == "policy.onnx" and info["onnx_check"]["batch"] == 4
    assert 0 <= info["onnx_check"]["max_abs_diff"] <= 1e-4


def test_missing_sidecar_is_named(tmp_path):
    shutil.copy(ROOT / "assets/checkpoints/planner/policy.pt", tmp_path / "policy.pt")
    with pytest.raises(SystemExit, match="policy.json: no sidecar"):
        export_onnx.main([str(tmp_path)])
