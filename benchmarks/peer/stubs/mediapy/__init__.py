"""Stand-in for `mediapy` in the mjlab site of the peer benchmark (scripts/device/stage_peer.sh).

mjlab 1.6.0 calls `mediapy.set_ffmpeg` at import time; the real mediapy imports IPython, which the
GPU machine lacks. The benchmark writes no video, so writing one here is an error.
"""


def set_ffmpeg(name: str) -> None:
    """Accepted and ignored (mjlab's import-time configuration)."""
    del name


def _unavailable(*args, **kwargs):
    raise RuntimeError("mediapy is a stub in the peer-benchmark site (benchmarks/peer/stubs/mediapy)")


write_video = read_video = show_video = show_images = _unavailable
