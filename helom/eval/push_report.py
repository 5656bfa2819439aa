"""Console output of the push evaluation: one line pair per method, then Table I beside the paper's."""

from __future__ import annotations


def _time(t: float | None) -> str:
    return "-" if t is None else format(t, ".2f")


def print_method(label: str, res: dict) -> None:
    """Success, time, outcomes and where the objects ended for one method (`evaluate_episodes`)."""
    ge = res["goal_error"]
    print(
        f"  {label:40s} success {res['success_rate']:5.1f} %  avg time {_time(res['avg_time_s'])} s  "
        f"{res['outcomes']}  ({res['seconds']} s)\n  {'':40s} median distance to target "
        f"{ge['start_distance_m_median']:.2f} -> {ge['final_distance_m_median']:.2f} m, "
        f"|yaw error| at the end {ge['final_yaw_error_deg_median']:.0f} deg",
        flush=True,
    )
    to = ge.get("timeout")
    if to:
        print(
            f"  {'':40s} the {to['episodes']} time-outs ended at {to['final_distance_m_median']:.3f} m and "
            f"{to['final_yaw_error_deg_median']:.1f} deg (medians); {to['near_miss_pct']:.0f} % within twice "
            "the success band"
        )
    c = res.get("front_foot_contact")
    if c and c["share_pct"] is not None:
        feet = ", ".join(f"{f} {v:.1f} %" for f, v in zip(c["feet"], c["share_pct"], strict=True))
        none = f"none in {c['no_foot_contact_pct']:.0f} % of the episodes"
        print(f"  {'':40s} front foot on the object: {feet} of the steps; {none}")
    ends = res.get("end_contact") or {}
    tilt = ends.get("tilt") or {}
    rows = [("last 0.5 s", "tilt", tilt), ("0.5 s before 10 deg", "tilt", tilt.get("at_onset"))]
    for when, name, e in [*rows, ("last 0.5 s", "success", ends.get("success"))]:
        if e:
            parts = ", ".join(f"{p} {v:.0f} %" for p, v in e["touching_pct"].items() if v > 0) or "nothing"
            h, nz = e["max_height_m_median"], e["max_normal_z_median"]
            high = "" if h is None else f"; highest contact {h:.2f} m, |normal z| {nz:.2f} (medians)"
            print(f"  {'':40s} {when} of the {e['episodes']} {name} episodes: {parts}{high}")
    t = (ends.get("success") or {}).get("max_tilt")
    if t:
        over = ", ".join(f"> {d} deg in {v:.1f} %" for d, v in t["over_deg_pct"].items())
        print(
            f"  {'':40s} largest object tilt of the successes: median {t['median_deg']:.1f} deg, "
            f"90th percentile {t['p90_deg']:.1f} deg; {over}"
        )


def print_table(results: dict) -> None:
    """Table I (ours beside the paper's), then the disturbance and OOD success rates."""
    print(f"{'Method':40s} {'Success (%)':>11s} {'paper':>6s} {'Avg time (s)':>13s} {'paper':>6s}")
    for row in results["table_i"].values():
        print(
            f"{row['method']:40s} {row['success_rate']:11.1f} {row['paper_success_rate']:6.1f} "
            f"{_time(row['avg_time_s']):>13s} {row['paper_avg_time_s']:6.2f}"
        )
    hl = results["config"].get("label", "HeLoM")
    if "disturb" in results:
        print(f"{hl + ', disturbed mid-push':40s} {results['disturb']['success_rate']:11.1f}")
    for kind, row in results.get("ood", {}).items():
        print(f"{hl + ', OOD ' + kind:40s} {row['success_rate']:11.1f}")
