"""Rich display of a campaign summary in Jupyter (``Summary._repr_html_``).

The HTML holds what :meth:`~symdyn.montecarlo.stats.Summary.to_text` prints: the status
counts, the statistics per column with its unit (6 significant digits,
:func:`symdyn.html_tables.format_number`; ``-`` where a statistic is undefined) and the
footprint's ellipses when there are some. Every name and unit is escaped (:func:`html.escape`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from ..html_tables import html_block, html_table

if TYPE_CHECKING:
    from .stats import Summary

__all__ = ["summary_html"]


def _value(value: float) -> Any:
    return float(value) if math.isfinite(float(value)) else "-"


def _statistics(summary: Summary) -> str:
    heads = ["column", "unit", "mean", "std", "min", *(f"p{q:g}" for q in summary.percentiles),
             "max"]  # fmt: skip
    rows = [
        [name, summary.units[j] or "-",
         *(_value(v) for v in (summary.mean[j], summary.std[j], summary.min[j],
                               *summary.percentile_values[:, j], summary.max[j]))]
        for j, name in enumerate(summary.names)
    ]  # fmt: skip
    ok = next((n for c, n, _ in summary.statuses if c == summary.ok_code), "")
    caption = (f"statistics over the {summary.n_ok} samples with status {ok} "
               f"({summary.ok_code}); the others are counted, not averaged")  # fmt: skip
    return html_table(heads, rows, caption=caption)


def _footprint(summary: Summary) -> str:
    if summary.footprint is None or summary.footprint_names is None:
        return ""
    x, y = summary.footprint_names
    ux, uy = (summary.units[summary.names.index(n)] for n in (x, y))
    heads = ["sigma", "holds", f"+-{x}" + (f" [{ux}]" if ux else ""),
             f"+-{y}" + (f" [{uy}]" if uy else "")]  # fmt: skip
    rows = [[float(e.sigma), f"{100 * e.probability:.2f}%", *map(float, e.half_widths)]
            for e in summary.footprint]  # fmt: skip
    return html_table(heads, rows, caption=f"footprint ({x}, {y})")


def summary_html(summary: Summary) -> str:
    """The HTML of a campaign summary: status counts, statistics with units, footprint.

    Parameters
    ----------
    summary : Summary
        What :func:`~symdyn.montecarlo.stats.summarize` or
        :func:`~symdyn.montecarlo.report.campaign_summary` returns.

    Returns
    -------
    str
        A ``<div>`` of tables.

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn.montecarlo.stats import summarize
    >>> s = summarize({"h": np.array([1.0, 2.0, 3.0])}, np.zeros(3, np.int8), {0: "ok"},
    ...               units={"h": "m"})
    >>> "<td>h</td><td>m</td><td>2</td>" in summary_html(s)
    True
    """
    statuses = html_table(["status", "code", "count"],
                          [[name, code, count] for code, name, count in summary.statuses],
                          caption=f"{summary.n_samples} samples")  # fmt: skip
    parts = [statuses, _statistics(summary)]
    parts.append(_footprint(summary))  # "" without a footprint
    return html_block("Campaign summary", parts, kind="summary")
