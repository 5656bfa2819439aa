"""Sim-to-real gap workflow (issues 4, 15): replay, find, name, add, show.

    python scripts/sim2real_gap.py REC.npz [REC.npz ...] --out DIR [--test REC.npz ...]

Without --test, the last --holdout-frac of every recording is held out. Writes DIR/report.json,
DIR/report.md (+ PNG plots), DIR/models/*_updated.xml and DIR/actuator_params.json. A malformed
recording stops the run before anything is written, with the file and field named.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.sim2real.recording import RecordingError  # noqa: E402
from helom.sim2real.workflow import (  # noqa: E402
    FIT_STEP_OPTIONS,
    OptionError,
    Options,
    add_fit_step_arguments,
    run_workflow,
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("recordings", nargs="+", type=Path, help="training recordings (.npz)")
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--test", nargs="*", type=Path, default=None, help="held-out recordings")
    d = Options()
    ap.add_argument("--holdout-frac", type=float, default=d.holdout_frac)
    ap.add_argument("--segment", type=float, default=d.segment, help="fitting segment length, s")
    ap.add_argument("--iters", type=int, default=d.iters, help="Adam iterations per fit")
    ap.add_argument("--max-effects", type=int, default=d.max_effects)
    ap.add_argument("--alpha", type=float, default=d.alpha, help="significance level (confirmation)")
    ap.add_argument(
        "--screen-alpha",
        type=float,
        default=d.screen_alpha,
        help="forward selection's level when a held-out operating-point test confirms",
    )
    ap.add_argument(
        "--pair-top",
        type=int,
        default=d.pair_top,
        help="a round with no passing single tries every pair of its this many best singles (0: none)",
    )
    ap.add_argument(
        "--no-resume",
        action="store_true",
        help="do not resume forward selection after the held-out operating-point test drops an effect",
    )
    ap.add_argument("--effects", nargs="*", default=[], help="restrict the library to these effects")
    ap.add_argument(
        "--window",
        type=float,
        default=d.window,
        help="s, windowed held-out score: replays restarted from the measured state every WINDOW s "
        "(the headline gap for whole-robot logs)",
    )
    add_fit_step_arguments(ap)
    ap.add_argument("--actuator-net", action="store_true", help="also train and score the actuator network")
    ap.add_argument("--no-plots", action="store_true")
    a = ap.parse_args(argv)
    opts = Options(
        holdout_frac=a.holdout_frac,
        segment=a.segment,
        iters=a.iters,
        max_effects=a.max_effects,
        alpha=a.alpha,
        screen_alpha=a.screen_alpha,
        pair_top=a.pair_top,
        resume=not a.no_resume,
        plots=not a.no_plots,
        actuator_net=a.actuator_net,
        window=a.window,
        effects=tuple(a.effects),
        **{name: getattr(a, name) for name in FIT_STEP_OPTIONS},
    )
    try:
        run_workflow(a.recordings, a.out, a.test, opts)
    except (RecordingError, OptionError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
