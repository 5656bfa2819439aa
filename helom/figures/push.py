"""The figures' push scenarios (Figs. 3-5); scenarios, set-up and recorded rollouts are helom.eval's.

`run_push` (helom.eval.push_rollout) resets a figure env (`make_env`: no curriculum, hold mode,
nominal robot), sets up one `Scenario` per world and records each world until its first success
plus a short hold, its episode end (tilt, fall, 25 s) or the figure's step budget.
"""

from __future__ import annotations

from pathlib import Path

from helom.eval.push_rollout import PushRecord, run_push
from helom.eval.push_scenarios import (
    BOX_SHAPE,
    CYLINDER_SHAPE,
    IRREGULAR_SHAPE,
    Scenario,
    make_env,
    quat_yaw,
    setup_scenarios,
    wrap,
)

__all__ = [
    "BOX_SHAPE",
    "CYLINDER_SHAPE",
    "FIG3_SCENARIO",
    "FIG5_SCENARIO",
    "IRREGULAR_SHAPE",
    "PushRecord",
    "Scenario",
    "fig4_scenarios",
    "make_env",
    "quat_yaw",
    "run_push",
    "setup_scenarios",
    "wrap",
]

FIG3_SCENARIO = Scenario(
    "fig3_push",
    "box, push with a turn",
    target=(1.0, 0.5, 45.0),
    notes="one complete push: forward-left displacement with a 45 deg turn",
)
FIG5_SCENARIO = Scenario(
    "fig5_disturbance",
    "box, disturbed mid-push",
    target=(1.5, 0.0, 0.0),
    notes="the object is shifted and turned once on its way (helom.eval.push.DISTURB)",
)


def fig4_scenarios(irregular_folder: Path | None) -> list[Scenario]:
    """The Fig. 4-like grid: box and cylinder, forward / lateral / backward pushes, shifted COM, a
    heavy and large out-of-distribution box, an irregular object (when one is cached)."""
    out = [
        Scenario("box_forward", "box, forward push", target=(1.0, 0.0, 0.0)),
        Scenario(
            "cylinder_forward", "cylinder, forward push", shape=CYLINDER_SHAPE, size=(0.35, 0.35, 0.5),
            mass=6.0, target=(1.0, 0.3, 0.0),
        ),
        Scenario("box_lateral", "box, lateral push", target=(0.2, 1.0, 30.0)),
        Scenario(
            "cylinder_lateral", "cylinder, lateral push", shape=CYLINDER_SHAPE, size=(0.40, 0.40, 0.55),
            mass=10.0, target=(0.2, -1.0, 0.0),
        ),
        Scenario("box_backward", "box, backward push", target=(-1.0, 0.0, 0.0)),
        Scenario(
            "box_shifted_com", "box, shifted COM (corner)", size=(0.45, 0.40, 0.55), mass=10.0,
            com=(0.05, 0.05, -0.05), target=(1.0, 0.5, 30.0),
            notes="COM at the corner of the training range (U(-0.05, 0.05) m per axis)",
        ),
        Scenario(
            "box_heavy_ood", "heavy, large box (OOD)", size=(0.60, 0.55, 0.65), mass=20.0,
            target=(1.0, 0.0, 0.0),
            notes="mass 20 kg and size beyond the training table (5-15 kg; 0.3-0.5 x 0.25-0.5 x 0.45-0.6 m)",
        ),
    ]  # fmt: skip
    if irregular_folder is not None:
        out.append(
            Scenario(
                "irregular", "irregular object", shape=IRREGULAR_SHAPE, target=(0.8, 0.3, 20.0),
                irregular=str(irregular_folder), friction=0.6,
            )
        )  # fmt: skip
    return out
