"""Rich display of a trajectory in Jupyter: an HTML and a Markdown summary.

``Trajectory._repr_html_`` and ``_repr_markdown_`` delegate here. Both show the run (model,
method, dt, steps, time range, f evaluations, runs), its notes, and the final state with units
(one column per run for a batch, the first :data:`MAX_RUNS` of them). No plot: a notebook
calls :meth:`~symdyn.simulation.trajectory.Trajectory.plot` for one. Every name, unit and note
is escaped (:func:`html.escape`); numbers have 6 significant digits
(:func:`symdyn.html_tables.format_number`).
"""

from __future__ import annotations

import html
from typing import TYPE_CHECKING, Any

import numpy as np

from ..html_tables import Html, format_number, html_block, html_cell, html_table

if TYPE_CHECKING:
    from .trajectory import Trajectory

__all__ = ["MAX_RUNS", "trajectory_html", "trajectory_markdown"]

#: The most runs of a batch whose final states are shown.
MAX_RUNS: int = 8


def _facts(traj: Trajectory) -> list[tuple[str, Any]]:
    facts: list[tuple[str, Any]] = [("model", traj.model), ("method", traj.method),
                                    ("dt", f"{format_number(traj.dt)} s"),
                                    ("steps", traj.n_steps),
                                    ("t", f"{format_number(float(traj.t[0]))} .. "
                                          f"{format_number(float(traj.t[-1]))} s"),
                                    ("f evaluations", traj.n_evals)]  # fmt: skip
    if traj.is_batch:
        facts.append(("runs", traj.batch_size))
    return facts


def _final(traj: Trajectory) -> tuple[list[str], list[list[Any]]]:
    """The final-state table: headers and rows (name, unit, value per shown run)."""
    final = np.atleast_2d(traj.x_final)[:MAX_RUNS]  # (runs shown, n)
    runs = [f"run {r}" for r in range(final.shape[0])] if traj.is_batch else ["final"]
    if traj.batch_size > MAX_RUNS:
        runs[-1] += f" (of {traj.batch_size})"
    rows = [[name, unit or "-", *final[:, j].tolist()]
            for j, (name, unit) in enumerate(zip(traj.state_names, traj.state_units))]  # fmt: skip
    return ["state", "unit", *runs], rows


def trajectory_html(traj: Trajectory) -> str:
    """The HTML summary of a trajectory (``Trajectory._repr_html_``).

    Parameters
    ----------
    traj : Trajectory

    Returns
    -------
    str
        A ``<div>``: a table of the run's facts, the notes as a list, the final states.

    Examples
    --------
    >>> from symdyn.simulation.trajectory import Trajectory
    >>> tr = Trajectory(np.array([0.0, 0.1]), np.array([[0.0], [0.1]]), np.ones((2, 1)),
    ...                 ("x",), ("u",), ("m",), ("m/s",), "toy", "euler", 0.1,
    ...                 np.zeros((2, 1), bool))
    >>> "<td>x</td><td>m</td><td>0.1</td>" in trajectory_html(tr)
    True
    """
    parts = [html_table(["", ""], _facts(traj))]
    if traj.notes:
        items = "".join(f"<li>{html_cell(note)}</li>" for note in traj.notes)
        parts.append(Html(f"<p>notes</p><ul>{items}</ul>"))
    headers, rows = _final(traj)
    parts.append(html_table(headers, rows, caption="final state"))
    return html_block(f"Trajectory of {traj.model}", parts, kind="trajectory")


def _md(value: Any) -> str:
    text = format_number(value) if isinstance(value, float) else str(value)
    return html.escape(text).replace("|", "\\|").replace("\n", " ")


def _md_table(headers: list[str], rows: list[list[Any]]) -> list[str]:
    lines = ["| " + " | ".join(_md(h) for h in headers) + " |", "|" + " --- |" * len(headers)]
    return lines + ["| " + " | ".join(_md(v) for v in row) + " |" for row in rows]


def trajectory_markdown(traj: Trajectory) -> str:
    """The Markdown summary of a trajectory (``Trajectory._repr_markdown_``): as
    :func:`trajectory_html`, with ``<``, ``>``, ``&`` escaped and ``|`` backslashed.

    Examples
    --------
    >>> from symdyn.simulation.trajectory import Trajectory
    >>> tr = Trajectory(np.array([0.0, 0.1]), np.array([[0.0], [0.1]]), np.ones((2, 1)),
    ...                 ("x",), ("u",), ("m",), ("m/s",), "toy", "euler", 0.1,
    ...                 np.zeros((2, 1), bool))
    >>> print(trajectory_markdown(tr).splitlines()[-1])
    | x | m | 0.1 |
    """
    lines = [f"**Trajectory of {_md(traj.model)}**", ""]
    lines += _md_table(["", ""], [list(f) for f in _facts(traj)])
    if traj.notes:
        lines += ["", "notes:", ""] + [f"- {_md(note)}" for note in traj.notes]
    headers, rows = _final(traj)
    return "\n".join([*lines, "", *_md_table(headers, rows)])
