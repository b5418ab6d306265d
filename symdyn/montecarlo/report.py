"""The report of a finished campaign: its statistics and its figure, from the campaign folder.

Which samples count: in a campaign with a terminal event, those that reached it (status
``event``); in one without, those that reached ``t_final`` (status ``no_event``). Every other
status (diverged, started past the event, rejected) is counted and listed, never averaged.
The status codes shown are those of the data files (:data:`~symdyn.montecarlo.STATUS`).

The status table comes first and never fails (:func:`status_table`, :func:`status_text`): a
report whose statistics cannot be computed still shows it. A footprint needs three counted
samples: with fewer, the report leaves it out and says why (``notes``); a group of
:func:`campaign_summaries` too small for it is refused (after the CLI's status table).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CampaignError
from .plots import report_figure
from .propagate import EVENT, NO_EVENT
from .stats import Summary, summarize
from .storage import CampaignData

__all__ = [
    "MAX_GROUPS",
    "CampaignReport",
    "campaign_figure",
    "campaign_report",
    "campaign_summaries",
    "campaign_summary",
    "counted_status",
    "status_table",
    "status_text",
]

#: A footprint's ellipses need this many counted samples at least.
FOOTPRINT_MIN = 3

#: At most this many distinct values in a column to group by (a discrete choice, not a range).
MAX_GROUPS = 32

_BOOKKEEPING = ("index", "status")


def counted_status(data: CampaignData) -> int:
    """The status code of the samples the statistics are over: ``event`` in a campaign with
    a terminal event, ``no_event`` in one without."""
    return EVENT if data.manifest["spec"].get("simulation", {}).get("event") else NO_EVENT


def status_table(data: CampaignData) -> tuple[tuple[int, str, int], ...]:
    """(code, name, count) of every status, by code, with the codes of the data files."""
    codes, counts = np.unique(data.status, return_counts=True)
    found = dict(zip(codes.tolist(), counts.tolist(), strict=True))
    names = data.status_names
    return tuple((code, names.get(code, f"status {code}"), int(found.get(code, 0)))
                 for code in sorted(set(names) | set(found)))  # fmt: skip


def status_text(data: CampaignData) -> str:
    """The status table as the report prints it (what it shows when nothing else can be)."""
    table = status_table(data)
    width = max(len("status"), *(len(name) for _, name, _ in table))
    lines = [f"{data.status.size} samples", f"  {'status':<{width}}  code  count"]
    lines += [f"  {name:<{width}}  {code:>4}  {k:>5}" for code, name, k in table]
    return "\n".join(lines)


def _footprint_note(data: CampaignData, pair: tuple[str, str] | None) -> str | None:
    """Why the footprint is left out, or None."""
    if pair is None:
        return None
    ok = counted_status(data)
    n_ok = int(np.count_nonzero(data.status == ok))
    if n_ok >= FOOTPRINT_MIN:
        return None
    name = data.status_names.get(ok, f"status {ok}")
    return (f"no footprint ({pair[0]}, {pair[1]}): it needs {FOOTPRINT_MIN} samples with status "
            f"{name}, and there {'is' if n_ok == 1 else 'are'} {n_ok}")  # fmt: skip


def _footprint(data: CampaignData, footprint: tuple[str, str] | None) -> tuple[str, str] | None:
    if footprint is None:
        chosen = data.manifest["spec"].get("report", {}).get("footprint")
        footprint = tuple(chosen) if chosen else None  # type: ignore[assignment]
    if footprint is not None:
        unknown = [c for c in footprint if c not in data.columns or c in _BOOKKEEPING]
        if unknown:
            shown = ", ".join(c for c in data.columns if c not in _BOOKKEEPING)
            raise CampaignError(
                f"no column {', '.join(map(repr, unknown))} for the footprint; columns: {shown}"
            )
    return footprint  # type: ignore[return-value]


def campaign_summary(data: CampaignData, footprint: tuple[str, str] | None = None) -> Summary:
    """The statistics of a campaign read by :func:`~symdyn.montecarlo.load_campaign`.

    Parameters
    ----------
    data : CampaignData
    footprint : (str, str), optional
        Two columns whose 1-, 2- and 3-sigma ellipses to include; default the spec's
        ``[report] footprint``, if it has one.

    Returns
    -------
    Summary
    """
    pair = _footprint(data, footprint)
    if _footprint_note(data, pair) is not None:
        pair = None  # too few samples for ellipses: CampaignReport.notes says so
    columns = {k: v for k, v in data.columns.items() if k not in _BOOKKEEPING}
    return summarize(columns, data.status, data.status_names, units=data.units, footprint=pair,
                     ok=counted_status(data))  # fmt: skip


def campaign_summaries(
    data: CampaignData, by: str, footprint: tuple[str, str] | None = None
) -> dict[float, Summary]:
    """The statistics of a campaign per value of a discrete column (e.g. ``"inputs.sigma"``).

    A footprint made of several clusters (one per bank angle, say) is poorly described by one
    Gaussian ellipse; grouped, each cluster gets its own.

    Parameters
    ----------
    data : CampaignData
    by : str
        A column with at most :data:`MAX_GROUPS` distinct values (a ``choice`` distribution).
    footprint : (str, str), optional
        As for :func:`campaign_summary`.

    Returns
    -------
    dict of float to Summary
        In increasing order of the value.

    Raises
    ------
    CampaignError
        An unknown column, or one with too many distinct values.
    """
    if by not in data.columns or by in _BOOKKEEPING:
        shown = ", ".join(c for c in data.columns if c not in _BOOKKEEPING)
        raise CampaignError(f"no column {by!r} to group by; columns: {shown}")
    values = np.unique(data.columns[by])
    if values.size > MAX_GROUPS:
        raise CampaignError(
            f"column {by!r} has {values.size} distinct values; group by a discrete column (a "
            f"choice distribution, at most {MAX_GROUPS} values)"
        )
    ok, pair = counted_status(data), _footprint(data, footprint)
    out: dict[float, Summary] = {}
    for value in values.tolist():
        rows = data.columns[by] == value
        columns = {k: v[rows] for k, v in data.columns.items() if k not in _BOOKKEEPING}
        # a group too small for its footprint is refused (after the CLI's status table)
        out[float(value)] = summarize(columns, data.status[rows], data.status_names,
                                      units=data.units, footprint=pair, ok=ok)  # fmt: skip
    return out


@dataclass(frozen=True, eq=False)
class CampaignReport:
    """The statistics of a campaign, and per value of a column if asked: what ``symdyn
    montecarlo report`` prints.

    Attributes
    ----------
    summary : Summary
        Over the whole campaign (:func:`campaign_summary`).
    by : str or None
        The column grouped by, if any.
    groups : mapping of float to Summary
        One summary per value of ``by``, in increasing order (:func:`campaign_summaries`);
        empty without ``by``.
    notes : tuple of str
        What the report leaves out and why (a footprint without enough samples).
    """

    summary: Summary
    by: str | None = None
    groups: Mapping[float, Summary] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def to_text(self) -> str:
        """The summary's text, then each group's under a ``== by = value (n samples) ==``
        heading."""
        parts = [self.summary.to_text(), *(f"\nnote: {note}" for note in self.notes)]
        parts += [f"\n== {self.by} = {value:.6g} ({part.n_samples} samples) ==\n{part.to_text()}"
                  for value, part in self.groups.items()]  # fmt: skip
        return "\n".join(parts)

    def __str__(self) -> str:
        return self.to_text()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the summary's :meth:`Summary.to_dict`, and with ``by`` a ``groups``
        entry ``{"by": column, "values": [{"value": v, "summary": {...}}, ...]}``."""
        report = self.summary.to_dict()
        report["notes"] = list(self.notes)
        if self.by is not None:
            report["groups"] = {"by": self.by, "values": [
                {"value": value, "summary": part.to_dict()} for value, part in self.groups.items()
            ]}  # fmt: skip
        return report


