"""Stand-in for `wandb` in the mjlab site of the peer benchmark (scripts/device/stage_peer.sh).

mjlab 1.6.0 imports wandb at import time (its task runners); the real package is 62 MB installed,
more than a GPU call can carry beside the simulator. The benchmark never logs to Weights & Biases
(it passes logger="tensorboard" and no log folder), so any real use here is an error.
"""

run = None
"""No W&B run is ever active."""


def _unavailable(*args, **kwargs):
    raise RuntimeError("wandb is a stub in the peer-benchmark site (benchmarks/peer/stubs/wandb)")


init = save = log = finish = Api = Artifact = _unavailable
