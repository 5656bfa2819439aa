"""HeLoM: hierarchical whole-body loco-manipulation for a hexapod, on MuJoCo Warp and PyTorch."""

from pathlib import Path

__version__ = "0.1.0"

REPO_ROOT = Path(__file__).resolve().parent.parent
ASSETS = REPO_ROOT / "assets"
DAISY_XML = ASSETS / "daisy" / "daisy.xml"
