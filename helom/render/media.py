"""Saving frames: PNG stills (Pillow), mp4 videos (imageio + imageio-ffmpeg) or GIF (Pillow)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np


def _check_frames(name: str, frames: np.ndarray, ndim: int) -> np.ndarray:
    frames = np.asarray(frames)
    if frames.ndim != ndim or frames.shape[-1] != 3 or frames.dtype != np.uint8:
        want = "(H, W, 3)" if ndim == 3 else "(T, H, W, 3)"
        raise ValueError(f"{name}: expected a uint8 array {want}, got {frames.dtype} {frames.shape}")
    return frames


def save_png(path: str | Path, frame: np.ndarray) -> Path:
    from PIL import Image

    frame = _check_frames("frame", frame, 3)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{path.name}")
    Image.fromarray(frame).save(tmp, format="PNG")
    tmp.replace(path)
    return path


def have_mp4() -> bool:
    try:
        import imageio.v2  # noqa: F401
        import imageio_ffmpeg

        return bool(imageio_ffmpeg.get_ffmpeg_exe())
    except Exception:
        return False


def save_video(path: str | Path, frames: np.ndarray, fps: float = 25.0) -> Path:
    """Write `frames` (T, H, W, 3) uint8. `.mp4` needs imageio-ffmpeg (its bundled ffmpeg); without
    it the video is written as GIF next to the requested name (a warning says so). `.gif` uses Pillow.
    Returns the path written."""
    frames = _check_frames("frames", frames, 4)
    path = Path(path)
    if path.suffix not in (".mp4", ".gif"):
        raise ValueError(f"path {path}: expected a .mp4 or .gif file name")
    if path.suffix == ".mp4" and not have_mp4():
        warnings.warn(f"{path}: imageio-ffmpeg not installed, writing GIF instead", stacklevel=2)
        path = path.with_suffix(".gif")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{path.name}")
    if path.suffix == ".mp4":
        import imageio.v2 as imageio

        # yuv420p needs even sizes; pad by one edge row/column instead of letting ffmpeg rescale
        h, w = frames.shape[1:3]
        frames = np.pad(frames, ((0, 0), (0, h % 2), (0, w % 2), (0, 0)), mode="edge")
        with imageio.get_writer(
            tmp, format="FFMPEG", fps=fps, codec="libx264", quality=8, macro_block_size=1
        ) as wr:
            for f in frames:
                wr.append_data(f)
    else:
        from PIL import Image

        imgs = [Image.fromarray(f) for f in frames]
        imgs[0].save(
            tmp, format="GIF", save_all=True, append_images=imgs[1:], duration=int(round(1000 / fps)), loop=0
        )
    tmp.replace(path)
    return path


def tile_frames(frames: list[np.ndarray] | np.ndarray, ncol: int | None = None, pad: int = 2) -> np.ndarray:
    """Grid of equally sized images (n, H, W, 3) -> one image, white `pad` pixels between tiles."""
    frames = np.asarray(frames)
    n, h, w, _ = frames.shape
    ncol = ncol or int(np.ceil(np.sqrt(n)))
    nrow = int(np.ceil(n / ncol))
    out = np.full((nrow * h + (nrow - 1) * pad, ncol * w + (ncol - 1) * pad, 3), 255, dtype=np.uint8)
    for i, f in enumerate(frames):
        r, c = divmod(i, ncol)
        out[r * (h + pad) : r * (h + pad) + h, c * (w + pad) : c * (w + pad) + w] = f
    return out
