"""Table I's reduction of a planner rollout: each world's first episode (`FirstEpisodes`), from the
per-step records of `helom.eval.push_rollout.rollout`; helom.eval.push summarizes them."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from helom.eval.push_rollout import Rollout


@dataclass
class FirstEpisodes:
    """Each world's first episode of a `Rollout` (host tensors, (n,))."""

    outcome: torch.Tensor
    """int32 OUTCOME_NAMES code, -1 for a world whose episode did not end within the rollout."""
    time: torch.Tensor
    """Completion time: the episode's first success (s), -1 if it failed, nan where unfinished."""
    disturbed: torch.Tensor
    """bool: the disturbance had been applied when it ended."""
    start_distance: torch.Tensor
    final_distance: torch.Tensor
    """In the state it ended in (one control step before the reset); the start distance if unfinished."""
    final_yaw_error: torch.Tensor
    """rad, in the state it ended in; 0 if unfinished."""
    start_yaw_error: torch.Tensor
    object_type: torch.Tensor
    object_params: torch.Tensor
    object_size: torch.Tensor
    """(n, 3) extents at the start (Rollout.object_size)."""
    foot_contact_share: torch.Tensor
    """(n, nfoot): share of the episode's control steps after which that front foot touched the object."""
    end_contact: torch.Tensor | None = None
    """(n, len(PARTS) + 2): Rollout.end_contact (parts touching in the episode's last 0.5 s, height,
    |normal z|)."""
    onset_contact: torch.Tensor | None = None
    """(n, len(PARTS) + 2): Rollout.onset_contact (the same before the object first tilted 10 deg)."""
    max_tilt_deg: torch.Tensor | None = None
    """(n,): Rollout.max_tilt_deg (the object's largest tilt before the episode's last step)."""


def first_episodes(r: Rollout) -> FirstEpisodes:
    """The first episode end of every world (`Rollout.done`'s first True row)."""
    ended = r.done.any(0)
    first = r.done.to(torch.int8).argmax(0)  # the first True row (0 where none: masked below)
    cols = torch.arange(r.done.shape[1])

    def at_end(x: torch.Tensor, otherwise: torch.Tensor) -> torch.Tensor:
        return torch.where(ended, x[first, cols], otherwise)

    return FirstEpisodes(
        outcome=at_end(r.outcome, torch.full_like(r.outcome[0], -1)),
        time=at_end(r.end_time, torch.full_like(r.end_time[0], float("nan"))),
        disturbed=at_end(r.disturbed, torch.zeros_like(r.disturbed[0])),
        start_distance=r.distance[0],
        final_distance=at_end(r.distance, r.distance[0]),
        final_yaw_error=at_end(r.yaw_error, torch.zeros_like(r.yaw_error[0])),
        start_yaw_error=r.yaw_error[0],
        object_type=r.object_type,
        object_params=r.object_params,
        object_size=r.object_size,
        foot_contact_share=r.foot_contact_steps / torch.where(ended, first + 1, r.steps)[:, None],
        end_contact=r.end_contact,
        onset_contact=r.onset_contact,
        max_tilt_deg=r.max_tilt_deg,
    )
