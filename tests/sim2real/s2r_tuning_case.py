"""A benchmark tuning case (never a held-out seed) drawn into a test's temporary folder, with the
selector the workflow would build on its training recordings."""

from __future__ import annotations

import json

from helom.sim2real import show
from helom.sim2real.benchmark import draw_case
from helom.sim2real.recording import load_recording
from helom.sim2real.selection import Selector
from helom.sim2real.workflow import Options, engine_for


def tuning_case(seed: int, tmp_path_factory):
    """(engine, selector, the truth's effects {joint: {effect: {param: value}}}) of case `seed`."""
    out = tmp_path_factory.mktemp(f"c{seed}") / "case"
    case = draw_case(seed, out)
    recs = [load_recording(p) for p in case.train]
    engine = engine_for(recs)
    sel = Selector(engine, Options(), show.noise_floor(recs), lambda *a: None)
    return engine, sel, json.loads((out / "truth.json").read_text())["effects"]
