"""The batch summary a TD reads: what the 'after' column means when the feet were not
repaired."""

from __future__ import annotations

import json

from eqapp.batch.report import OK, ClipResult, Report


def _clip(slide_after: float) -> ClipResult:
    return ClipResult(
        "in.bvh", "out.bvh", OK, before={"slide_mean_cm": 0.2}, after={"slide_mean_cm": slide_after}
    )


def test_the_summary_says_when_the_feet_were_left_as_the_edit_made_them():
    left = Report([_clip(1.4)], 1.0, 1, repaired=False)
    assert "the feet not repaired (the recipe's rectify is off)" in left.summary()
    assert json.loads(left.to_json())["rectify"] is False
    fixed = Report([_clip(0.0)], 1.0, 1)
    assert "not repaired" not in fixed.summary() and json.loads(fixed.to_json())["rectify"]
    assert "not repaired" not in Report([], 1.0, 1, repaired=False).summary()  # nothing ok
