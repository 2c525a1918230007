"""Suite statistics against hand-computed values: Wilson intervals, CVaR, cell summaries."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binomtest

from wf_mujoco.evaluation.records import CELL_KEYS, METRICS, ROW_KEYS, STATUSES
from wf_mujoco.evaluation.stats import cvar, summarize, wilson_interval

# z = 1.959964 (two-sided 95 %), z² = 3.841459; for 8/10: centre (0.8 + 0.192073) / 1.384146
# = 0.716732, half-width 1.959964 / 1.384146 · √(0.016 + 0.009604) = 0.226576.
# For 0/10 the upper bound is (z²/n) / (1 + z²/n) = 0.384146 / 1.384146.
WILSON_BY_HAND = [
    (8, 10, (0.4902, 0.9433)),
    (0, 10, (0.0, 0.2775)),
    (10, 10, (0.7225, 1.0)),
    (2, 4, (0.1500, 0.8500)),
]


@pytest.mark.parametrize(("k", "n", "expected"), WILSON_BY_HAND)
def test_wilson_interval_by_hand(k, n, expected):
    assert wilson_interval(k, n) == pytest.approx(expected, abs=1e-4)


def test_wilson_interval_edges_are_exact():
    assert wilson_interval(0, 7)[0] == 0.0
    assert wilson_interval(7, 7)[1] == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)


@pytest.mark.parametrize(("k", "n"), [(1, 3), (5, 17), (40, 41), (0, 1)])
@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_wilson_interval_matches_scipy(k, n, confidence):
    ci = binomtest(k, n).proportion_ci(confidence, method="wilson")
    assert wilson_interval(k, n, confidence) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_wilson_interval_narrows_with_n():
    widths = [high - low for low, high in (wilson_interval(n // 2, n) for n in (10, 100, 1000))]
    assert widths[0] > widths[1] > widths[2] > 0


@pytest.mark.parametrize(
    ("k", "n", "confidence"), [(3, 2, 0.95), (-1, 2, 0.95), (1, -1, 0.95), (1, 2, 1.0)]
)
def test_wilson_interval_rejects_bad_input(k, n, confidence):
    with pytest.raises(ValueError, match=r"must|need"):
        wilson_interval(k, n, confidence)


@pytest.mark.parametrize(
    ("values", "alpha", "expected"),
    [
        (range(1, 11), 0.9, 10.0),  # ⌈0.1·10⌉ = 1 largest
        (range(1, 11), 0.7, 9.0),  # ⌈0.3·10⌉ = 3 (not 4: 0.3·10 is 3.0000000000000004)
        (range(1, 11), 0.75, 9.0),  # ⌈2.5⌉ = 3 → (8 + 9 + 10) / 3
        (range(1, 11), 0.0, 5.5),  # the plain mean
        (range(1, 11), 1.0, 10.0),  # at least one value: the maximum
        ([4.0, 1.0, 2.0, 3.0], 0.5, 3.5),  # unsorted input
        ([math.nan, 1.0, 2.0, 3.0, math.nan], 0.5, 2.5),  # n = 3, ⌈1.5⌉ = 2
        ([0.3], 0.9, 0.3),
        ([1.0, math.inf], 0.5, math.inf),
    ],
)
def test_cvar_by_hand(values, alpha, expected):
    assert cvar(values, alpha) == expected


@pytest.mark.parametrize("values", [[], [math.nan, math.nan], np.array([])])
def test_cvar_of_nothing_is_nan(values):
    assert math.isnan(cvar(values))


def test_cvar_rejects_bad_alpha():
    with pytest.raises(ValueError, match="alpha"):
        cvar([1.0], 1.5)


def _row(cell: dict, index: int, status: str, **metrics: float) -> dict:
    """A row of ROW_KEYS with every metric NaN but those given."""
    row = dict.fromkeys(ROW_KEYS)
    row |= cell | {"index": index, "status": status, "steps": 10, "wall_time": 0.1}
    row |= {m: math.nan for m in METRICS} | metrics
    row["cell"] = "|".join(str(cell[k]) for k in CELL_KEYS)
    return row


CELL_A = {
    "scenario": "open-field",
    "plan": "tracker",
    "filter": "perfect",
    "mismatch": "mass_scale",
    "distribution": "uniform",
    "magnitude": 10.0,
}
CELL_B = CELL_A | {"magnitude": 2.0}


@pytest.fixture
def rows():
    return [
        _row(CELL_A, 0, "ok", success=1.0, collided=0.0, final_error=0.5, time_to_goal=2.0),
        _row(CELL_B, 0, "ok", success=1.0, collided=0.0, final_error=0.1, time_to_goal=1.0),
        _row(CELL_A, 1, "ok", success=1.0, collided=0.0, final_error=0.8, time_to_goal=3.0),
        _row(CELL_A, 2, "failed", success=0.0, collided=1.0, final_error=3.0),
        _row(CELL_A, 3, "error"),  # every metric NaN
    ]


def test_summarize_by_hand(rows):
    b, a = summarize(rows)  # sorted by magnitude as a number: 2 before 10
    assert (a["magnitude"], b["magnitude"]) == (10.0, 2.0)
    assert a["cell"] == "open-field|tracker|perfect|mass_scale|uniform|10.0"
    assert {k: a[k] for k in CELL_KEYS} == CELL_A
    assert (a["n"], a["successes"], a["success_rate"]) == (4, 2, 0.5)
    assert (a["success_low"], a["success_high"]) == pytest.approx((0.1500, 0.8500), abs=1e-4)
    assert (a["collisions"], a["collision_rate"]) == (1, 0.25)
    assert [a[f"n_{s}"] for s in STATUSES] == [2, 1, 0, 1]
    # final_error over its 3 non-NaN values 0.5, 0.8, 3.0 (linear quantiles)
    assert a["final_error_mean"] == pytest.approx(4.3 / 3)
    assert a["final_error_median"] == pytest.approx(0.8)
    assert a["final_error_q10"] == pytest.approx(0.5 + 0.2 * 0.3)
    assert a["final_error_q90"] == pytest.approx(0.8 + 0.8 * 2.2)
    assert a["final_error_cvar90"] == 3.0  # ⌈0.1·3⌉ = 1 worst value
    assert a["time_to_goal_mean"] == pytest.approx(2.5)
    # a metric with no value in the cell: NaN everywhere, and no RuntimeWarning (an error)
    for stat in ("mean", "median", "q10", "q90"):
        assert math.isnan(a[f"tracking_error_{stat}"])
    assert (b["n"], b["successes"], b["success_high"]) == (1, 1, 1.0)
    assert b["final_error_cvar90"] == pytest.approx(0.1)


def test_summarize_has_every_statistic_of_every_metric(rows):
    (summary, _) = summarize(rows)
    for metric in METRICS:
        for stat in ("mean", "median", "q10", "q90"):
            assert f"{metric}_{stat}" in summary


def test_summarize_of_nothing():
    assert summarize([]) == []