def campaign_report(
    data: CampaignData, footprint: tuple[str, str] | None = None, by: str | None = None
) -> CampaignReport:
    """The report of a campaign: its :func:`campaign_summary`, and with ``by`` its
    :func:`campaign_summaries` per value of that column.

    Raises
    ------
    CampaignError
        As :func:`campaign_summary` and :func:`campaign_summaries`.
    """
    summary = campaign_summary(data, footprint=footprint)
    groups = {} if by is None else campaign_summaries(data, by, footprint=footprint)
    note = _footprint_note(data, _footprint(data, footprint))
    return CampaignReport(summary, by, groups, notes=() if note is None else (note,))


def campaign_figure(
    data: CampaignData, path: str | os.PathLike[str], footprint: tuple[str, str] | None = None
) -> Path:
    """Write the footprint and the histograms of the end state of a campaign to ``path``.

    Raises
    ------
    CampaignError
        No footprint columns (neither given nor in the spec), or an unwritable path.
    """
    pair = _footprint(data, footprint)
    if pair is None:
        raise CampaignError(
            "the figure needs two footprint columns: give --footprint X,Y (or footprint = "
            "[X, Y] in the spec's [report] table)"
        )
    # the plots draw the status-0 samples: 0 for a counted sample, 1 for the others
    status = np.where(data.status == counted_status(data), 0, 1).astype(np.int8)
    states = [c["name"] for c in data.manifest["columns"]
              if c["description"].startswith("at the end")]  # fmt: skip
    # a column constant to rounding (h fixed by the event) is drawn as its value, not binned
    return report_figure(
        {k: v for k, v in data.columns.items() if k not in _BOOKKEEPING}, path,
        status=status, footprint=pair, histograms=["t_end", *states], units=data.units,
        title=f"Monte-Carlo campaign: {data.manifest['model']['name']}",
    )  # fmt: skip
