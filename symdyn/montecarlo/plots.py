"""Plots of Monte-Carlo outcomes: the footprint with its k-sigma ellipses, and histograms.

matplotlib is imported inside the functions, so importing symdyn never loads it.
:func:`plot_footprint` and :func:`plot_histograms` draw on pyplot figures (or on given Axes)
for interactive use. :func:`report_figure` draws on a bare ``matplotlib.figure.Figure``, which
renders through the Agg/PDF/SVG canvases without pyplot: it changes no global backend, works on
a headless machine, and leaves no figure open.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..errors import CampaignError, NonFiniteError, OutputError, ShapeError
from ..files import save_figure, writable_file
from ..simulation.trajectory import _pyplot
from .stats import Ellipse, constant_value, footprint_ellipses

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["plot_footprint", "plot_histograms", "report_figure"]

#: File formats :func:`report_figure` writes, chosen by the path's extension.
FORMATS: tuple[str, ...] = ("png", "pdf", "svg")


def _label(name: str, units: Mapping[str, str]) -> str:
    return f"{name} [{units.get(name) or '-'}]"


def _select(
    columns: Mapping[str, ArrayLike], names: Sequence[str], status: ArrayLike | None
) -> dict[str, np.ndarray]:
    """The named columns over the status-0 samples (all samples without ``status``), finite."""
    missing = [n for n in names if n not in columns]
    if missing:
        raise CampaignError(f"no column(s) {missing}; the columns are {list(columns)}")
    keep = None if status is None else np.asarray(status) == 0
    selected = {}
    for name in names:
        col = np.asarray(columns[name], dtype=float)
        if col.ndim != 1 or (keep is not None and col.shape != keep.shape):
            shape = "(N,)" if keep is None else str(keep.shape)
            raise ShapeError(f"column {name!r} has shape {col.shape}; expected {shape}")
        values = col if keep is None else col[keep]
        bad = ~np.isfinite(values)
        if bad.any():
            raise NonFiniteError(
                f"column {name!r} holds {int(bad.sum())} NaN/inf values"
                + ("" if keep is None else " among the samples with status 0")
            )
        selected[name] = values
    return selected


def plot_footprint(
    xy: ArrayLike,
    ellipses: Sequence[Ellipse],
    *,
    labels: tuple[str, str] = ("downrange s [m]", "V [m/s]"),
    title: str = "Monte-Carlo footprint",
    ax: Axes | None = None,
) -> Axes:
    """Scatter the samples of a footprint with its k-sigma ellipses and the mean.

    The aspect ratio is left free: the two axes usually carry different units.

    Parameters
    ----------
    xy : array_like, shape (N, 2)
        The samples (e.g. downrange s and speed V at the event).
    ellipses : sequence of Ellipse
        From :func:`~symdyn.montecarlo.stats.footprint_ellipses`; each legend entry states the
        probability it holds for a 2-D normal and the fraction of these samples inside it.
    labels : tuple of str
        x and y axis labels, units included.
    title : str
    ax : matplotlib.axes.Axes, optional
        Draw here instead of on a new figure.

    Returns
    -------
    matplotlib.axes.Axes

    Examples
    --------
    >>> xy = np.random.default_rng(1).normal(size=(500, 2))
    >>> ax = plot_footprint(xy, footprint_ellipses(xy))
    >>> [t.get_text()[:28] for t in ax.get_legend().get_texts()][1:3]
    ['1σ: 68.3 % of a 2-D normal (', '2σ: 95.4 % of a 2-D normal (']
    """
    xy = np.asarray(xy, dtype=float)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ShapeError(f"footprint points must have shape (N, 2), got {xy.shape}")
    if ax is None:
        _, ax = _pyplot().subplots(figsize=(7.0, 5.0))
    ax.scatter(
        xy[:, 0], xy[:, 1], s=4, alpha=0.3, color="C0", linewidths=0, label=f"samples ({len(xy)})"
    )
    for i, e in enumerate(ellipses):
        inside = float(e.contains(xy).mean()) if len(xy) else float("nan")
        pts = e.points()
        ax.plot(
            pts[:, 0],
            pts[:, 1],
            color=f"C{i + 1}",
            lw=1.5,
            label=f"{e.sigma:g}σ: {100 * e.probability:.1f} % of a 2-D normal "
            f"({100 * inside:.1f} % of samples)",
        )
    if ellipses:
        cx, cy = ellipses[0].center
        ax.plot([cx], [cy], marker="+", ms=12, mew=2, color="k", ls="none", label="mean")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return ax


def plot_histograms(
    columns: Mapping[str, ArrayLike],
    names: Sequence[str],
    units: Mapping[str, str] | None = None,
    bins: int = 50,
    axes: Sequence[Axes] | None = None,
    *,
    status: ArrayLike | None = None,
) -> list[Axes]:
    """One histogram per named column, titled with its mean and standard deviation.

    A column constant to rounding (:func:`~symdyn.montecarlo.stats.constant_value`, e.g. ``h``
    fixed by a terminal event) gets a text panel with its value instead: a histogram of
    rounding noise says nothing, and numpy cannot make 50 bins of a one-ulp range. A column
    that varies over fewer representable values than ``bins`` gets the bins that exist.

    Parameters
    ----------
    columns : mapping of str to array_like, shape (N,)
    names : sequence of str
        The columns to draw, in this order.
    units : mapping of str to str, optional
        Units for the x labels (``[-]`` where missing).
    bins : int
    axes : sequence of matplotlib.axes.Axes, optional
        One per name; a new figure (up to 3 histograms a row) when omitted.
    status : array_like of int, shape (N,), optional
        When given, only the status-0 samples are drawn (failed samples may hold NaN).

    Returns
    -------
    list of matplotlib.axes.Axes

    Examples
    --------
    >>> cols = {"h": np.arange(100.0), "V": np.linspace(1.0, 2.0, 100)}
    >>> axs = plot_histograms(cols, ["h", "V"], units={"h": "m"})
    >>> [a.get_xlabel() for a in axs], axs[0].get_ylabel()
    (['h [m]', 'V [-]'], 'samples')
    """
    if not names:
        raise CampaignError("no columns to draw: names is empty")
    units = dict(units or {})
    selected = _select(columns, names, status)
    if axes is None:
        ncols = min(3, len(names))
        nrows = -(-len(names) // ncols)
        fig, grid = _pyplot().subplots(
            nrows, ncols, squeeze=False, figsize=(3.6 * ncols, 2.8 * nrows), layout="constrained"
        )
        axes = list(grid.ravel()[: len(names)])
        for extra in grid.ravel()[len(names) :]:
            fig.delaxes(extra)
    elif len(axes) != len(names):
        raise ShapeError(f"got {len(axes)} axes for {len(names)} columns")
    for ax, name in zip(axes, names):
        values = selected[name]
        value = float(constant_value(values)) if values.size else np.nan
        if not np.isnan(value):
            _constant_panel(ax, name, value, units.get(name, ""), values.size)
            continue
        if values.size:
            # edges that rounding merges are merged: a column resolved by a few ulps gets
            # fewer bins than asked instead of numpy's "Too many bins for data range"
            edges = np.unique(np.linspace(values.min(), values.max(), bins + 1))
            ax.hist(values, bins=edges.tolist(), color="C0", alpha=0.8)
            mean = values.mean()
            ax.axvline(mean, color="k", ls="--", lw=1)
            spread = f", std {values.std(ddof=1):.4g}" if values.size > 1 else ""
            ax.set_title(f"{name}: mean {mean:.6g}{spread}", fontsize="medium")
        else:
            ax.set_title(f"{name}: no samples", fontsize="medium")
        ax.set_xlabel(_label(name, units))
        ax.set_ylabel("samples")
        ax.locator_params(axis="x", nbins=5)  # six-digit ticks (downrange in m) must not touch
        ax.grid(True, alpha=0.3)
    return list(axes)


def _constant_panel(ax: Axes, name: str, value: float, unit: str, n: int) -> None:
    """Write a constant column's value where its histogram would be."""
    text = f"{name} = {value:.6g}" + (f" {unit}" if unit else "")
    samples = f"{n} sample{'' if n == 1 else 's'}"
    ax.text(0.5, 0.5, f"{text}\n(constant over {samples})", transform=ax.transAxes,
            ha="center", va="center", fontsize="large")  # fmt: skip
    ax.set_title(f"{name}: constant", fontsize="medium")
    ax.set_xticks([])
    ax.set_yticks([])


