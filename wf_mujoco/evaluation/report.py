"""Reports of a suite: robustness curves, metric box plots, Markdown/HTML summaries, OMPL logs.

Figures are built on :class:`matplotlib.figure.Figure` directly (no pyplot state), as in
:mod:`wf_mujoco.render.figures`. The OMPL benchmark log is the text format that OMPL's
``Benchmark::saveResultsToStream`` writes and ``ompl_benchmark_statistics.py`` (hence
Planner Arena) reads, with each cell of the suite standing in for a planner.
"""

from __future__ import annotations

import base64
import datetime
import html
import math
import re
import urllib.parse
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from wf_mujoco.evaluation.records import CELL_KEYS, METRICS, STATUSES
from wf_mujoco.evaluation.stats import summarize, wilson_interval
from wf_mujoco.paths import inside, safe_name
from wf_mujoco.planning.ompl_log import (
    experiment_properties,
    log_header,
    planner_block,
    save_log,
)
from wf_mujoco.render.figures import save_figure

BOX_METRICS = ("final_error", "time_to_goal", "tracking_error")
"""The metrics :func:`write_report` draws box plots of."""

UNITS = {
    "time_to_goal": "s",
    "path_length": "m",
    "tracking_error": "m",
    "estimation_error": "m",
}

TABLE_HEADER = (
    "scenario",
    "plan",
    "filter",
    "mismatch",
    "ε",
    "n",
    "success rate [Wilson 95 % CI]",
    "collision rate",
    "median final error",
    "CVaR0.9 final error",
    "mean time to goal [s]",
)
"""The columns of the cell table of ``summary.md`` and ``summary.html``."""


# --- figures ---------------------------------------------------------------------------


def robustness_curves(summary: Sequence[Mapping], *, metric: str = "success") -> list[Figure]:
    """Figures of a metric against the mismatch magnitude ε, one per (scenario, mismatch).

    One line per plan (``plan/filter`` when the figure holds several filters). For
    ``success`` and ``collided`` the line is the rate with its shaded Wilson 95 % band;
    for any other metric of ``METRICS`` it is the median with a shaded q10–q90 band.
    A mismatch sampled from several distributions gets one figure per distribution.

    Args:
        summary: cell summaries, as :func:`wf_mujoco.evaluation.stats.summarize` returns.
    """
    return [fig for _, fig in _curve_figures(summary, metric)]


def _curve_figures(summary: Sequence[Mapping], metric: str) -> list[tuple[tuple, Figure]]:
    """(scenario, mismatch, distribution) → figure pairs of :func:`robustness_curves`."""
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; known metrics: {', '.join(METRICS)}")
    groups: dict[tuple, list[Mapping]] = {}
    for s in summary:
        groups.setdefault((s["scenario"], s["mismatch"], s["distribution"]), []).append(s)
    figures = []
    for key in sorted(groups, key=lambda k: tuple(map(str, k))):
        figures.append((key, _curve_figure(key, groups[key], metric)))
    return figures


