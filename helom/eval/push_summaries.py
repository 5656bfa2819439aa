"""What one method's first episodes say beyond success and time (issue 14: why learning stalls): by
object and target (`per_object`), front-foot contact (`contact_summary`), contacts at the end and at
a tilt's onset (`end_contact_summary`), the objects' largest tilt (`tilt_summary`) and where the
time-outs ended (`timeout_goal_error`). Each reads a `push_episodes.FirstEpisodes`; helom.eval.push
puts them in a method's result.
"""

from __future__ import annotations

import math

import torch

from helom.eval.push_episodes import FirstEpisodes


def end_contact_summary(ep: FirstEpisodes) -> dict | None:
    """Why objects tip (issue 14): per outcome, the share of episodes in which each robot part
    touched the object in the episode's last 0.5 s (kernels.object_contacts.PARTS), and over those
    that touched it the medians of the highest contact point (m) and of the largest |normal z|; for
    the tilts also `at_onset`, the same over the 0.5 s before the object first tilted 10 deg (a face
    tilted 40 deg has |normal z| 0.64: the end window mixes the tipping's cause with its effect); for
    the other outcomes `max_tilt`, how far their objects tilted (`tilt_summary`): whether the tilt
    failures are the tail of wobbles every push makes, or sudden."""
    from helom.envs.planner import OUTCOME_NAMES
    from kernels.object_contacts import HEIGHT, NORMAL_Z, PARTS

    if ep.end_contact is None:
        return None

    def stats(x: torch.Tensor, m: torch.Tensor) -> dict:
        flags, height, nz = x[:, : len(PARTS)] > 0, x[:, HEIGHT], x[:, NORMAL_Z]
        touched = m & flags.any(1)
        share = flags[m].float().mean(0)
        med = lambda v: round(float(v[touched].median()), 3) if bool(touched.any()) else None  # noqa: E731
        return {
            "episodes": int(m.sum()),
            "touching_pct": {p: round(100.0 * float(share[k]), 1) for k, p in enumerate(PARTS)},
            "no_contact_pct": round(100.0 * float(1.0 - touched.sum() / m.sum()), 1),
            "max_height_m_median": med(height),
            "max_normal_z_median": med(nz),
        }

    out = {}
    for code, name in enumerate(OUTCOME_NAMES):
        m = ep.outcome == code
        if bool(m.any()):
            out[name] = stats(ep.end_contact, m)
            if name == "tilt" and ep.onset_contact is not None:
                out[name]["at_onset"] = stats(ep.onset_contact, m)
            if name != "tilt" and ep.max_tilt_deg is not None:
                out[name]["max_tilt"] = tilt_summary(ep.max_tilt_deg[m])
    return out


NEAR_MISS = 2.0
"""`timeout_goal_error`: a time-out within this many times the success band (0.05 m and 5 deg, both
inside) is a near miss."""


def timeout_goal_error(ep: FirstEpisodes, band) -> dict | None:
    """Where the time-outs ended (why the planner did not arrive in 25 s): the medians of their final
    distance (m) and |yaw error| (deg), and the share (%) that ended within NEAR_MISS times the success
    band (`band`: the env's PlannerTerminationConfig; it pushed the object there but did not finish: a
    precision problem, not one of reach); None without time-outs."""
    from helom.envs.planner import OUTCOME_TIMEOUT

    m = ep.outcome == OUTCOME_TIMEOUT
    if not bool(m.any()):
        return None
    d, y = ep.final_distance[m], ep.final_yaw_error[m]
    near = (d < NEAR_MISS * band.success_dist) & (y < NEAR_MISS * band.success_yaw)
    return {
        "episodes": int(m.sum()),
        "final_distance_m_median": round(float(torch.quantile(d.double(), 0.5)), 4),
        "final_yaw_error_deg_median": round(math.degrees(float(torch.quantile(y.double(), 0.5))), 2),
        "near_miss_pct": round(100.0 * float(near.double().mean()), 1),
    }


TILT_MARKS_DEG = (5.0, 10.0, 20.0)
"""`tilt_summary` counts the episodes whose object passed each of these (the reset is at 40)."""


