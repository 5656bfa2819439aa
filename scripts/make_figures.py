"""Regenerate paper_figures/ from the committed checkpoints: Tables I and II (Markdown + LaTeX, ours
beside the paper's), Figs. 3-5-like push figures, the sim-to-real gap plot, the controller walk.

    python scripts/make_figures.py [--device cpu|cuda] [--quick] [--only NAME ...] [--planner PATH|random]
                                   [--no-usd]

Parts: table1 table2 fig3 fig4 fig5 sim2real controller. Each is independent: a part that cannot be
made (e.g. no planner checkpoint) is skipped with its reason, a failing one does not stop the others;
the exit status is non-zero only when a part failed. paper_figures/summary.json lists made / skipped.
Each rendered figure (fig3 fig4 fig5 controller) also gets its rollout as a time-sampled USD stage
beside its PNG, <NAME>.usdc (robot, object, target; helom/usd/figures.py); --no-usd leaves them out.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.figures import runner  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if "--no-usd" in args:
        return runner.main([a for a in args if a != "--no-usd"])
    from helom.usd.figures import usd_parts

    saved = dict(runner.PARTS)
    runner.PARTS.update(usd_parts(saved))
    try:
        return runner.main(args)
    finally:
        runner.PARTS.update(saved)


if __name__ == "__main__":
    raise SystemExit(main())
