"""Rich display of a trajectory in Jupyter: an HTML and a Markdown summary.

``Trajectory._repr_html_`` and ``_repr_markdown_`` delegate here. Both show the run (model,
method, dt, steps, time range, f evaluations, runs), its notes, and the final state with units
(one column per run for a batch, the first :data:`MAX_RUNS` of them). Every name, unit and note
is escaped (:func:`html.escape`); numbers have 6 significant digits
(:func:`symdyn.html_tables.format_number`).

When matplotlib is installed the HTML ends with a small plot (:func:`trajectory_png`): the
states and inputs against t, one panel per unit, as
:meth:`~symdyn.simulation.trajectory.Trajectory.plot` draws them, as an inline PNG. It is drawn
on its own :class:`matplotlib.figure.Figure` with the Agg canvas, never through pyplot, so
the notebook's backend and its open figures are left alone; without matplotlib the summary
comes alone.
"""

from __future__ import annotations

import base64
import html
import io
from typing import TYPE_CHECKING, Any

import numpy as np

from ..html_tables import Html, format_number, html_block, html_cell, html_table

if TYPE_CHECKING:
    from .trajectory import Trajectory

__all__ = ["MAX_RUNS", "PLOT_DPI", "trajectory_html", "trajectory_markdown", "trajectory_png"]

#: The most runs of a batch whose final states are shown (and drawn).
MAX_RUNS: int = 8

#: The resolution of the inline plot, in dots per inch.
PLOT_DPI: int = 80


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


def _series(traj: Trajectory) -> list[tuple[str, str, np.ndarray, str]]:
    """(name, unit, values of the first MAX_RUNS runs, drawstyle): the states, then inputs."""
    shown = slice(None, MAX_RUNS) if traj.is_batch else slice(None)
    series = [(n, u, traj.x[:, shown, j] if traj.is_batch else traj.x[:, j], "default")
              for j, (n, u) in enumerate(zip(traj.state_names, traj.state_units))]  # fmt: skip
    series += [(n, u, traj.u[:, shown, j] if traj.is_batch else traj.u[:, j], "steps-post")
               for j, (n, u) in enumerate(zip(traj.input_names, traj.input_units))]  # fmt: skip
    return series


def trajectory_png(traj: Trajectory, dpi: int = PLOT_DPI) -> bytes | None:
    """A small PNG of the states and applied inputs against t, one panel per unit.

    Drawn like :meth:`~symdyn.simulation.trajectory.Trajectory.plot` (inputs as steps, the runs
    of a batch in their series' colour, the first :data:`MAX_RUNS` of them) on a
    :class:`matplotlib.figure.Figure` with the Agg canvas: no pyplot, no backend switch, no
    figure left open.

    Parameters
    ----------
    traj : Trajectory
    dpi : int, default PLOT_DPI
        The resolution.

    Returns
    -------
    bytes or None
        The PNG file's bytes, the same for the same trajectory on one machine (no software or
        date metadata); ``None`` when matplotlib is not installed or there is nothing to draw
        (no states and no inputs).

    Examples
    --------
    >>> from symdyn.simulation.trajectory import Trajectory
    >>> tr = Trajectory(np.array([0.0, 0.1]), np.array([[0.0], [0.1]]), np.ones((2, 1)),
    ...                 ("x",), ("u",), ("m",), ("m/s",), "toy", "euler", 0.1,
    ...                 np.zeros((2, 1), bool))
    >>> trajectory_png(tr)[:8]
    b'\\x89PNG\\r\\n\\x1a\\n'
    """
    series = _series(traj)
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        return None
    if not series:
        return None
    units = list(dict.fromkeys(unit for _, unit, _, _ in series))
    fig = Figure(figsize=(6.0, 0.6 + 1.3 * len(units)), layout="constrained")
    FigureCanvasAgg(fig)  # attaches itself to the figure
    axes = fig.subplots(len(units), 1, sharex=True, squeeze=False)[:, 0]
    for a, unit in zip(axes, units):
        here = [s for s in series if s[1] == unit]
        for k, (name, _, y, style) in enumerate(here):
            # every run of a series in its colour, the first one labelled and opaque
            lines = a.plot(traj.t, y, drawstyle=style, linewidth=1.0, color=f"C{k % 10}")
            lines[0].set_label(name)
            for line in lines[1:]:
                line.set_alpha(0.5)
        a.set_ylabel(f"{', '.join(name for name, *_ in here)} [{unit or '-'}]", fontsize="small")
        if any(not name.startswith("_") for name, *_ in here):  # matplotlib hides "_x" labels
            # beside the panel: never over the data, and no search for a free corner (slow)
            a.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="x-small")
        a.grid(True, alpha=0.3)
        a.tick_params(labelsize="x-small")
    axes[-1].set_xlabel("t [s]", fontsize="small")
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
    finally:
        fig.clear()
    return buffer.getvalue()


def _plot_html(traj: Trajectory) -> str | None:
    png = trajectory_png(traj)
    if png is None:
        return None
    runs = f", the first {MAX_RUNS} runs" if traj.batch_size > MAX_RUNS else ""
    alt = html.escape(f"the states and inputs of {traj.model} against t{runs}", quote=True)
    source = base64.b64encode(png).decode("ascii")
    return f'<p><img src="data:image/png;base64,{source}" alt="{alt}"/></p>'


def trajectory_html(traj: Trajectory) -> str:
    """The HTML summary of a trajectory (``Trajectory._repr_html_``).

    Parameters
    ----------
    traj : Trajectory

    Returns
    -------
    str
        A ``<div>``: a table of the run's facts, the notes as a list, the final states, and
        (with matplotlib) the plot of :func:`trajectory_png` as a base64 ``data:`` PNG.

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
    plot = _plot_html(traj)
    if plot is not None:
        parts.append(plot)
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