def tilt_summary(max_tilt_deg: torch.Tensor) -> dict:
    """Median and 90th percentile of the episodes' largest object tilt (deg), and the share (%) of
    episodes whose object passed each of TILT_MARKS_DEG."""
    x = max_tilt_deg.double()
    return {
        "median_deg": round(float(torch.quantile(x, 0.5)), 2),  # the midpoint of an even count
        "p90_deg": round(float(torch.quantile(x, 0.9)), 2),
        "over_deg_pct": {f"{d:g}": round(100.0 * float((x > d).double().mean()), 1) for d in TILT_MARKS_DEG},
    }


def group(ep: FirstEpisodes, mask: torch.Tensor) -> dict:
    from helom.envs.planner import OUTCOME_NAMES, OUTCOME_SUCCESS

    ok = (ep.outcome == OUTCOME_SUCCESS) & mask
    n = int(mask.sum())
    return {
        "episodes": n,
        "success_rate": 100.0 * int(ok.sum()) / n if n else None,
        # how the others end: a tilt (the object tipped) points at the push, a time-out at its reach
        "outcomes": {name: int(((ep.outcome == k) & mask).sum()) for k, name in enumerate(OUTCOME_NAMES)},
        "avg_time_s": float(ep.time[ok].mean()) if bool(ok.any()) else None,
        "final_distance_m_median": float(ep.final_distance[mask].median()) if n else None,
    }


def terciles(ep: FirstEpisodes, values: torch.Tensor, scale: float = 1.0) -> list[dict]:
    """Episodes split at the 1/3 and 2/3 quantiles of `values` (the same episodes for every method)."""
    q = torch.quantile(values.double(), torch.tensor([0.0, 1 / 3, 2 / 3, 1.0], dtype=torch.float64))
    out = []
    for j in range(3):
        lo, hi = float(q[j]), float(q[j + 1])
        mask = (values >= lo) & ((values < hi) if j < 2 else (values <= hi))
        out.append({"range": [lo * scale, hi * scale], **group(ep, mask)})
    return out


def per_object(ep: FirstEpisodes, primitive: bool) -> dict:
    """Success (and how the episodes end) by object shape, mass, surface friction, height, start
    distance and start |yaw error| (which objects and targets fail: issue 14)."""
    from helom.objects import BOX, CYLINDER

    params = ep.object_params
    if primitive:
        shapes = {"box": ep.object_type == BOX, "cylinder": ep.object_type == CYLINDER}
    else:
        shapes = {"irregular": torch.ones_like(ep.outcome, dtype=torch.bool)}
    return {
        "shape": {k: group(ep, m) for k, m in shapes.items() if bool(m.any())},
        "mass_kg": terciles(ep, params[:, 3]),
        "friction": terciles(ep, params[:, -1]),
        "height_m": terciles(ep, ep.object_size[:, 2]),
        "start_distance_m": terciles(ep, ep.start_distance),
        "start_yaw_error_deg": terciles(ep, ep.start_yaw_error, scale=180.0 / math.pi),
    }


def contact_summary(ep: FirstEpisodes) -> dict:
    """How the planner pushes (issue 14: why learning stalls): the share of each episode's control
    steps with a front foot on the object (L1 left, L2 right; the paper's leg pushes), its mean over
    all, successful and failed episodes (in %), and how many episodes never touched the object with
    a front foot (walking into it with the body, or never reaching it)."""
    from helom.envs.planner import OUTCOME_SUCCESS

    share = 100.0 * ep.foot_contact_share
    ok = ep.outcome == OUTCOME_SUCCESS

    def mean(mask: torch.Tensor) -> list[float] | None:
        return [round(float(x), 2) for x in share[mask].mean(0)] if bool(mask.any()) else None

    return {
        "feet": ["left front", "right front"][: share.shape[1]],
        "share_pct": mean(torch.ones_like(ok)),
        "share_pct_success": mean(ok),
        "share_pct_failure": mean(~ok),
        "no_foot_contact_pct": 100.0 * float((share.sum(1) == 0).float().mean()),
    }
