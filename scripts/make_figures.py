"""Regenerate paper_figures/ from the committed checkpoints: Tables I and II (Markdown + LaTeX, ours
beside the paper's), Figs. 3-5-like push figures, the sim-to-real gap plot, the controller walk.

    python scripts/make_figures.py [--device cpu|cuda] [--quick] [--only NAME ...] [--planner PATH|random]

Parts: table1 table2 fig3 fig4 fig5 sim2real controller. Each is independent: a part that cannot be
made (e.g. no planner checkpoint) is skipped with its reason, a failing one does not stop the others;
the exit status is non-zero only when a part failed. paper_figures/summary.json lists made / skipped.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.figures.runner import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main())
