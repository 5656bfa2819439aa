"""Reading checkpoints without running code: `torch.load(..., weights_only=True)` and clear errors.

A training checkpoint (helom.rl.runner, format helom.rl.checkpoint/1) holds only tensors, numbers,
strings, None and dicts / lists / tuples of them, which PyTorch's restricted unpickler accepts, so a
checkpoint someone shares cannot execute code when it is loaded. The one field that used to hold
something else is the numpy RNG state: `np.random.get_state()` is a tuple with a numpy array, and
checkpoints written before this module existed (including the light checkpoints
`model_light.pt` of scripts/device/light_checkpoint.py) store it that way. Those still load with
weights_only=True: the numpy array classes are allowed for that file only (they rebuild plain arrays
and call nothing else), and only after the strict load has failed on exactly those classes.
New checkpoints store the numpy state as tensors (`numpy_rng_state`).
"""

from __future__ import annotations

import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

__all__ = [
    "CheckpointError",
    "load_checkpoint",
    "model_obs_dims",
    "numpy_rng_state",
    "pack_metrics",
    "set_numpy_rng_state",
    "unpack_metrics",
]

# What the numpy arrays of the legacy RNG state need, by the names torch reports for them.
_RECONSTRUCT = np._core.multiarray._reconstruct
_NUMPY_SAFE = {
    "numpy.ndarray": np.ndarray,
    "numpy.dtype": np.dtype,
    "numpy._core.multiarray._reconstruct": _RECONSTRUCT,
    "numpy.core.multiarray._reconstruct": (_RECONSTRUCT, "numpy.core.multiarray._reconstruct"),  # numpy 1.x
    "numpy.dtypes.UInt32DType": type(np.dtype(np.uint32)),
}


class CheckpointError(ValueError):
    """A checkpoint file is missing, unreadable, unsafe to unpickle or of the wrong kind; names the file."""


def model_obs_dims(
    model_cfg: Any, actor_critic_state: dict, where: str, known: dict | None = None
) -> dict[str, int]:
    """Observation size of every key a checkpoint's model (`model_cfg`, a helom.rl ModelConfig) reads:
    from `known` (a run's env.obs_dims) where it has the key, else from that key's normalizer
    statistics (`normalizers.KEY.mean` of the actor-critic state). Entries of `known` the model does not
    read are kept. CheckpointError naming `where` and the key when neither has it."""
    dims = {k: int(v) for k, v in (known or {}).items()}
    for key in dict.fromkeys([model_cfg.actor_obs_key, *(c.obs_key for c in model_cfg.critics)]):
        if key not in dims:
            mean = actor_critic_state.get(f"normalizers.{key}.mean")
            if mean is None:
                raise CheckpointError(
                    f"{where}: obs size of {key!r} unknown (no env.obs_dims entry and no normalizer "
                    f"statistics alg.actor_critic.normalizers.{key}.mean)"
                )
            dims[key] = int(mean.shape[0])
    return dims


