"""Seeding and the RNG state a checkpoint carries (python, numpy, torch and CUDA), so that a resumed
run draws the same numbers as one that never stopped."""

from __future__ import annotations

import random
import warnings
from typing import Any

import numpy as np
import torch

from .checkpoint_io import numpy_rng_state, set_numpy_rng_state


def set_seed(seed: int) -> None:
    """Seed python, numpy and torch (all devices)."""
    random.seed(seed)
    # The legacy global numpy RNG on purpose: it is what env code calling np.random.* draws from.
    np.random.seed(seed)  # noqa: NPY002
    torch.manual_seed(seed)


def get_rng_state() -> dict[str, Any]:
    state: dict[str, Any] = {
        "python": random.getstate(),
        "numpy": numpy_rng_state(),  # tensors, so the file loads with weights_only=True
        "torch": torch.get_rng_state(),
    }
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict[str, Any]) -> None:
    random.setstate(state["python"])
    set_numpy_rng_state(state["numpy"])  # also the tuple that checkpoints before it stored
    torch.set_rng_state(state["torch"].cpu())
    if "cuda" in state and torch.cuda.is_available():
        cuda_states = state["cuda"]
        if len(cuda_states) != torch.cuda.device_count():
            warnings.warn(
                f"checkpoint has CUDA RNG states for {len(cuda_states)} devices, this process sees "
                f"{torch.cuda.device_count()}: CUDA RNG not restored, resume is not bit-exact",
                stacklevel=2,
            )
        else:
            torch.cuda.set_rng_state_all([s.cpu() for s in cuda_states])
