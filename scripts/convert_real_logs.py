"""Convert the real actuator logs (data/real; sources in data/README.md) to the measured-log format.

    python scripts/convert_real_logs.py [--real data/real] --out DIR

BAM pendulum JSON -> one .npz per file, with a nominal bench MJCF per configuration written to
assets/benches/; the HEBI X-series CSV -> one .npz (assets/benches/hebi_x5_1_unloaded.xml).
The source files are only read.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.sim2real.convert import convert_all  # noqa: E402

DEFAULT_REAL = Path(__file__).resolve().parents[1] / "data" / "real"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--real", type=Path, default=DEFAULT_REAL)
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    for p in convert_all(a.real, a.out):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
