"""Footprints of several campaigns side by side: open loop against guided, with and without
navigation error.

:func:`compare_footprints` takes campaign folders read back (:func:`load_campaign`) and the
two footprint columns, and gives each campaign's counted samples, their mean and standard
deviation per column, and the ratio of each standard deviation to the first campaign's with
its 99 % confidence interval. The interval is the F distribution's for the ratio of two
normal samples' variances (``(s_k / s_0)^2 / (sigma_k / sigma_0)^2 ~ F(n_k - 1, n_0 - 1)``):
an interval that excludes 1 says the footprints differ in that column beyond sampling noise.
:meth:`FootprintComparison.figure` overlays the samples and their 2-sigma ellipses.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from ..errors import CampaignError, OutputError
from ..files import save_figure
from .footprint import Ellipse, footprint_ellipses
from .plots import _check_target, _label, _pyplot, _select
from .report import _footprint, counted_status
from .storage import CampaignData

__all__ = ["CONFIDENCE", "FootprintComparison", "compare_footprints"]

#: The confidence of the intervals of the standard-deviation ratios.
CONFIDENCE = 0.99


@dataclass(frozen=True)
class FootprintComparison:
    """Footprint statistics of campaigns, the first the reference of the ratios.

    Attributes
    ----------
    names, units : tuple of two str
        The footprint columns and their units.
    labels : tuple of str
        One per campaign.
    points : tuple of numpy.ndarray
        Each campaign's counted samples, (n_k, 2).
    mean, std : numpy.ndarray, shape (k, 2)
        Per campaign and column (``std`` with ``ddof = 1``).
    ratio, low, high : numpy.ndarray, shape (k, 2)
        ``std / std[0]`` and its :data:`CONFIDENCE` interval (1 and 1 for the first).
    """

    names: tuple[str, str]
    units: tuple[str, str]
    labels: tuple[str, ...]
    points: tuple[np.ndarray, ...]
    mean: np.ndarray
    std: np.ndarray
    ratio: np.ndarray
    low: np.ndarray
    high: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the columns, then one entry per campaign."""
        rows = [
            {"label": label, "n_samples": int(len(pts)),
             **{name: {"mean": float(self.mean[k, j]), "std": float(self.std[k, j]),
                       "std_ratio": float(self.ratio[k, j]),
                       "std_ratio_interval": [float(self.low[k, j]), float(self.high[k, j])]}
                for j, name in enumerate(self.names)}}
            for k, (label, pts) in enumerate(zip(self.labels, self.points, strict=True))
        ]  # fmt: skip
        return {"footprint": list(self.names), "units": list(self.units),
                "confidence": CONFIDENCE, "campaigns": rows}  # fmt: skip

    def to_text(self) -> str:
        """A table: per campaign, per column the mean, the std and its ratio to the first."""
        width = max(len("campaign"), *(len(label) for label in self.labels))
        head = f"  {'campaign':<{width}}  {'n':>6}"
        for name, unit in zip(self.names, self.units, strict=True):
            head += f"  {f'mean {name} [{unit}]':>16}  {f'std {name}':>11}  {'ratio':>6}"
            head += f"  {f'{100 * CONFIDENCE:g} % interval':>17}"
        lines = [f"footprints ({', '.join(self.names)}); std ratios against "
                 f"{self.labels[0]!r}, intervals for normal samples", head]  # fmt: skip
        for k, label in enumerate(self.labels):
            line = f"  {label:<{width}}  {len(self.points[k]):>6}"
            for j in range(2):
                interval = f"{self.low[k, j]:.3f}..{self.high[k, j]:.3f}" if k else "-"
                line += (f"  {self.mean[k, j]:>16.6g}  {self.std[k, j]:>11.5g}"
                         f"  {self.ratio[k, j]:>6.3f}  {interval:>17}")  # fmt: skip
            lines.append(line)
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.to_text()

    def ellipses(self, sigma: float = 2.0) -> tuple[Ellipse, ...]:
        """Each campaign's ``sigma`` ellipse of its samples."""
        return tuple(footprint_ellipses(pts, (sigma,), names=self.names)[0]
                     for pts in self.points)  # fmt: skip

    def figure(self, path: str | os.PathLike[str], *, title: str | None = None) -> Path:
        """Write the campaigns' samples and their 2-sigma ellipses, one colour each.

        Raises
        ------
        CampaignError
            An extension that is not an image format, or a file that cannot be written.
        """
        target = _check_target(path)
        _, ax = _pyplot().subplots(figsize=(7.0, 5.0))
        for k, (label, pts, e) in enumerate(zip(self.labels, self.points, self.ellipses(),
                                                strict=True)):  # fmt: skip
            ax.scatter(pts[:, 0], pts[:, 1], s=3, alpha=0.25, color=f"C{k}", linewidths=0)
            ring = e.points()
            ax.plot(ring[:, 0], ring[:, 1], color=f"C{k}", lw=1.8,
                    label=f"{label}: 2σ ellipse ({len(pts)} samples)")  # fmt: skip
        units = dict(zip(self.names, self.units, strict=True))
        ax.set_xlabel(_label(self.names[0], units))
        ax.set_ylabel(_label(self.names[1], units))
        ax.set_title(title or "Monte-Carlo footprints compared")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        try:
            return save_figure(ax.figure, target)  # type: ignore[arg-type]
        except OSError as exc:
            raise CampaignError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from exc


