"""Why an evaluation episode failed: the categories of the paper's robot-experiment table.

One category per finished episode (:func:`classify_episode`), from the info dicts the
environments return (:mod:`pydesc.envs.two_step`, :mod:`pydesc.envs.multi_step`) and the place
outcome reasons of :mod:`pydesc.sim.places` and :mod:`pydesc.sim.box`:

* ``"grasp failed"``: the chosen grasp held nothing (``assume``: no object in the closing region;
  ``antipodal``/``physics``: collision, not antipodal, missed, slipped).
* ``"no grasp found"``: multi-step only, an episode whose re-sensed scene had no candidate after a
  temporary place. Scenes *skipped* at reset because they had no candidate are counted apart, as
  the paper does (:attr:`pydesc.evaluation.EvaluationResult.skipped_scenes`): they are not episodes.
* ``"upside down"``: a tilt failure with the object's up axis more than :data:`UPSIDE_DOWN_DEG`
  from world up; ``"sideways"``: any other tilt failure (see :data:`UPSIDE_DOWN_DEG`).
* ``"fell over"`` (physics places: released upright enough, toppled while settling), ``"off
  table"`` (physics: rolled off or came to rest on another object), ``"too high"`` (released more
  than 3 cm above the surface), ``"collision"`` (object or hand hit the table or another object).
* ``"missed box"``: multi-step final place that touched the box, landed outside its walls or off
  its floor (``"box/..."`` collisions, ``"outside box"``, ``"off floor"``, ``"not hand down"``).
* ``"bad temporary place"``: multi-step temporary place that failed any check (the raw reason is
  kept in the episode record).
* ``"out of steps"``: multi-step episode truncated at the action cap.
* ``"simulation error"``: the simulator blew up during the episode.

A reason none of these covers is reported as ``"other: <reason>"`` rather than hidden.
"""

from __future__ import annotations

from typing import Any

__all__ = ["FAILURE_CATEGORIES", "UPSIDE_DOWN_DEG", "classify_episode", "place_category"]

UPSIDE_DOWN_DEG = 135.0
"""A tilt failure counts as upside down beyond this angle between the object's +z and world up.
135° is halfway between lying (90°) and inverted (180°): each tilt failure goes to the nearer of
the two resting states it resembles, so no tilt failure is left uncategorized."""

FAILURE_CATEGORIES = (
    "grasp failed",
    "no grasp found",
    "upside down",
    "sideways",
    "fell over",
    "off table",
    "too high",
    "collision",
    "missed box",
    "bad temporary place",
    "out of steps",
    "simulation error",
)
"""Failure categories in report order (success is ``"ok"``)."""

_BOX_REASONS = {"outside box", "off floor", "not hand down"}


def place_category(reason: str, tilt_deg: float | None, collisions: tuple[str, ...] = ()) -> str:
    """Category of a failed table or box place from its outcome reason, tilt (degrees) and
    collisions (``PlaceOutcome.collisions``)."""
    if reason == "tilt":
        return "upside down" if tilt_deg is not None and tilt_deg > UPSIDE_DOWN_DEG else "sideways"
    if reason in _BOX_REASONS:
        return "missed box"
    if reason == "collision":
        # A box part in the list means the final place hit the box rather than the table or an object.
        return "missed box" if any("box/" in name for name in collisions) else "collision"
    if reason in ("fell over", "off table", "too high", "simulation error"):
        return reason
    return f"other: {reason}"


def classify_episode(step_infos: list[dict[str, Any]], truncated: bool, simulation_error: bool) -> str:
    """``"ok"`` or the failure category of a finished episode, from its steps' info dicts (in
    order), whether it was truncated and whether a step raised a simulation error."""
    if simulation_error:
        return "simulation error"
    if not step_infos:
        return "other: no step taken"
    last = step_infos[-1]
    if last.get("is_success"):
        return "ok"
    if truncated:
        return "out of steps"
    kind = last.get("action_kind")
    if kind == "grasp":
        return "grasp failed"
    if kind == "temporary place":
        if last.get("place_success"):  # the place was fine, re-sensing found nothing to grasp
            return "no grasp found"
        if last.get("place_reason") == "simulation error":
            return "simulation error"
        return "bad temporary place"
    if kind in ("place", "final place"):
        reason = str(last.get("place_reason", "unknown"))
        return place_category(reason, last.get("tilt_deg"), tuple(last.get("collisions", ())))
    return f"other: {kind}"
