"""How the selection cuts recordings into segments (helom/sim2real/selection.py, criterion step 1) and
which operating points the recordings span (step 2)."""

from __future__ import annotations

import numpy as np

from helom.sim2real.dataset import Segment


def auto_segment(scales) -> float:
    """Two natural periods of the nominal servo + link (2 pi sqrt(I / kp)), within 0.5-2 s: long
    enough that a segment tests the dynamics rather than its initial state."""
    periods = [2 * np.pi * np.sqrt(s.inertia / max(s.kp, 1e-12)) for s in scales]
    return float(np.clip(2 * np.median(periods), 0.5, 2.0))


def operating_points(recs) -> tuple[str | None, list[str]]:
    """(axis, label per recording): the nominal model (servo gain) if the recordings use several,
    else their signal type (meta `signal` or `trajectory`) if several, else (None, [])."""
    models = [str(r.model_path) for r in recs]
    if len(set(models)) >= 2:
        return "model", [r.model_path.stem for r in recs]
    for key in ("signal", "trajectory"):
        sig = [str(r.meta.get(key, "")) for r in recs]
        if all(sig) and len(set(sig)) >= 2:
            return key, sig
    return None, []


def spread(segs: list, n: int) -> list:
    """At most n of the segments, evenly spread over the list (so over the recordings): the fits' cost
    grows with the segments, their information soon stops growing."""
    if n <= 0 or len(segs) <= n:
        return segs
    return [segs[int(i)] for i in np.linspace(0, len(segs) - 1, n).round().astype(int)]


def split_segments(segs: list[Segment], parts: int) -> list[Segment]:
    """Each segment as `parts` consecutive parts of (nearly) equal length, each replayed from its own
    measured start: a validation segment scored as several gives the paired tests more pairs where an
    effect acts on a few stretches of the recordings (a torque limit that binds on some), while the
    fits keep their segment length (shorter fit segments identify parameters worse: 0.25 s fit
    segments lost load friction on tuning seed 39, docs/sim2real/README.md section 3)."""
    if parts <= 1:
        return segs
    out = []
    for s in segs:
        edges = np.linspace(s.i0, s.i1, parts + 1).round().astype(int)
        out += [
            Segment(s.rec, int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True) if b - a >= 2
        ]
    return out
