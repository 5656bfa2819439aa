"""HeLoM: hierarchical whole-body loco-manipulation for a hexapod, on MuJoCo Warp and PyTorch."""

from pathlib import Path

__version__ = "0.1.0"

REPO_ROOT = Path(__file__).resolve().parent.parent
ASSETS = REPO_ROOT / "assets"
DAISY_XML = ASSETS / "daisy" / "daisy.xml"


def repo_relative(p: str | Path) -> str:
    """`p` relative to the repository root when inside it, else as given (absolute): paths that results
    and sidecars record stay machine-neutral."""
    p = Path(p).resolve()
    try:
        return str(p.relative_to(REPO_ROOT))
    except ValueError:
        return str(p)
