"""Statistics of a suite's rollouts: success intervals, tail risk, per-cell summaries.

Every statistic ignores NaN (a metric that does not apply to a rollout) and returns NaN,
without a warning, when no value is left.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
from scipy.stats import norm

from wf_mujoco.evaluation.records import CELL_KEYS, METRICS, STATUSES, cell_key

QUANTILES = {"q10": 0.1, "q90": 0.9}
"""The quantiles :func:`summarize` reports for every metric, by column suffix."""


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion ``successes / n``.

    ``(p̂ + z²/2n ± z √(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n)`` with ``z`` the two-sided
    normal quantile of ``confidence``; ``(0, 1)`` when ``n == 0`` (nothing is known).
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}; use e.g. 0.95")
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got successes={successes}, n={n}")
    if n == 0:
        return 0.0, 1.0
    z = float(norm.ppf(0.5 + confidence / 2.0))
    p = successes / n
    z2n = z * z / n
    centre = (p + z2n / 2.0) / (1.0 + z2n)
    half = z / (1.0 + z2n) * math.sqrt(p * (1.0 - p) / n + z2n / (4.0 * n))
    # the bounds at 0/n and n/n are exactly 0 and 1; rounding would leave 1e-17 off
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


def cvar(values: Iterable[float], alpha: float = 0.9) -> float:
    """Conditional value at risk of the upper tail: the mean of the worst ``1 − alpha``.

    For a finite sample of ``n`` non-NaN values it is the mean of the ``⌈(1 − alpha)·n⌉``
    largest ones (at least one, so ``alpha = 1`` gives the maximum). NaN are dropped; no
    value left gives NaN.
    """
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must lie in [0, 1], got {alpha}; use e.g. 0.9")
    x = _finite_or_inf(values)
    if x.size == 0:
        return math.nan
    # round first: (1 − 0.7)·10 is 3.0000000000000004 in floating point, not 3
    k = max(1, math.ceil(round((1.0 - alpha) * x.size, 9)))
    return float(np.mean(np.sort(x)[-k:]))


def summarize(rows: Iterable[Mapping]) -> list[dict]:
    """One summary dict per cell of ``rows`` (grouped by ``CELL_KEYS``), sorted by cell.

    Keys: ``cell`` and the ``CELL_KEYS``; ``n`` (every rollout, errors included),
    ``successes``, ``success_rate``, ``success_low`` / ``success_high`` (Wilson 95 %),
    ``collisions``, ``collision_rate``, ``n_<status>`` for each status; for every metric ``m`` of
    ``METRICS``: ``m_mean``, ``m_median``, ``m_q10``, ``m_q90``; and
    ``final_error_cvar90`` (:func:`cvar` at 0.9). A rollout whose ``success`` is NaN
    counts as not successful.
    """
    cells: dict[tuple, list[Mapping]] = {}
    for row in rows:
        cells.setdefault(tuple(row[k] for k in CELL_KEYS), []).append(row)
    return [_summarize_cell(cells[key]) for key in sorted(cells, key=_cell_order)]


def _summarize_cell(rows: Sequence[Mapping]) -> dict:
    """The summary dict of the rows of one cell."""
    first = rows[0]
    n = len(rows)
    success = _column(rows, "success")
    successes = int(np.sum(success == 1.0))
    low, high = wilson_interval(successes, n)
    collisions = int(np.sum(_column(rows, "collided") == 1.0))
    out: dict = {"cell": cell_key(first), **{k: first[k] for k in CELL_KEYS}}
    out |= {
        "n": n,
        "successes": successes,
        "success_rate": successes / n,
        "success_low": low,
        "success_high": high,
        "collisions": collisions,
        "collision_rate": collisions / n,
    }
    out |= {f"n_{s}": sum(r.get("status") == s for r in rows) for s in STATUSES}
    for metric in METRICS:
        x = _finite_or_inf(_column(rows, metric))
        empty = x.size == 0
        out[f"{metric}_mean"] = math.nan if empty else float(np.mean(x))
        out[f"{metric}_median"] = math.nan if empty else float(np.median(x))
        for suffix, q in QUANTILES.items():
            out[f"{metric}_{suffix}"] = math.nan if empty else float(np.quantile(x, q))
    out["final_error_cvar90"] = cvar(_column(rows, "final_error"), 0.9)
    return out


def _column(rows: Sequence[Mapping], key: str) -> np.ndarray:
    """The float column ``key`` of ``rows``, shape (len(rows),); missing or None → NaN."""
    return np.array([math.nan if r.get(key) is None else float(r[key]) for r in rows], dtype=float)


def _finite_or_inf(values: Iterable[float]) -> np.ndarray:
    """``values`` as a 1-D float array with the NaN removed (infinities kept)."""
    x = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, dtype=float)
    x = x.ravel()
    return x[~np.isnan(x)]


def _cell_order(key: tuple) -> tuple:
    """A sort key of a cell tuple: names as strings, the magnitude as a number."""
    return tuple(
        _number(v) if name == "magnitude" else (0.0, str(v))
        for name, v in zip(CELL_KEYS, key, strict=True)
    )


def _number(value: object) -> tuple[float, str]:
    """A sort key that orders numbers numerically and anything else after them by text."""
    try:
        return float(value), ""  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.inf, str(value)
