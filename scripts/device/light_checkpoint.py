"""Write a light copy of a training checkpoint: networks, optimizers (Adam moments in bfloat16),
normalizers, iteration, RNG, the per-iteration metrics (packed into tensors, helom.rl.checkpoint_io).

    python scripts/device/light_checkpoint.py RUN/model_500.pt OUT/model_light.pt [--full]
The full checkpoint also carries every world's simulator state, observations and history (tens of MB
at 4096 worlds, over the 16 MB a file may bring back from the GPU machine); `scripts/train.py --resume`
accepts the light one and continues training, though not bit-exactly (the envs restart).
The copy holds only tensors, numbers, strings and containers (`torch.load(..., weights_only=True)`
reads it with no allow-list): a numpy RNG state from a checkpoint written before helom.rl.checkpoint_io
is rewritten as tensors. `--full` keeps the simulator state: a plain conversion of such a checkpoint.
"""

import argparse
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from helom.rl.checkpoint_io import CheckpointError, load_checkpoint, pack_metrics  # noqa: E402
from helom.rl.runner import CHECKPOINT_FORMAT  # noqa: E402


def _moments_bf16(alg: dict) -> None:
    """Adam's moment estimates in bfloat16: they are two thirds of a light copy's bytes, and the copy
    travels in every device call's 64 MiB. torch.optim's load_state_dict casts them back to the
    parameters' float32 on resume; bfloat16 keeps float32's exponent range (exp_avg_sq reaches 1e-12)
    with 3 significant digits, a relative error of at most 0.4 % in the step Adam takes right after."""
    for key, opt in alg.items():
        if not key.endswith("optimizer") or not isinstance(opt, dict):
            continue
        for state in opt.get("state", {}).values():
            for name in ("exp_avg", "exp_avg_sq"):
                v = state.get(name)
                if isinstance(v, torch.Tensor) and v.dtype == torch.float32:
                    state[name] = v.to(torch.bfloat16)


def light_copy(src: Path, dst: Path, full: bool = False) -> Path:
    ckpt = load_checkpoint(src, f"a {CHECKPOINT_FORMAT} training checkpoint")
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{src}: not a {CHECKPOINT_FORMAT} checkpoint (no matching 'format' key)")
    if not full:
        ckpt["env"], ckpt["obs_history"], ckpt["obs"] = None, None, {}
        _moments_bf16(ckpt.get("alg", {}))
    # every iteration's metrics, packed (a list of dicts grows 1.1 kB an iteration; the runner unpacks)
    ckpt["metrics"] = pack_metrics(ckpt.get("metrics", []))
    rng = ckpt.get("rng", {})
    if isinstance(rng.get("numpy"), tuple):  # legacy np.random.get_state(): (name, uint32 keys, pos, ...)
        name, keys, pos, has_gauss, cached = rng["numpy"]
        rng["numpy"] = {
            "bit_generator": str(name),
            "keys": torch.as_tensor(keys.astype("int64")),
            "pos": int(pos),
            "has_gauss": int(has_gauss),
            "cached_gaussian": float(cached),
        }
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_name(dst.name + ".tmp")
    torch.save(ckpt, tmp)
    tmp.replace(dst)
    return dst


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("src", type=Path)
    ap.add_argument("dst", type=Path)
    ap.add_argument("--full", action="store_true", help="keep the simulator state (convert only)")
    a = ap.parse_args(argv)
    try:
        light_copy(a.src, a.dst, a.full)
    except CheckpointError as e:
        print(f"light_checkpoint: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