def load_checkpoint(path: str | Path, expected: str = "a helom.rl.checkpoint/1 training checkpoint") -> Any:
    """`torch.load(path, map_location="cpu", weights_only=True)` with errors that name the file.

    `expected` says what the caller wanted, for the error message. Raises CheckpointError when the
    file is missing, is not a torch.save file (corrupt, truncated, another format) or holds Python
    objects other than tensors and plain containers.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint not found (expected {expected})")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        if not zipfile.is_zipfile(path):  # torch.save writes a zip archive; torch then tried raw pickle
            raise CheckpointError(
                f"{path}: not a torch.save file (corrupt or truncated?); expected {expected}"
            ) from None
        unsafe = _unsafe_globals(path)
        if unsafe and set(unsafe) <= _NUMPY_SAFE.keys():
            # the dtype class is needed too, though get_unsafe_globals_in_checkpoint does not list it
            allowed = [_NUMPY_SAFE[k] for k in unsafe] + [_NUMPY_SAFE["numpy.dtypes.UInt32DType"]]
            with torch.serialization.safe_globals(allowed):
                try:
                    return torch.load(path, map_location="cpu", weights_only=True)
                except (pickle.UnpicklingError, RuntimeError) as e2:
                    raise CheckpointError(f"{path}: not readable as {expected}: {e2}") from None
        if unsafe:
            raise CheckpointError(
                f"{path}: refused to load: it holds Python objects ({', '.join(unsafe)}) where {expected} "
                "holds only tensors, numbers, strings and containers of them; loading it would run "
                "code from the file (torch.load weights_only=True)"
            ) from None
        raise CheckpointError(f"{path}: not readable as {expected} ({_first_line(e)})") from None
    except (RuntimeError, EOFError, OSError, ValueError, zipfile.BadZipFile) as e:
        raise CheckpointError(
            f"{path}: not a torch.save file (corrupt or truncated?); expected {expected} ({_first_line(e)})"
        ) from None


def _unsafe_globals(path: Path) -> list[str]:
    try:
        return list(torch.serialization.get_unsafe_globals_in_checkpoint(path))
    except Exception:  # not a zip file, or no readable pickle in it
        return []


def _first_line(e: BaseException) -> str:
    """The line that says what went wrong (torch's weights-only errors open with boilerplate)."""
    lines = [ln.strip() for ln in str(e).strip().splitlines() if ln.strip()]
    for i, ln in enumerate(lines):
        if ln.startswith("WeightsUnpickler error:"):
            rest = ln.removeprefix("WeightsUnpickler error:").strip()
            return rest or (lines[i + 1] if i + 1 < len(lines) else ln)
    return lines[0] if lines else type(e).__name__


def numpy_rng_state() -> dict[str, Any]:
    """The legacy global numpy RNG state (`np.random.get_state()`) as tensors and numbers."""
    name, keys, pos, has_gauss, cached = np.random.get_state()  # noqa: NPY002
    return {
        "bit_generator": str(name),
        "keys": torch.from_numpy(np.asarray(keys, dtype=np.int64)),  # uint32 values, exact in int64
        "pos": int(pos),
        "has_gauss": int(has_gauss),
        "cached_gaussian": float(cached),
    }


def set_numpy_rng_state(state: Any) -> None:
    """Restore what `numpy_rng_state` returned, or the tuple of `np.random.get_state()` (old checkpoints)."""
    if isinstance(state, dict):
        keys = state["keys"]
        keys = keys.cpu().numpy() if isinstance(keys, torch.Tensor) else np.asarray(keys)
        state = (
            state["bit_generator"],
            keys.astype(np.uint32),
            int(state["pos"]),
            int(state["has_gauss"]),
            float(state["cached_gaussian"]),
        )
    np.random.set_state(state)  # noqa: NPY002


# unpack_metrics's cell kinds: the key was not logged that iteration / a number / None
_ABSENT, _NUMBER, _NONE = 0, 1, 2


def pack_metrics(metrics: Any) -> Any:
    """The runner's per-iteration metrics (a list of {name: float | None}) as two tensors and the names.

    A list of dicts pickles at ~27 bytes a number: 3.8 MB of a planner's 11.6 MB light checkpoint after
    3280 iterations, growing with every call, and light checkpoints travel in each device call's 64 MiB.
    Packed: float64 values (exact for Python floats, and for env-step counts past 2**24) and an int8 kind
    per cell (absent / number / None), 9 bytes a number, unpacked exactly by `unpack_metrics`.
    Anything already packed (or not a list of dicts) is returned unchanged."""
    if not isinstance(metrics, list) or not all(isinstance(m, dict) for m in metrics):
        return metrics
    names = list(dict.fromkeys(k for m in metrics for k in m))
    values = torch.zeros(len(metrics), len(names), dtype=torch.float64)
    kinds = torch.zeros(len(metrics), len(names), dtype=torch.int8)
    for i, m in enumerate(metrics):
        for j, k in enumerate(names):
            if k not in m:
                continue
            if m[k] is None:
                kinds[i, j] = _NONE
            else:
                values[i, j], kinds[i, j] = float(m[k]), _NUMBER
    return {"names": names, "values": values, "kinds": kinds}


def unpack_metrics(metrics: Any) -> list[dict[str, float | None]]:
    """The list of dicts that `pack_metrics` packed; a list (full checkpoints, older light ones) as is."""
    if metrics is None:
        return []
    if isinstance(metrics, list):
        return list(metrics)
    names, values, kinds = metrics["names"], metrics["values"].tolist(), metrics["kinds"].tolist()
    return [
        {k: (v if c == _NUMBER else None) for k, v, c in zip(names, row, crow, strict=True) if c != _ABSENT}
        for row, crow in zip(values, kinds, strict=True)
    ]


def atomic_write(path: Path, write: Any) -> None:
    """`write(tmp)` then rename tmp to `path`: a reader never sees a half-written file."""
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)
