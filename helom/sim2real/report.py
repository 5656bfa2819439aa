"""report.json, report.md and the plots of one workflow run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def _fmt(x, nd: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{nd}g}"
    return str(x)


def _params(p: dict) -> str:
    return ", ".join(f"{k}={_fmt(v) if not isinstance(v, dict) else v}" for k, v in p.items())


def write_report(report: dict, out: Path, held, meas, nominal, updated, plots: bool = True) -> None:
    out = Path(out)
    (out / "report.json").write_text(json.dumps(report, indent=2, default=float))
    figs = _plots(report, out, held, meas, nominal, updated) if plots else []
    L = ["# Sim-to-real gap report", ""]
    eff = report["effects"]
    L += [
        f"Recordings: {len(report['recordings'])} ({len(report['heldout'])} held-out parts). "
        f"Joints: {', '.join(report['joint_names'])}.",
        "",
        *_gap_lines(report),
        "",
    ]
    if eff:
        L.append("**Effects named** (most important first):")
        L.append("")
        for e in eff:
            L.append(f"1. `{e['name']}`: {_params(e['params'])}")
        pol = report["validation"].get("polish")
        if pol:
            L += [
                "",
                f"Parameters polished after selection (segment offsets and parameters in turn): fit "
                f"objective {pol['fit_before']:.3f} -> {pol['fit_after']:.3f}, whole-recording MSE "
                f"{pol['long_before']:.3g} -> {pol['long_after']:.3g}: "
                + ("kept." if pol["kept"] else "not kept (the selection's fit is reported)."),
            ]
    elif not report["gap_significant"]:
        L.append("**No effect named**: the nominal model already matches the data to within the noise.")
    else:
        v = report["validation"]
        L.append(
            f"**No library effect explains the gap well** (best set {v['tried_effects'] or 'none'} explains "
            f"{100 * v['explained']:.0f} % of the validation error above the noise floor, below the "
            "threshold): no effect is named."
        )
    fb = report.get("actuator_net")
    if fb:
        tr, w = fb["heldout_torque_rmse"], report["windowed"]
        what = "Fallback, learned" if report.get("fallback") else "Learned"
        L += [
            "",
            f"{what} actuator model (one MLP per actuator on a {report['options']['net_history']}-sample "
            f"history of position error and velocity, after Hwangbo et al.; torque targets: "
            f"{fb['torque_source']}): held-out torque RMSE ideal PD {tr['ideal_pd']:.4g} Nm, "
            f"least-squares PD {tr['fitted_pd']:.4g} Nm, network **{tr['actuator_net']:.4g} Nm**; "
            f"held-out position RMSE with the network driving the MuJoCo replay "
            f"{fb['gap_after_actuator_net']:.4g} rad (nominal {report['gap_before']:.4g} rad; "
            f"{w['window']:g} s windows: {_fmt(fb.get('gap_after_actuator_net_windowed'))} rad, "
            f"nominal {w['gap_before']:.4g} rad).",
        ]
    v = report["validation"]
    L += [
        "",
        "## Find: where the nominal model disagrees (training recordings)",
        "",
        "RMSE of measured minus nominal replay, per joint and signal:",
        "",
        "| joint | q (rad) | qd (rad/s) | tau (Nm) |",
        "|---|---|---|---|",
    ]
    for j, d in report["find"]["rmse_by_signal"].items():
        L.append(f"| {j} | {_fmt(d['q'])} | {_fmt(d['qd'])} | {_fmt(d['tau'])} |")
    L += ["", "Position residual by regime (ratio > 1: the disagreement concentrates there):", ""]
    L += ["| regime | share of samples | RMSE (rad) | ratio to overall |", "|---|---|---|---|"]
    tab = report["find"]["regimes"]
    for k, row in tab.items():
        ratio = row["nominal"] / tab["all"]["nominal"] if row["nominal"] and tab["all"]["nominal"] else None
        L.append(f"| {k} | {row['share']:.2f} | {_fmt(row['nominal'])} | {_fmt(ratio, 3)} |")
    L += [
        "",
        "Worst windows: "
        + "; ".join(
            f"{w['recording']} {w['t0']:.2f}-{w['t1']:.2f} s ({w['rmse']:.3g} rad)"
            for w in report["find"]["worst_windows"]
        ),
    ]
    alpha = report["options"]["alpha"]
    a_fwd = v.get("alpha_forward", alpha)  # reports written before screen_alpha have none
    screen = (
        f" (a screen: the held-out operating-point test below confirms at {alpha})" if a_fwd > alpha else ""
    )
    L += [
        "",
        "## Name: candidate effects",
        "",
        f"Fitted on {v['segments_fit']} segments by the fitting simulator "
        f"`{report.get('fitting_simulator')}` "
        "(warp_chain: coupled chain dynamics in Warp, gradients by wp.Tape; mujoco: the replay itself, "
        f"Levenberg-Marquardt on finite differences), scored on {v['segments_val']} validation segments "
        "(nominal validation RMSE "
        f"{v['nominal_rmse']:.4g} rad, final {v['final_rmse']:.4g} rad; validation RMSE = root of the "
        f"geometric mean over segments of segment MSE + noise^2). Score = that MSE x "
        f"(1 + {report['options']['penalty']} x parameters); an effect is added if it improves "
        f"validation MSE by >= {100 * report['options']['rel_min']:.0f} % with p <= "
        f"{a_fwd}{screen}.",
        "",
        "Each step must also keep whole-recording replays of the training data (column 'train replay') "
        f"within {100 * report['options']['long_tolerance']:.0f} % of the current model's (not checked for "
        "floating-base logs). Held-out RMSE: "
        "MuJoCo replay of the held-out data with that single effect (round 1 only), whole-recording and "
        f"in {report['windowed']['window']:g} s windows.",
        "",
        "| round | step | effects | fitted params (all effects) | val RMSE | improvement | p | "
        "train replay | held-out RMSE | held-out (windows) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in report["candidates"]:
        ps = "; ".join(f"{e['name']}: {_params(e['params'])}" for e in c["params"])
        L.append(
            f"| {c['round']} | {c.get('step', 'add')} {c['added']} | {' + '.join(c['effects']) or '-'} | "
            f"{ps} | {c['val_rmse']:.4g} | {100 * c['val_improvement']:.1f} % | {c['p_value']:.2g} | "
            f"{_fmt(c.get('train_long_rmse'))} | {_fmt(c.get('heldout_rmse'))} | "
            f"{_fmt(c.get('heldout_rmse_windowed'))} |"
        )
    L += _operating_point_lines(report)
    L += [
        "",
        "## Show: held-out data by regime",
        "",
        "Whole-recording replay (each held-out part from its first measured state).",
        "",
        "| regime | share | nominal (rad) | updated (rad) |",
    ]
    L.append("|---|---|---|---|")
    for k, row in report["heldout_regimes"].items():
        L.append(f"| {k} | {row['share']:.2f} | {_fmt(row['nominal'])} | {_fmt(row['updated'])} |")
    if report["updated_models"]:
        L += [
            "",
            "Updated models: " + ", ".join(f"`{Path(p).name}`" for p in report["updated_models"].values()),
        ]
    for n in report["notes"]:
        L.append(f"- note: {n}")
    for e, why in report["validation"].get("not_offered", {}).items():
        L.append(f"- not a candidate: `{e}` ({why})")
    L.append("")
    for f in figs:
        L.append(f"![{f}]({f})")
    L.append("")
    (out / "report.md").write_text("\n".join(L))


def _operating_point_lines(report: dict) -> list[str]:
    """The held-out operating-point test of the named effects (selection.py, step 2)."""
    op = report.get("operating_points") or {}
    if not op.get("tests"):
        return ["", f"Held-out operating points: not tested ({op.get('skipped', 'no data')})."]
    L = [
        "",
        f"**Held-out operating points** ({op['axis']}: {', '.join(op['points'])}): each named effect "
        "refitted without each point and scored on it; it stays if dropping it worsens the pooled "
        f"held-out-point segment MSE by >= {100 * report['options']['rel_min']:.0f} % with p <= "
        f"{report['options']['alpha']}.",
        "",
        "| set | held-out-point RMSE | effect | improvement it brings | p | stays |",
        "|---|---|---|---|---|---|",
    ]
    for t in op["tests"]:
        for e in t["effects"]:
            stays = "yes" if e["passes"] else "no"
            L.append(
                f"| {' + '.join(t['set'])} | {t['rmse']:.4g} | {e['effect']} | "
                f"{100 * e['improvement']:.1f} % | {e['p_value']:.2g} | {stays} |"
            )
    for r in op.get("resumed", []):  # reports written before the resume step have none
        L.append(
            f"\nForward selection resumed from {' + '.join(r['from']) or 'nothing'} without "
            f"{', '.join(r['without'])}: {' + '.join(r['named']) or 'nothing'}."
        )
    return L


def _cut(before: float, after: float) -> str:
    return f"{100 * (1 - after / before):.0f} % lower" if before > 0 else "no gap"


def _gap_lines(report: dict) -> list[str]:
    """The held-out gap, headline first: windowed for whole-robot logs, whole-recording for benches."""
    gb, ga, w = report["gap_before"], report["gap_after"], report["windowed"]
    wb, wa = w["gap_before"], w["gap_after"]
    noise = f"Sensor noise floor ~{report['noise_floor']:.2g} rad."
    test = (
        f"paired test over the {w['windows']} windows: {100 * w['improvement']:.1f} % lower geometric-mean "
        f"window MSE, p {w['p_value']:.2g}"
    )
    if report["heldout_gap"]["score"] == "windowed":
        return [
            f"**Held-out gap** (joint-position RMSE of MuJoCo replays of {w['window']:g} s windows, each "
            f"from the measured whole-robot state at its start, pooled): nominal **{wb:.4g} rad**, "
            f"updated **{wa:.4g} rad** ({_cut(wb, wa)}; {test}). {noise}",
            "",
            f"Whole-recording replay (secondary: each held-out part from its first measured state only; a "
            f"walking robot's replay drifts from the log whatever the actuator model): nominal {gb:.4g} rad, "
            f"updated {ga:.4g} rad ({_cut(gb, ga)}).",
        ]
    return [
        f"**Held-out gap** (joint-position RMSE, MuJoCo replay from the measured state): "
        f"nominal **{gb:.4g} rad**, updated **{ga:.4g} rad** ({_cut(gb, ga)}). {noise}",
        "",
        f"Windowed ({w['window']:g} s windows, each replayed from the measured state at its start, pooled): "
        f"nominal {wb:.4g} rad, updated {wa:.4g} rad ({_cut(wb, wa)}; {test}).",
    ]


def _plots(report: dict, out: Path, held, meas, nominal, updated) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    n = min(2, len(held))
    J = min(3, meas[0].shape[1])
    fig, axes = plt.subplots(n * J, 1, figsize=(8, 2.3 * n * J), squeeze=False)
    for i in range(n):
        t = held[i].rec.t[held[i].i0 : held[i].i1]
        for j in range(J):
            ax = axes[i * J + j, 0]
            ax.plot(t, meas[i][:, j], "k", lw=1.2, label="measured")
            ax.plot(t, nominal[i]["q"][:, j], "C3", lw=1, label="nominal")
            ax.plot(t, updated[i]["q"][:, j], "C0--", lw=1, label="updated")
            cmd = held[i].rec.q_cmd[held[i].i0 : held[i].i1, j]
            ax.plot(t, cmd, color="0.7", lw=0.8, label="command")
            ax.set_ylabel(f"{report['joint_names'][j]} (rad)")
            ax.set_title(held[i].rec.name, fontsize=8)
    axes[0, 0].legend(fontsize=7, ncol=4)
    axes[-1, 0].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out / "heldout_traces.png", dpi=70)
    plt.close(fig)
    files.append("heldout_traces.png")

    tab = report["heldout_regimes"]
    keys = list(tab)
    fig, ax = plt.subplots(figsize=(7, 2.8))
    x = np.arange(len(keys))
    ax.bar(x - 0.2, [tab[k]["nominal"] or 0 for k in keys], 0.4, label="nominal", color="C3")
    ax.bar(x + 0.2, [tab[k]["updated"] or 0 for k in keys], 0.4, label="updated", color="C0")
    ax.set_xticks(x, keys, fontsize=8)
    ax.set_ylabel("held-out RMSE (rad)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "residual_by_regime.png", dpi=70)
    plt.close(fig)
    files.append("residual_by_regime.png")

    c1 = [c for c in report["candidates"] if c["round"] == 1 and c.get("step", "add") == "add"]
    fig, ax = plt.subplots(figsize=(7, 2.8))
    x = np.arange(len(c1))
    ax.bar(x - 0.2, [c["val_rmse"] for c in c1], 0.4, label="validation", color="C1")
    ax.bar(x + 0.2, [c.get("heldout_rmse", 0) for c in c1], 0.4, label="held-out", color="C2")
    ax.axhline(report["validation"]["nominal_rmse"], color="C1", ls=":", lw=1, label="nominal (val)")
    ax.axhline(report["gap_before"], color="C2", ls=":", lw=1, label="nominal (held-out)")
    ax.set_xticks(x, [c["added"] for c in c1], rotation=30, fontsize=7)
    ax.set_ylabel("RMSE (rad)")
    ax.set_title("single-effect candidates", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "candidates.png", dpi=70)
    plt.close(fig)
    files.append("candidates.png")
    files.append(_window_plot(report, out, plt))
    return files


def _window_plot(report: dict, out: Path, plt) -> str:
    """Per-window held-out RMSE, nominal vs updated, window by window along each held-out part."""
    w = report["windowed"]
    pw = w["per_window"]
    fig, ax = plt.subplots(figsize=(8, 2.8))
    x = np.arange(len(pw))
    ax.plot(x, [p["nominal_rmse"] for p in pw], "o-", color="C3", ms=3, lw=1, label="nominal")
    ax.plot(x, [p["updated_rmse"] for p in pw], "s--", color="C0", ms=3, lw=1, label="updated")
    for k in range(1, len(pw)):  # a new held-out part starts
        if pw[k]["recording"] != pw[k - 1]["recording"] or pw[k]["samples"][0] != pw[k - 1]["samples"][1]:
            ax.axvline(k - 0.5, color="0.6", lw=0.8)
    ax.axhline(report["noise_floor"], color="0.5", ls=":", lw=1, label="noise floor")
    ax.set_xlabel(f"window ({w['window']:g} s each, held-out parts in order)")
    ax.set_ylabel("held-out RMSE (rad)")
    ax.set_title(f"windowed held-out score: paired test p {w['p_value']:.2g}", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "heldout_windows.png", dpi=70)
    plt.close(fig)
    return "heldout_windows.png"