def _check_target(path: str | os.PathLike[str]) -> Path:
    target = Path(path)
    fmt = target.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise CampaignError(
            f"cannot write {str(target)!r}: the extension must be one of "
            f"{', '.join('.' + f for f in FORMATS)}"
        )
    try:
        return writable_file(target)
    except OutputError as exc:
        raise CampaignError(str(exc)) from None


def report_figure(
    columns: Mapping[str, ArrayLike],
    path: str | os.PathLike[str],
    *,
    status: ArrayLike | None = None,
    footprint: tuple[str, str] | None = ("s", "V"),
    histograms: Sequence[str] | None = None,
    units: Mapping[str, str] | None = None,
    sigmas: Sequence[float] = (1, 2, 3),
    bins: int = 50,
    title: str = "Monte-Carlo campaign",
) -> Path:
    """Write one figure: the footprint with its k-sigma ellipses, and histograms of columns.

    The path is checked before anything is drawn; the file is written atomically (a failed
    write leaves no partial file).

    Parameters
    ----------
    columns : mapping of str to array_like, shape (N,)
    path : str or os.PathLike
        Where to write; the format is chosen by the extension: ``.png``, ``.pdf`` or ``.svg``.
    status : array_like of int, shape (N,), optional
        When given, only the status-0 samples are drawn and the title counts them.
    footprint : tuple of two str, optional
        The footprint columns (x, y); ``None`` for histograms only.
    histograms : sequence of str, optional
        Columns to draw as histograms; all columns when omitted, ``[]`` for none.
    units : mapping of str to str, optional
    sigmas : sequence of float
        The k of the footprint ellipses.
    bins : int
    title : str

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    CampaignError
        If the path has another extension, its directory is missing or not writable, or the
        write fails; for an unknown column; or for a footprint
        :func:`~symdyn.montecarlo.stats.footprint_ellipses` refuses.

    Examples
    --------
    >>> import tempfile
    >>> rng = np.random.default_rng(2)
    >>> cols = {"s": rng.normal(1e3, 50.0, 300), "V": rng.normal(20.0, 1.0, 300)}
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     out = report_figure(cols, Path(folder) / "report.png", units={"s": "m", "V": "m/s"})
    ...     out.name, out.stat().st_size > 0
    ('report.png', True)
    """
    from matplotlib.figure import Figure

    target = _check_target(path)
    units = dict(units or {})
    names = list(columns) if histograms is None else list(histograms)
    if footprint is None and not names:
        raise CampaignError("nothing to draw: no footprint and no histograms")
    selected = _select(columns, [*(footprint or ()), *names], status)
    ellipses: tuple[Ellipse, ...] = ()
    if footprint is not None:
        xy = np.column_stack([selected[footprint[0]], selected[footprint[1]]])
        ellipses = footprint_ellipses(xy, sigmas, names=footprint)

    ncols = 3 if len(names) >= 3 else max(1, len(names))
    hist_rows = -(-len(names) // ncols)
    rows = hist_rows + (footprint is not None)
    height = 2.8 * hist_rows + (5.0 if footprint is not None else 0.0)
    fig = Figure(figsize=(max(8.0, 4.0 * ncols), height), layout="constrained")
    ratios = [1.8] * (footprint is not None) + [1.0] * hist_rows
    grid = fig.add_gridspec(rows, ncols, height_ratios=ratios)
    if footprint is not None:
        plot_footprint(
            xy,
            ellipses,
            labels=(_label(footprint[0], units), _label(footprint[1], units)),
            title=f"footprint ({', '.join(footprint)})",
            ax=fig.add_subplot(grid[0, :]),
        )
    first = rows - hist_rows
    if names:
        cells = [grid[first + i // ncols, i % ncols] for i in range(len(names))]
        plot_histograms(selected, names, units, bins, [fig.add_subplot(c) for c in cells])
    if status is not None:
        n_ok, n = int((np.asarray(status) == 0).sum()), int(np.size(status))
        title = f"{title}: {n_ok} of {n} samples with status 0"
    fig.suptitle(title)
    try:
        return save_figure(fig, target)
    except OSError as exc:
        raise CampaignError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from exc


def lincov_figure(
    xy: ArrayLike,
    predicted: Sequence[Ellipse],
    path: str | os.PathLike[str],
    *,
    labels: tuple[str, str],
    title: str = "Monte-Carlo footprint and linear covariance analysis",
) -> Path:
    """Write the samples' footprint with their k-sigma ellipses and, dashed, the ellipses
    LinCov predicts (:meth:`symdyn.montecarlo.lincov.LinCov.ellipses`).

    Raises
    ------
    CampaignError
        An extension that is not an image format, or a file that cannot be written.
    """
    target = _check_target(path)
    points = np.asarray(xy, dtype=float)
    ax = plot_footprint(points, footprint_ellipses(points, names=("x", "y")), labels=labels,
                        title=title)  # fmt: skip
    for i, e in enumerate(predicted):
        pts = e.points()
        inside = float(e.contains(points).mean()) if len(points) else float("nan")
        ax.plot(pts[:, 0], pts[:, 1], color=f"C{i + 1}", lw=1.5, ls="--",
                label=f"LinCov {e.sigma:g}σ ({100 * inside:.1f} % of samples)")  # fmt: skip
    ax.legend(loc="best", fontsize="small")
    try:
        return save_figure(ax.figure, target)  # type: ignore[arg-type]
    except OSError as exc:
        raise CampaignError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from exc
