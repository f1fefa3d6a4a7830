"""Which rows count for the report's planning means (eval.report.summary), with and without
`eval.require_full_future`, scored by the real planning metrics."""

import math

import numpy as np
import pytest

from eval.config import EvalConfig
from eval.metrics.planning import PlanningGT, score_plans
from eval.report.scoring import KIND_LEARNED
from eval.report.summary import source_summary


def _row(future_steps: int, require_full_future: bool) -> dict:
    gt_plan = np.column_stack([4.0 * np.arange(1, 7), np.zeros(6)])
    mask = np.arange(6) < future_steps
    gt = PlanningGT.empty(np.where(mask[:, None], gt_plan, 0.0), mask)
    cfg = EvalConfig(require_full_future=require_full_future)
    return score_plans({"plan": gt_plan + [0.0, 1.0]}, gt, cfg, speed0=8.0)["plan"]  # 1 m beside the GT


@pytest.mark.parametrize("full_only", [True, False])
def test_a_sample_whose_future_ends_early_counts_where_its_future_reaches_unless_full_futures_only(full_only):
    rows = [_row(6, full_only), _row(4, full_only)]  # the second sample's GT ends after 2 s
    keys = ["l2_stp3_1s", "l2_stp3_2s", "l2_stp3_3s", "max_abs_accel"]
    s = source_summary(rows, KIND_LEARNED, keys)
    assert s["n"] == 2 and s["n_counted"] == (1 if full_only else 2)
    assert s["l2_stp3_1s"] == pytest.approx(1.0) and s["l2_stp3_3s"] == pytest.approx(1.0)
    assert np.isnan(rows[1]["l2_stp3_3s"]) and (np.isnan(rows[1]["l2_stp3_1s"]) == full_only)


@pytest.mark.parametrize("full_only", [True, False])
def test_the_report_says_which_samples_n_and_the_filter_columns_count(full_only):
    """n is the planning columns' count; the filter columns count every filtered line (a sample without a full GT
    future too), and without full futures only, a later horizon counts fewer samples than n."""
    from pathlib import Path

    from eval.report.markdown import report_markdown
    from eval.report.scoring import KIND_FILTERED

    rows = [_row(6, full_only), _row(4, full_only)]
    for r in rows:
        r.update(status="solved", intervened=1, solve_ms=2.0, deviation_mean_m=0.5, deviation_max_m=0.5)
    keys = ["l2_stp3_1s", "l2_stp3_2s", "l2_stp3_3s"]
    planning = {"learned": source_summary(rows, KIND_LEARNED, keys),
                "filtered (qp)": source_summary(rows, KIND_FILTERED, keys)}
    summary = {"samples": 2, "records": "r", "sources": {}, "planning": planning, "by_command": {},
               "by_hazard": {}, "by_variant": {}, "perception": {}, "warnings": [],
               "config": {"require_full_future": full_only}}
    text, _ = report_markdown(summary, [], Path("."))
    assert "count every line of the filtered file" in text and "summary.json `n`: 2 per filtered source" in text
    assert ("those with a full 3 s GT future" in text) == full_only
    assert ("a column at 2 or 3 s averages only the samples whose GT future reaches it" in text) == (not full_only)


@pytest.mark.parametrize("settings", [{}, {"divider_radius": 3.0, "max_heading_error": math.radians(20.0),
                                          "rotate_ego": True, "gt_collision_exclusion": "sample"}])
def test_the_column_notes_state_the_eval_settings_the_report_used(settings):
    from pathlib import Path

    from eval.report.markdown import report_markdown

    rows = [_row(6, True)]
    planning = {"learned": source_summary(rows, KIND_LEARNED, ["l2_stp3_1s"])}
    summary = {"samples": 1, "records": "r", "sources": {}, "planning": planning, "by_command": {},
               "by_hazard": {}, "by_variant": {}, "perception": {}, "warnings": [],
               "config": {"require_full_future": True, **settings}}
    text, _ = report_markdown(summary, [], Path("."))
    if settings:
        assert "GT divider within 3 m by more than 20 deg" in text
        assert "ego box rotated with the plan's heading, samples where the GT trajectory itself collides excluded" in text
    else:
        assert "GT divider within 2 m by more than 30 deg" in text
        assert "unrotated ego box, steps where the GT trajectory itself collides excluded" in text
