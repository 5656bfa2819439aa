"""ONNX of an exported policy (policy.pt + policy.json sidecar), checked against the TorchScript.

    python scripts/export_onnx.py assets/checkpoints/controller

writes policy.onnx beside policy.pt (inputs "obs" (B, obs_dim), "history" (B, H, obs_dim); output
"actions"), runs both on the same random inputs (onnx's reference evaluator: no onnxruntime needed) and
records the ONNX file and the largest difference in the sidecar (`policy.onnx`, `policy.onnx_check`). Training
exports ONNX itself when the `onnx` package is there (a default dependency: `pip install -e .`); this
is for policies exported where it was not.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from helom.rl.export import export_onnx  # noqa: E402


def _paths(target: Path) -> tuple[Path, Path]:
    pt = target / "policy.pt" if target.is_dir() else target
    side = pt.with_suffix(".json")
    for p, what in ((pt, "TorchScript policy"), (side, "sidecar")):
        if not p.is_file():
            raise SystemExit(
                f"export_onnx: {p}: no {what} there (expected an export folder or its policy.pt)"
            )
    return pt, side


def _shapes(side: Path) -> tuple[list, list]:
    try:
        inputs = json.loads(side.read_text())["policy"]["inputs"]
        return list(inputs["obs"][1:]), list(inputs["history"][1:])
    except (json.JSONDecodeError, KeyError, TypeError) as e:
        raise SystemExit(
            f"export_onnx: {side}: expected policy.inputs.obs and .history shapes ({e!r})"
        ) from e


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("policy", type=Path, help="export folder or its policy.pt")
    p.add_argument("--batch", type=int, default=8, help="random inputs of the parity check")
    p.add_argument("--atol", type=float, default=1e-4, help="largest allowed |onnx - torchscript|")
    a = p.parse_args(argv)
    pt, side = _paths(a.policy)
    obs_shape, hist_shape = _shapes(side)
    try:
        from onnx.reference import ReferenceEvaluator
    except ImportError as e:
        raise SystemExit("export_onnx: needs the `onnx` package (pip install onnx)") from e
    module = torch.jit.load(str(pt), map_location="cpu")
    g = torch.Generator().manual_seed(0)
    history = torch.randn(a.batch, *hist_shape, generator=g)
    obs = torch.randn(a.batch, *obs_shape, generator=g)
    out = export_onnx(module, pt.with_suffix(".onnx"), example=(obs, history))
    if out is None:
        return 1
    (got,) = ReferenceEvaluator(str(out)).run(None, {"obs": obs.numpy(), "history": history.numpy()})
    with torch.no_grad():
        want = module(obs, history)
    err = float((torch.from_numpy(got) - want).abs().max())
    if not err <= a.atol:
        out.unlink()
        raise SystemExit(
            f"export_onnx: ONNX differs from the TorchScript by {err:.3g} (> --atol {a.atol}); removed {out}"
        )
    info = json.loads(side.read_text())
    info["policy"]["onnx"] = out.name  # where the training export puts it
    info["policy"]["onnx_check"] = {"batch": a.batch, "max_abs_diff": err, "evaluator": "onnx.reference"}
    tmp = side.with_name(side.name + ".tmp")
    tmp.write_text(json.dumps(info, indent=2) + "\n")
    tmp.replace(side)
    size = out.stat().st_size / 1e6
    print(f"{out} ({size:.2f} MB): max |onnx - torchscript| = {err:.2e} on {a.batch} random inputs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