def compare_footprints(
    campaigns: Sequence[CampaignData],
    labels: Sequence[str] | None = None,
    footprint: tuple[str, str] | None = None,
) -> FootprintComparison:
    """The footprints of ``campaigns`` side by side (see the module docstring).

    Parameters
    ----------
    campaigns : sequence of CampaignData
        Two or more campaigns; the first is the reference of the ratios.
    labels : sequence of str, optional
        One per campaign (the command line gives the folders' names); by default
        ``campaign 1, 2, ...``.
    footprint : tuple of two str, optional
        The columns; by default the first campaign's ``[report] footprint``.

    Raises
    ------
    CampaignError
        Fewer than two campaigns, labels that do not match them, no footprint columns, a
        campaign without them or with fewer than two counted samples.
    """
    if len(campaigns) < 2:
        raise CampaignError(f"a comparison needs two campaigns or more, got {len(campaigns)}")
    if labels is None:
        labels = [f"campaign {k + 1}" for k in range(len(campaigns))]
    if len(labels) != len(campaigns):
        raise CampaignError(f"{len(labels)} labels for {len(campaigns)} campaigns: give one "
                            "per campaign")  # fmt: skip
    pair = _footprint(campaigns[0], footprint)
    if pair is None:
        raise CampaignError("the comparison needs two footprint columns: give --footprint "
                            "X,Y (or footprint = [X, Y] in the first spec's [report])")  # fmt: skip
    points = []
    for label, data in zip(labels, campaigns, strict=True):
        status = np.where(data.status == counted_status(data), 0, 1)
        try:
            cols = _select(data.columns, pair, status)
        except (CampaignError, OutputError) as exc:
            raise CampaignError(f"campaign {label!r}: {exc}") from None
        if len(cols[pair[0]]) < 2:
            raise CampaignError(f"campaign {label!r} has {len(cols[pair[0]])} counted samples: "
                                "a standard deviation needs two")  # fmt: skip
        points.append(np.column_stack([cols[pair[0]], cols[pair[1]]]))
    n = np.array([len(p) for p in points], dtype=float)
    mean = np.array([p.mean(axis=0) for p in points])
    std = np.array([p.std(axis=0, ddof=1) for p in points])
    ratio = std / std[0]
    tail = (1 - CONFIDENCE) / 2
    # (s_k/s_0)^2 / (sigma_k/sigma_0)^2 ~ F(n_k - 1, n_0 - 1): invert for sigma_k/sigma_0
    upper_q = stats.f.ppf(1 - tail, n[:, None] - 1, n[0] - 1)
    lower_q = stats.f.ppf(tail, n[:, None] - 1, n[0] - 1)
    low, high = ratio / np.sqrt(upper_q), ratio / np.sqrt(lower_q)
    low[0], high[0] = 1.0, 1.0
    units = campaigns[0].units
    return FootprintComparison(pair, (units.get(pair[0], "-") or "-", units.get(pair[1], "-")
                                      or "-"), tuple(labels), tuple(points), mean, std, ratio,
                               low, high)  # fmt: skip
