"""scripts/export_onnx.py: ONNX of a committed TorchScript export, equal to it, recorded in the sidecar."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from scripts import export_onnx

ROOT = Path(__file__).resolve().parents[2]


def test_planner_export_to_onnx_matches_and_is_recorded(tmp_path):
    onnx = pytest.importorskip("onnx")
    src = ROOT / "assets/checkpoints/planner/export"
    for name in ("policy.pt", "policy.json"):
        shutil.copy(src / name, tmp_path / name)
    assert export_onnx.main([str(tmp_path), "--batch", "4"]) == 0
    onnx.checker.check_model(onnx.load(str(tmp_path / "policy.onnx")))
    info = json.loads((tmp_path / "policy.json").read_text())["policy"]
    assert info["onnx"] == "policy.onnx" and info["onnx_check"]["batch"] == 4
    assert 0 <= info["onnx_check"]["max_abs_diff"] <= 1e-4
    # independently of the script's own check: other inputs (seed, batch, scale) through both files
    from onnx.reference import ReferenceEvaluator

    obs_shape, hist_shape = info["inputs"]["obs"][1:], info["inputs"]["history"][1:]
    g = torch.Generator().manual_seed(12345)
    obs, hist = 3 * torch.randn(5, *obs_shape, generator=g), 3 * torch.randn(5, *hist_shape, generator=g)
    (got,) = ReferenceEvaluator(str(tmp_path / "policy.onnx")).run(
        None, {"obs": obs.numpy(), "history": hist.numpy()}
    )
    with torch.no_grad():
        want = torch.jit.load(str(src / "policy.pt")).eval()(obs, hist).numpy()
    assert got.shape == want.shape == (5, 9)
    np.testing.assert_allclose(got, want, atol=1e-4, rtol=1e-4)


def test_missing_sidecar_is_named(tmp_path):
    shutil.copy(ROOT / "assets/checkpoints/planner/export/policy.pt", tmp_path / "policy.pt")
    with pytest.raises(SystemExit, match="policy.json: no sidecar"):
        export_onnx.main([str(tmp_path)])