def _curve_figure(key: tuple, cells: Sequence[Mapping], metric: str) -> Figure:
    """One robustness-curve figure of the cells of one (scenario, mismatch, distribution)."""
    scenario, mismatch, distribution = key
    fig = Figure(figsize=(6.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    filters = {c["filter"] for c in cells}
    series: dict[tuple, list[Mapping]] = {}
    for c in cells:
        series.setdefault((c["plan"], c["filter"]), []).append(c)
    for (plan, filt), points in sorted(series.items(), key=lambda kv: tuple(map(str, kv[0]))):
        points = sorted(points, key=lambda c: float(c["magnitude"]))
        eps = np.array([float(c["magnitude"]) for c in points])
        y, low, high = _curve_values(points, metric)
        label = f"{plan}/{filt}" if len(filters) > 1 else str(plan)
        (line,) = ax.plot(eps, y, "o-", lw=1.5, ms=4, label=label)
        ax.fill_between(eps, low, high, color=line.get_color(), alpha=0.2, lw=0)
    ax.set_xlabel(f"mismatch magnitude ε ({mismatch}, {distribution})")
    if metric in ("success", "collided"):
        ax.set_ylabel("success rate" if metric == "success" else "collision rate")
        ax.set_ylim(0.0, 1.0)
    else:
        ax.set_ylabel(_metric_label(metric) + " (median, q10–q90)")
    ax.set_title(f"{scenario}", fontsize=10)
    ax.grid(True, color="0.9")
    ax.legend(fontsize=8)
    return fig


def _curve_values(points: Sequence[Mapping], metric: str) -> tuple[np.ndarray, ...]:
    """The line and the band edges of one curve, each shape (len(points),)."""
    if metric == "success":
        cols = ("success_rate", "success_low", "success_high")
        return tuple(np.array([float(c[k]) for c in points]) for k in cols)
    if metric == "collided":
        rate = np.array([float(c["collision_rate"]) for c in points])
        bands = [wilson_interval(c["collisions"], c["n"]) for c in points]
        return rate, np.array([b[0] for b in bands]), np.array([b[1] for b in bands])
    cols = (f"{metric}_median", f"{metric}_q10", f"{metric}_q90")
    return tuple(np.array([float(c[k]) for c in points]) for k in cols)


def box_plots(rows: Sequence[Mapping], metric: str, *, scenario: str | None = None) -> Figure:
    """A figure of the distribution of ``metric`` per (plan, magnitude) in one scenario.

    Boxes are grouped by magnitude along x (labelled with the mismatch when the scenario
    has several), one colour per plan (``plan/filter`` when there are several filters).
    NaN values are left out; a group with none gets no box.

    Args:
        rows: rollout rows; those of other scenarios than ``scenario`` are ignored.
        scenario: which scenario to draw; may be omitted when ``rows`` hold only one.
    """
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; known metrics: {', '.join(METRICS)}")
    scenarios = sorted({str(r["scenario"]) for r in rows})
    if scenario is None:
        if len(scenarios) != 1:
            raise ValueError(
                f"rows hold scenarios {', '.join(scenarios) or '(none)'}; pass scenario= one"
            )
        scenario = scenarios[0]
    rows = [r for r in rows if str(r["scenario"]) == scenario]
    if not rows:
        raise ValueError(f"no rows of scenario {scenario!r}; known: {', '.join(scenarios)}")

    def category(r: Mapping) -> tuple:
        return r["mismatch"], r["distribution"], float(r["magnitude"])

    categories = sorted({category(r) for r in rows}, key=lambda c: (str(c[0]), str(c[1]), c[2]))
    series = sorted({(r["plan"], r["filter"]) for r in rows}, key=lambda s: tuple(map(str, s)))
    several_filters = len({f for _, f in series}) > 1
    several_mismatches = len({c[:2] for c in categories}) > 1
    width = 0.8 / len(series)

    fig = Figure(figsize=(max(6.0, 0.5 * len(categories) * len(series) + 2), 4.0))
    fig.set_layout_engine("constrained")
    ax = fig.add_subplot()
    colours = [f"C{i % 10}" for i in range(len(series))]
    for j, (plan, filt) in enumerate(series):
        data, positions = [], []
        for i, cat in enumerate(categories):
            values = np.array(
                [
                    _float(r.get(metric))
                    for r in rows
                    if (r["plan"], r["filter"]) == (plan, filt) and category(r) == cat
                ],
                dtype=float,
            )
            values = values[~np.isnan(values)]
            if values.size:
                data.append(values)
                positions.append(i + (j - (len(series) - 1) / 2) * width)
        if data:
            ax.boxplot(
                data,
                positions=positions,
                widths=0.85 * width,
                patch_artist=True,
                manage_ticks=False,
                boxprops={"facecolor": colours[j], "alpha": 0.6},
                medianprops={"color": "k"},
                flierprops={"markersize": 3},
            )
    if metric == "final_error":
        ax.axhline(1.0, color="0.4", ls=":", lw=1.0)  # the goal region's boundary
    ax.set_xticks(range(len(categories)))
    ax.set_xticklabels(
        [f"{m} ε={e:g}" if several_mismatches else f"ε={e:g}" for m, _, e in categories],
        rotation=30 if several_mismatches else 0,
    )
    ax.set_xlim(-0.6, len(categories) - 0.4)
    mismatch = "" if several_mismatches else f" ({categories[0][0]}, {categories[0][1]})"
    ax.set_xlabel(f"mismatch magnitude ε{mismatch}")
    ax.set_ylabel(_metric_label(metric))
    ax.set_title(f"{scenario}: {metric.replace('_', ' ')}", fontsize=10)
    ax.yaxis.grid(True, color="0.9")
    handles = [
        Patch(facecolor=c, alpha=0.6, label=f"{p}/{f}" if several_filters else str(p))
        for (p, f), c in zip(series, colours, strict=True)
    ]
    ax.legend(handles=handles, fontsize=8)
    return fig


def _metric_label(metric: str) -> str:
    """An axis label of a metric, with its unit."""
    if metric == "final_error":
        return "final error (goal-normalised, ≤ 1 inside)"
    unit = UNITS.get(metric)
    return metric.replace("_", " ") + (f" [{unit}]" if unit else "")


# --- summaries -------------------------------------------------------------------------


def write_report(
    rows: Iterable[Mapping],
    out_dir: str | Path,
    *,
    suite_name: str,
    spec_text: str | None = None,
    videos: dict[str, str] | None = None,
) -> dict[str, Path]:
    """Write a suite's figures, ``summary.md`` and a self-contained ``summary.html``.

    Files: ``curves_<scenario>_<mismatch>.png`` (success rate against ε, see
    :func:`robustness_curves`; ``_<distribution>`` is appended when a mismatch has
    several), ``box_<metric>_<scenario>.png`` for each of :data:`BOX_METRICS` that has a
    value in the scenario, and the two summaries: the cell table, the figures, the
    ``videos`` (label → link, relative to ``out_dir`` or an http(s) URL), error reasons
    and the suite's specification ``spec_text``. The HTML embeds its images, so it can
    be moved alone.

    Names and labels come from suite specs and databases, which are untrusted: each
    name part is made a file name by :func:`wf_mujoco.paths.safe_name` and every file is
    checked to land inside ``out_dir``; labels are escaped in both summaries (HTML
    characters, and Markdown's in ``summary.md``), and a link that is neither relative
    nor http(s) is shown as text.

    Returns:
        file name → path of every file written.
    """
    rows = list(rows)
    if not rows:
        raise ValueError("no rows to report; run the suite (or load its results) first")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = summarize(rows)
    written: dict[str, Path] = {}

    curve_figures = _curve_figures(summary, "success")
    per_mismatch: dict[tuple, int] = {}
    for scenario, mismatch, _ in (k for k, _ in curve_figures):
        per_mismatch[scenario, mismatch] = per_mismatch.get((scenario, mismatch), 0) + 1
    curves = []
    for (scenario, mismatch, distribution), fig in curve_figures:
        parts = [scenario, mismatch] + (
            [distribution] if per_mismatch[scenario, mismatch] > 1 else []
        )
        name = "curves_" + "_".join(safe_name(p) for p in parts) + ".png"
        written[name] = save_figure(fig, inside(out_dir, name))
        curves.append((f"{scenario}: success rate against ε ({mismatch}, {distribution})", name))

    boxes = []
    for scenario in sorted({str(r["scenario"]) for r in rows}):
        mine = [r for r in rows if str(r["scenario"]) == scenario]
        for metric in BOX_METRICS:
            if all(math.isnan(_float(r.get(metric))) for r in mine):
                continue
            name = f"box_{safe_name(metric)}_{safe_name(scenario)}.png"
            written[name] = save_figure(box_plots(mine, metric), inside(out_dir, name))
            boxes.append((f"{scenario}: {metric.replace('_', ' ')}", name))

    content = _Content(suite_name, rows, summary, curves, boxes, videos or {}, spec_text)
    written["summary.md"] = inside(out_dir, "summary.md")
    written["summary.md"].write_text(content.markdown(), encoding="utf-8")
    written["summary.html"] = inside(out_dir, "summary.html")
    written["summary.html"].write_text(content.html(out_dir), encoding="utf-8")
    return written


class _Content:
    """What the two summaries say, rendered as Markdown or HTML."""

    def __init__(
        self,
        suite_name: str,
        rows: Sequence[Mapping],
        summary: Sequence[Mapping],
        curves: Sequence[tuple[str, str]],
        boxes: Sequence[tuple[str, str]],
        videos: Mapping[str, str],
        spec_text: str | None,
    ):
        self.suite_name = suite_name
        self.summary = summary
        self.curves, self.boxes = curves, boxes
        self.videos = videos
        self.spec_text = spec_text
        counts = {s: sum(r.get("status") == s for r in rows) for s in STATUSES}
        self.overview = (
            f"{len(rows)} rollouts in {len(summary)} cells; statuses: "
            + ", ".join(f"{s} {c}" for s, c in counts.items())
            + "."
        )
        reasons: dict[tuple[str, str], int] = {}
        for r in rows:
            if r.get("status") == "error":
                key = (str(r.get("cell")), str(r.get("reason")))
                reasons[key] = reasons.get(key, 0) + 1
        self.errors = [f"{cell}: {reason} (×{k})" for (cell, reason), k in sorted(reasons.items())]
        self.table = [_table_row(s) for s in summary]
        self.title = f"Robustness report: {suite_name}"

    def markdown(self) -> str:
        """The summary as Markdown; images and videos are linked relative to the file."""

        md = md_escape
        lines = [f"# {md(self.title)}", "", f"Suite **{md(self.suite_name)}**: {md(self.overview)}"]
        lines += [""]
        lines += ["## Cells", "", "| " + " | ".join(TABLE_HEADER) + " |"]
        lines += ["|" + "|".join("---" for _ in TABLE_HEADER) + "|"]
        lines += ["| " + " | ".join(map(_md_cell, row)) + " |" for row in self.table]
        for heading, images in (("Robustness curves", self.curves), ("Distributions", self.boxes)):
            if images:
                lines += ["", f"## {heading}", ""]
                lines += [f"![{md(alt)}]({_href(name)})\n" for alt, name in images]
        if self.videos:
            lines += ["", "## Videos", ""]
            lines += [
                f"- [{md(label)}]({_href(link)})" if _href(link) else f"- {md(label)}: {md(link)}"
                for label, link in self.videos.items()
            ]
        if self.errors:
            lines += ["", "## Errors", ""] + [f"- {md(e)}" for e in self.errors]
        if self.spec_text:
            fence = "```"
            while fence in self.spec_text:
                fence += "`"
            lines += ["", "## Suite specification", "", fence, self.spec_text.rstrip(), fence]
        return "\n".join(lines) + "\n"

    def html(self, out_dir: Path) -> str:
        """The summary as one HTML page with its images inlined as data URIs."""
        e = html.escape
        parts = [
            "<!DOCTYPE html>",
            '<html lang="en">',
            "<head>",
            '<meta charset="utf-8">',
            f"<title>{e(self.title)}</title>",
            "<style>body{font-family:sans-serif;margin:2em;max-width:80em}"
            "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:.2em .5em}"
            "th{background:#eee}td{text-align:right}td:nth-child(-n+4){text-align:left}"
            "img{max-width:100%}</style>",
            "</head>",
            "<body>",
            f"<h1>{e(self.title)}</h1>",
            f"<p>Suite <b>{e(self.suite_name)}</b>: {e(self.overview)}</p>",
            "<h2>Cells</h2>",
            "<table>",
            "<tr>" + "".join(f"<th>{e(h)}</th>" for h in TABLE_HEADER) + "</tr>",
        ]
        parts += ["<tr>" + "".join(f"<td>{e(v)}</td>" for v in row) + "</tr>" for row in self.table]
        parts.append("</table>")
        for heading, images in (("Robustness curves", self.curves), ("Distributions", self.boxes)):
            if images:
                parts.append(f"<h2>{e(heading)}</h2>")
                for alt, name in images:
                    data = base64.b64encode((out_dir / name).read_bytes()).decode("ascii")
                    parts.append(
                        f'<figure><img src="data:image/png;base64,{data}" alt="{e(alt)}">'
                        f"<figcaption>{e(alt)}</figcaption></figure>"
                    )
        if self.videos:
            parts += ["<h2>Videos</h2>", "<ul>"]
            parts += [
                f'<li><a href="{e(_href(link))}">{e(label)}</a></li>'
                if _href(link)
                else f"<li>{e(label)}: {e(link)}</li>"
                for label, link in self.videos.items()
            ]
            parts.append("</ul>")
        if self.errors:
            parts += ["<h2>Errors</h2>", "<ul>"] + [f"<li>{e(x)}</li>" for x in self.errors]
            parts.append("</ul>")
        if self.spec_text:
            parts += ["<h2>Suite specification</h2>", f"<pre>{e(self.spec_text.rstrip())}</pre>"]
        parts += ["</body>", "</html>"]
        return "\n".join(parts) + "\n"


def _table_row(s: Mapping) -> list[str]:
    """One row of the cell table, formatted."""
    rate = f"{s['success_rate']:.2f} [{s['success_low']:.2f}, {s['success_high']:.2f}]"
    return [
        str(s["scenario"]),
        str(s["plan"]),
        str(s["filter"]),
        str(s["mismatch"]),
        _fmt(s["magnitude"]),
        str(s["n"]),
        rate,
        f"{s['collision_rate']:.2f}",
        _fmt(s["final_error_median"]),
        _fmt(s["final_error_cvar90"]),
        _fmt(s["time_to_goal_mean"]),
    ]


def _fmt(value: object) -> str:
    """A number with 3 significant digits, ``–`` for NaN; anything else as text."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return str(value)
    return "–" if math.isnan(x) else f"{x:.3g}"


_MARKDOWN = re.compile(r"([\\`*_\[\]|#!~])")


def md_escape(text: object) -> str:
    """``text`` as literal Markdown inline text: one line, nothing it can start or inject.

    Whitespace runs (newlines too, which would end a table row) become one space, ``&``,
    ``<`` and ``>`` become HTML entities (no raw HTML reaches a renderer), and the
    characters Markdown gives a meaning (``\\ ` * _ [ ] | # ! ~``) are backslash-escaped.

    >>> md_escape("<img src=x onerror=alert(1)> | *a*")
    '&lt;img src=x onerror=alert(1)&gt; \\\\| \\\\*a\\\\*'
    """
    one_line = " ".join(str(text).split())
    return _MARKDOWN.sub(r"\\\1", html.escape(one_line, quote=False))


_NUMBERS = re.compile(r"(?:[0-9.,\[\] –+e-]|inf)*")


def _md_cell(text: str) -> str:
    """A cell of the Markdown table: numbers as formatted (``0.43 [0.16, 0.75]``), any
    other text escaped by :func:`md_escape`."""
    return text if _NUMBERS.fullmatch(text) else md_escape(text)


def _href(link: object) -> str:
    """``link`` percent-encoded for a Markdown or HTML link; empty when it is neither a
    relative path inside the report nor an http(s) URL (``javascript:``, ``file:``, ...)."""
    text = str(link)
    parts = urllib.parse.urlsplit(text)
    if parts.scheme or parts.netloc:
        if parts.scheme.lower() not in ("http", "https") or not parts.netloc:
            return ""
    elif text.startswith(("/", "\\")) or ".." in text.replace("\\", "/").split("/"):
        return ""
    return urllib.parse.quote(text, safe="/:@?=&#%+,;~")


def _float(value: object) -> float:
    """``value`` as a float; None → NaN."""
    return math.nan if value is None else float(value)  # type: ignore[arg-type]


# --- OMPL benchmark log ----------------------------------------------------------------

OMPL_RUN_PROPERTIES = (
    ("solved", "BOOLEAN"),
    ("time", "REAL"),
    ("status", "ENUM"),
    ("seed", "INTEGER"),
    ("success", "BOOLEAN"),
    ("collided", "BOOLEAN"),
    ("final_error", "REAL"),
    ("path_length", "REAL"),
    ("control_effort", "REAL"),
    ("steps", "INTEGER"),
)
"""The properties of each run (rollout) in the OMPL log, as ``(name, SQL type)``:
``solved`` and ``time`` are what Planner Arena's views average, ``seed`` is the
rollout's world seed (the rollout re-simulates from it), ``success`` the suite's name
for ``solved``."""


def write_ompl_benchmark_log(
    rows: Iterable[Mapping],
    path: str | Path,
    *,
    suite_name: str,
    experiment_info: Mapping[str, object] | None = None,
    setup: str | None = None,
    control_period: float | Mapping[str, float] | None = None,
    horizon: float | Mapping[str, float] | None = None,
    seed: int = 0,
    runs_per_planner: int | None = None,
    host: str | None = None,
    start_time: datetime.datetime | None = None,
    cpu: str | None = None,
) -> Path:
    """Write ``rows`` as an OMPL benchmark log, for ``ompl.tools.readBenchmarkLog``.

    Each cell (scenario, plan, filter, mismatch, distribution, magnitude) is a "planner"
    named ``plan[filter] eps=ε`` (prefixed with the scenario and suffixed with
    ``mismatch/distribution`` when the rows hold several), its cell fields are its common
    properties, and each rollout is a run with :data:`OMPL_RUN_PROPERTIES`; ``status`` is
    an enum over ``STATUSES``. ``solved`` is ``success``. ``time`` is the simulated time
    the rollout used, as OMPL records a run's time: ``time_to_goal`` when it reached the
    goal, else ``steps · control_period`` (the horizon for a time-out); a rollout with no
    recorded step (one that raised) is charged the whole ``horizon``. ``time`` is empty
    only where those are not given. NaN and infinite values are written empty (SQL NULL).

    Args:
        experiment_info: experiment properties (name → bool/int/float/str), which become
            columns of Planner Arena's experiments table; names are made SQL identifiers.
        setup: text of the experiment's setup block (e.g. the suite's specification);
            ``experiment_info`` as ``name = value`` lines when omitted.
        control_period: seconds per control: one for every row, or scenario → seconds.
        horizon: the longest a rollout may run [s], its budget: one, or scenario →
            seconds. The header's time limit is the largest; without ``horizon`` the
            longest ``time`` stands in for it.
        seed: the suite's seed, written as the experiment's random seed.
        runs_per_planner: the rollouts per cell; the most rows of a cell by default.
        host, start_time: where and when the suite ran; this machine and now by default.
        cpu: text of the CPU block (see :func:`wf_mujoco.planning.ompl_log.cpu_info`).
    """
    rows = list(rows)
    if not rows:
        raise ValueError("no rows to write; OMPL logs need at least one run")
    info = experiment_properties(experiment_info, hint=" (e.g. suite_seed)")
    cells: dict[tuple, list[Mapping]] = {}
    for row in rows:
        cells.setdefault(tuple(row[k] for k in CELL_KEYS), []).append(row)
    keys = sorted(cells, key=lambda k: (*map(str, k[:5]), float(k[5])))
    several_scenarios = len({k[0] for k in keys}) > 1
    several_mismatches = len({(k[0], k[3], k[4]) for k in keys}) > len({k[0] for k in keys})
    runs = [
        _ompl_run(r, _of(control_period, r["scenario"]), _of(horizon, r["scenario"])) for r in rows
    ]
    limits = [_of(horizon, s) for s in {r["scenario"] for r in rows}]
    if any(t is not None for t in limits):
        time_limit = max(t for t in limits if t is not None)
    else:  # the longest rollout stands in for the budget
        time_limit = max((t for t in (run[1] for run in runs) if t is not None), default=0.0)
    out = log_header(
        suite_name,
        info,
        statuses=STATUSES,
        planners=len(keys),
        runs_per_planner=runs_per_planner or max(len(v) for v in cells.values()),
        time_limit=time_limit,
        total_time=float(np.nansum([_float(r.get("wall_time")) for r in rows])),
        seed=seed,
        setup=setup,
        host=host,
        start_time=start_time,
        cpu=cpu,
    )
    index = {id(r): i for i, r in enumerate(rows)}
    for key in keys:
        scenario, plan, filt, mismatch, distribution, magnitude = key
        name = f"{plan}[{filt}] eps={float(magnitude):g}"
        if several_scenarios:
            name = f"{scenario} {name}"
        if several_mismatches:
            name = f"{name} {mismatch}/{distribution}"
        common = dict(zip(CELL_KEYS, key, strict=True))
        values = [runs[index[id(row)]] for row in cells[key]]
        out += planner_block(name.replace("\n", " "), common, OMPL_RUN_PROPERTIES, values)
    return save_log(path, out)


def _of(value: float | Mapping[str, float] | None, scenario: str) -> float | None:
    """``value`` for ``scenario``: the one number, its entry (None where it has none)."""
    if isinstance(value, Mapping):
        value = value.get(scenario)
    return None if value is None else float(value)


def _ompl_run(row: Mapping, control_period: float | None, horizon: float | None) -> list:
    """The values of :data:`OMPL_RUN_PROPERTIES` of one rollout (None for no value)."""
    success = _float(row.get("success")) == 1.0
    collided = _float(row.get("collided"))
    steps = row.get("steps")
    time: float | None = _float(row.get("time_to_goal"))
    if not success or not math.isfinite(time):
        if steps and control_period is not None:
            time = int(steps) * control_period
        else:
            time = horizon
    status = row.get("status")
    seed = row.get("seed")
    return [
        success,
        time,
        STATUSES.index(status) if status in STATUSES else None,
        None if seed is None else int(seed),
        success,
        None if math.isnan(collided) else collided == 1.0,
        _float(row.get("final_error")),
        _float(row.get("path_length")),
        _float(row.get("control_effort")),
        None if steps is None else int(steps),
    ]
