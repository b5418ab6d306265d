"""Statistics and plots of Monte-Carlo outcomes (symdyn.montecarlo.stats, .plots).

References: scipy.special.erf and scipy.stats.chi2.ppf for the probabilities and radii (the
library uses math.erf and a closed form, so the two are independent); numpy computed directly
on the status-0 rows for the summaries; binomial standard errors for ellipse coverage.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.special
import scipy.stats

from symdyn.errors import CampaignError, NonFiniteError, ShapeError
from symdyn.montecarlo import plots, stats
from symdyn.montecarlo.stats import (
    Ellipse,
    ellipse_scale,
    footprint_ellipses,
    sigma_probability,
    summarize,
)

NAMES = {0: "ok", 1: "diverged", 2: "no_event", 3: "timeout"}


# ---------------------------------------------------------------- probabilities
@pytest.mark.parametrize("k", [0.0, 0.25, 1.0, 1.5, 2.0, 3.0, 5.0])
def test_sigma_probability_matches_scipy_erf(k):
    """Reference: scipy.special.erf(k / sqrt(2))."""
    # two implementations (libm's erf through math.erf, scipy's cephes erf), each within 1 ulp
    # on any platform (both correctly rounded at these k here); rel 1e-15 is 6 to 9 ulps of
    # these values, room for the 2 ulps two such implementations may differ by
    assert sigma_probability(k) == pytest.approx(scipy.special.erf(k / np.sqrt(2)), rel=1e-15)


@pytest.mark.parametrize("dof", [1, 2, 3, 6])
@pytest.mark.parametrize("p", [1e-6, 0.1, 0.3935, 0.6827, 0.9545, 0.9973, 1 - 1e-9])
def test_ellipse_scale_matches_scipy_chi2_ppf(p, dof):
    """Reference: r = sqrt(scipy.stats.chi2.ppf(p, dof))."""
    assert ellipse_scale(p, dof) == pytest.approx(np.sqrt(scipy.stats.chi2.ppf(p, dof)), rel=1e-9)


def test_ellipse_scale_of_sigma_probability():
    """Reference: 1 dof gives back k; 2 dof gives sqrt(-2 ln(1 - p)) = 1.5152, 2.4860, 3.4394."""
    for k in (0.5, 1.0, 2.0, 3.0):
        assert ellipse_scale(sigma_probability(k), dof=1) == pytest.approx(k, rel=1e-12)
    radii = [ellipse_scale(sigma_probability(k)) for k in (1, 2, 3)]
    np.testing.assert_allclose(radii, [1.51517, 2.48597, 3.43935], atol=1e-5)


@pytest.mark.parametrize("p", [0.0, 1.0, -0.1, 1.5])
def test_ellipse_scale_rejects_probabilities_outside_0_1(p):
    with pytest.raises(CampaignError, match=r"in \(0, 1\)"):
        ellipse_scale(p)


def test_probability_argument_errors():
    with pytest.raises(NonFiniteError):
        ellipse_scale(float("nan"))
    with pytest.raises(CampaignError, match="dof"):
        ellipse_scale(0.5, dof=0)
    with pytest.raises(CampaignError, match=">= 0"):
        sigma_probability(-1.0)
    with pytest.raises(NonFiniteError):
        sigma_probability(float("inf"))


# ---------------------------------------------------------------- ellipses
def test_footprint_coverage_of_correlated_normal_samples():
    """Reference: the fraction of 200_000 samples of a correlated normal inside each k-sigma
    ellipse is sigma_probability(k) within 5 binomial standard errors; the naive ellipse of
    Mahalanobis radius k = 1 holds 1 - exp(-1/2) = 39.3 %, nowhere near 68.3 %."""
    n = 200_000
    rng = np.random.default_rng(20240611)
    cov = np.array([[250.0**2, 0.8 * 250.0 * 1.5], [0.8 * 250.0 * 1.5, 1.5**2]])
    xy = rng.multivariate_normal([1.2e4, 35.0], cov, size=n)
    ellipses = footprint_ellipses(xy, sigmas=(1, 2, 3))
    for k, e in zip((1, 2, 3), ellipses):
        p = sigma_probability(k)
        se = math.sqrt(p * (1 - p) / n)
        assert e.sigma == k and e.probability == p
        assert abs(e.contains(xy).mean() - p) < 5 * se

    naive = ellipses[0].mahalanobis2(xy) <= 1.0**2
    p1, se1 = sigma_probability(1), math.sqrt(sigma_probability(1) * (1 - sigma_probability(1)) / n)
    assert abs(naive.mean() - p1) > 5 * se1
    assert naive.mean() == pytest.approx(1 - math.exp(-0.5), abs=5 * se1)


def test_ellipse_geometry_for_a_diagonal_covariance():
    """Reference: cov = diag(9, 4): semi-axes r * (3, 2), the major axis along x (angle 0)."""
    e = Ellipse.from_covariance([1.0, -2.0], np.diag([9.0, 4.0]), sigma=2.0)
    r = ellipse_scale(sigma_probability(2.0))
    assert e.radius == r
    np.testing.assert_allclose(e.semi_axes, [3 * r, 2 * r], rtol=1e-15)
    assert e.angle == 0.0
    assert e.half_widths == pytest.approx((3 * r, 2 * r), rel=1e-15)
    tall = Ellipse.from_covariance([0.0, 0.0], np.diag([4.0, 9.0]), sigma=1.0)
    assert tall.angle == pytest.approx(np.pi / 2)
    np.testing.assert_allclose(tall.semi_axes, [3 * tall.radius, 2 * tall.radius])


def test_ellipse_geometry_for_a_rotated_covariance():
    """Reference: cov = R(0.4) diag(16, 1) R(0.4)^T has its major axis at 0.4 rad."""
    c, s = np.cos(0.4), np.sin(0.4)
    R = np.array([[c, -s], [s, c]])
    e = Ellipse.from_covariance([0.0, 0.0], R @ np.diag([16.0, 1.0]) @ R.T, sigma=1.0)
    assert e.angle == pytest.approx(0.4, rel=1e-12)
    np.testing.assert_allclose(e.semi_axes, [4 * e.radius, e.radius], rtol=1e-12)


@pytest.mark.parametrize("cov", [np.diag([9.0, 4.0]), np.array([[5.0, -2.0], [-2.0, 1.5]])])
def test_points_lie_on_the_ellipse(cov):
    """Invariant: (p - c)^T cov^-1 (p - c) = r^2 on every point; the curve is closed."""
    e = Ellipse.from_covariance([3.0, -1.0], cov, sigma=3.0)
    pts = e.points(101)
    assert pts.shape == (101, 2)
    np.testing.assert_array_equal(pts[0], pts[-1])
    d = pts - e.center
    lhs = np.einsum("ni,ij,nj->n", d, np.linalg.inv(cov), d)
    np.testing.assert_allclose(lhs, e.radius**2, rtol=1e-12)
    inward, outward = e.center + 0.99 * d, e.center + 1.01 * d
    assert e.contains(inward).all() and not e.contains(outward).any()


def test_footprint_errors():
    rng = np.random.default_rng(0)
    good = rng.normal(size=(50, 2))
    with pytest.raises(CampaignError, match="at least 3 points"):
        footprint_ellipses(good[:2])
    with pytest.raises(ShapeError):
        footprint_ellipses(good[:, 0])
    bad = good.copy()
    bad[7, 1] = np.nan
    with pytest.raises(NonFiniteError, match="'V'.*first at point 7"):
        footprint_ellipses(bad, names=("s", "V"))
    flat = good.copy()
    flat[:, 1] = 4.0
    with pytest.raises(CampaignError, match="degenerate footprint: 'V' is constant"):
        footprint_ellipses(flat, names=("s", "V"))
    with pytest.raises(CampaignError, match="all 50 points coincide"):
        footprint_ellipses(np.ones((50, 2)))
    line = np.column_stack([good[:, 0], 3.0 * good[:, 0] + 1.0])
    with pytest.raises(CampaignError, match="lie on a line"):
        footprint_ellipses(line, names=("s", "V"))
    with pytest.raises(CampaignError, match="sigma must be > 0"):
        footprint_ellipses(good, sigmas=(1, 0))


def test_footprint_accepts_very_different_scales():
    """Reference: s ~ 1e6 m and gamma ~ 1e-3 rad, correlation 0.5: not degenerate."""
    rng = np.random.default_rng(3)
    z = rng.normal(size=(1000, 2))
    xy = np.column_stack([1e6 * z[:, 0], 1e-3 * (0.5 * z[:, 0] + np.sqrt(0.75) * z[:, 1])])
    (e,) = footprint_ellipses(xy, sigmas=(1,))
    assert e.contains(xy).mean() == pytest.approx(0.6827, abs=0.05)


# ---------------------------------------------------------------- constant columns
EPS = np.finfo(float).eps
H_EVENT = 10000.0  # a column fixed by a terminal event (h at parachute deployment, m)
# One ulp above it: sample 7235 of the README's 10 000-sample mars_entry_edl campaign (C
# backend) ended there, the other 9999 at 10000.0 exactly.
H_EVENT_UP = float(np.nextafter(H_EVENT, np.inf))


def test_constant_value_of_exactly_constant_and_rounding_columns():
    """Exactly constant columns, and ones that vary by an ulp, are one value: the median."""
    constant_value = stats.constant_value
    np.testing.assert_array_equal(constant_value(np.full(7, H_EVENT)), H_EVENT)
    np.testing.assert_array_equal(constant_value(np.zeros(5)), 0.0)
    np.testing.assert_array_equal(constant_value(np.array([-0.0, 0.0])), 0.0)
    one_ulp = np.array([H_EVENT] * 9 + [H_EVENT_UP])
    assert np.ptp(one_ulp) > 0
    assert constant_value(one_ulp) == H_EVENT  # the median: a value the samples hold
    assert constant_value(-one_ulp) == -H_EVENT


def test_constant_value_bound_is_k_eps_of_the_largest_magnitude():
    """The bound max - min <= k eps max|x|, at its edge: 1 + j eps is exactly representable
    for integer j < 2**52, so a spread of k eps is constant and one of (k + 1) eps is not."""
    k = stats.CONSTANT_EPS
    # an integer, at least a few roundings and far below any dispersion (1e-6 is 4.5e9 eps)
    assert k == int(k) and 4 <= k <= 64
    assert not np.isnan(stats.constant_value(np.array([1.0, 1.0 + k * EPS])))
    assert np.isnan(stats.constant_value(np.array([1.0, 1.0 + (k + 1) * EPS])))
    assert not np.isnan(stats.constant_value(np.array([-2.0, -2.0 - 2 * k * EPS])))


def test_constant_value_is_relative_to_the_columns_own_scale():
    """Tiny values that vary relative to their own size vary: no absolute floor calls them
    constant (a column in units of 1e-20 is as resolvable as one in units of 1e4)."""
    constant_value = stats.constant_value
    rng = np.random.default_rng(4)
    tiny = 1e-20 * rng.random(200)
    assert np.isnan(constant_value(tiny))
    assert np.isnan(constant_value(np.array([-1e-300, 1e-300])))
    assert np.isnan(constant_value(np.array([5e-324, 1e-323])))  # subnormals: 1 vs 2 ulps
    # a physical dispersion (1e-6 relative, 4.5e9 eps) is nowhere near rounding noise
    assert np.isnan(constant_value(H_EVENT * (1.0 + 1e-6 * rng.standard_normal(50))))
    # one value per column of a table
    near = np.r_[H_EVENT_UP, np.full(199, H_EVENT)]
    value = constant_value(np.column_stack([np.full(200, H_EVENT), tiny, near]))
    assert value.shape == (3,)
    assert value[0] == H_EVENT and np.isnan(value[1]) and value[2] == H_EVENT


def test_constant_value_errors():
    constant_value = stats.constant_value
    with pytest.raises(ShapeError):
        constant_value(np.empty(0))
    with pytest.raises(ShapeError):
        constant_value(np.ones((2, 2, 2)))
    with pytest.raises(NonFiniteError):
        constant_value(np.array([1.0, np.nan]))


def test_summarize_shows_a_rounding_constant_column_with_zero_spread():
    """h varies by one ulp across the samples: its std, covariance and spread are exactly 0 and
    every statistic is the one value; the other columns keep numpy's statistics."""
    cols, status, units = campaign()
    n = len(status)
    cols["h"] = np.full(n, H_EVENT)
    cols["h"][::7] = H_EVENT_UP
    ok = status == 0
    assert np.ptp(cols["h"][ok]) > 0  # the rounding variation reaches the status-0 rows
    s = summarize(cols, status, NAMES, units=units, footprint=("s", "V"))
    j = s.names.index("h")
    assert s.std[j] == 0.0
    assert s.mean[j] == s.min[j] == s.max[j] == H_EVENT
    np.testing.assert_array_equal(s.percentile_values[:, j], H_EVENT)
    np.testing.assert_array_equal(s.cov[j, :], 0.0)
    np.testing.assert_array_equal(s.cov[:, j], 0.0)
    others = [i for i in range(len(s.names)) if i != j]
    data = np.column_stack([cols[name][ok] for name in s.names])
    # 1e-13: the same reduction over a subset of the columns, summed in another order
    np.testing.assert_allclose(s.std[others], data[:, others].std(axis=0, ddof=1), rtol=1e-13)
    d = s.to_dict()["columns"]["h"]
    assert d["std"] == 0.0 and d["min"] == d["max"] == d["mean"] == H_EVENT
    assert d["percentiles"] == [H_EVENT] * len(s.percentiles)
    row = next(line for line in s.format_text().splitlines() if line.split()[:1] == ["h"])
    assert row.split()[3] == "0"  # column, unit, mean, std


def test_footprint_with_a_rounding_constant_axis_is_degenerate():
    """A footprint axis that varies by an ulp has a covariance of rounding noise: refused as a
    constant axis, like an exactly constant one, not drawn as a 1e-12 m wide ellipse."""
    rng = np.random.default_rng(8)
    h = np.full(300, H_EVENT)
    h[::5] = H_EVENT_UP
    xy = np.column_stack([rng.normal(5.7e5, 2.7e4, 300), h])
    with pytest.raises(CampaignError, match="degenerate footprint: 'h' is constant"):
        footprint_ellipses(xy, names=("s", "h"))
    with pytest.raises(CampaignError, match="all 300 points coincide"):
        footprint_ellipses(np.column_stack([h, h[::-1]]), names=("h", "h2"))


# ---------------------------------------------------------------- summaries
def campaign(n=400, seed=7):
    """Columns and statuses; the failed rows hold NaN and absurd values that must not count."""
    rng = np.random.default_rng(seed)
    status = rng.choice(np.array([0, 1, 2, 5], np.int8), size=n, p=[0.8, 0.1, 0.07, 0.03])
    cols = {
        "t_event": rng.normal(60.0, 2.0, n),
        "h": rng.normal(0.0, 0.5, n),
        "V": rng.normal(35.0, 1.5, n),
        "s": rng.normal(1.2e4, 250.0, n),
        "params.beta": rng.uniform(0.1, 0.2, n),
    }
    failed = status != 0
    cols["V"][failed] = np.nan
    cols["s"][failed] = 1e9
    units = {"t_event": "s", "h": "m", "V": "m/s", "s": "m"}
    return cols, status, units


def test_summarize_against_numpy_on_the_status_0_rows():
    cols, status, units = campaign()
    s = summarize(cols, status, NAMES, units=units)
    ok = status == 0
    data = np.column_stack([cols[n][ok] for n in cols])
    assert s.names == tuple(cols) and s.n_samples == len(status) and s.n_ok == ok.sum()
    assert s.units == ("s", "m", "m/s", "m", "")
    assert s.statuses == (
        (0, "ok", int(ok.sum())),
        (1, "diverged", int((status == 1).sum())),
        (2, "no_event", int((status == 2).sum())),
        (3, "timeout", 0),  # named, no samples: still reported
        (5, "status 5", int((status == 5).sum())),  # not named
    )
    assert sum(s.counts.values()) == len(status)
    np.testing.assert_allclose(s.mean, data.mean(axis=0), rtol=1e-14)
    np.testing.assert_allclose(s.std, data.std(axis=0, ddof=1), rtol=1e-13)
    np.testing.assert_array_equal(s.min, data.min(axis=0))
    np.testing.assert_array_equal(s.max, data.max(axis=0))
    assert s.percentiles == (1.0, 5.0, 50.0, 95.0, 99.0)
    np.testing.assert_allclose(s.percentile_values, np.percentile(data, s.percentiles, axis=0))
    np.testing.assert_allclose(s.cov, np.cov(data, rowvar=False), rtol=1e-13)
    assert np.isfinite(s.mean).all() and s.max[s.names.index("s")] < 1e6  # failed rows excluded
    assert s.footprint is None


def test_summarize_footprint_is_that_of_the_ok_rows():
    cols, status, units = campaign()
    s = summarize(cols, status, NAMES, units=units, footprint=("s", "V"))
    ok = status == 0
    expected = footprint_ellipses(np.column_stack([cols["s"][ok], cols["V"][ok]]))
    assert s.footprint_names == ("s", "V")
    for got, want in zip(s.footprint, expected):
        np.testing.assert_allclose(got.center, want.center)
        np.testing.assert_allclose(got.cov, want.cov)
        assert got.radius == want.radius
    with pytest.raises(CampaignError, match="'x'"):
        summarize(cols, status, NAMES, footprint=("s", "x"))


def test_summarize_names_a_column_with_nan_among_ok_samples():
    cols, status, _ = campaign()
    first = int(np.flatnonzero(status == 0)[3])
    cols["h"][first] = np.nan
    with pytest.raises(NonFiniteError, match=rf"column 'h' holds 1 NaN.*first at sample {first}"):
        summarize(cols, status, NAMES)


def test_summarize_input_errors():
    cols, status, _ = campaign()
    with pytest.raises(ShapeError, match="'h'"):
        summarize({**cols, "h": cols["h"][:-1]}, status, NAMES)
    with pytest.raises(ShapeError):
        summarize(cols, status[:, None], NAMES)
    with pytest.raises(CampaignError, match="integer"):
        summarize(cols, status.astype(float), NAMES)
    with pytest.raises(CampaignError, match=r"\[0, 100\]"):
        summarize(cols, status, NAMES, percentiles=(5, 101))
    with pytest.raises(CampaignError, match="no columns"):
        summarize({}, status, NAMES)


def test_summary_json_round_trip():
    cols, status, units = campaign()
    d = summarize(cols, status, NAMES, units=units, footprint=("s", "V")).to_dict()
    assert json.loads(json.dumps(d)) == d
    assert d["n_ok"] == int((status == 0).sum())
    assert d["columns"]["V"]["unit"] == "m/s" and len(d["columns"]["V"]["percentiles"]) == 5
    assert [e["sigma"] for e in d["footprint"]["ellipses"]] == [1.0, 2.0, 3.0]
    assert len(d["covariance"]["matrix"]) == len(cols)
    # One ok sample: the std is undefined, written as null (JSON has no NaN).
    one = np.array([0, 1, 1], np.int8)
    d1 = summarize({"h": np.array([1.0, np.nan, 2.0])}, one, NAMES).to_dict()
    assert d1["columns"]["h"]["std"] is None and d1["columns"]["h"]["mean"] == 1.0
    assert json.loads(json.dumps(d1, allow_nan=False)) == d1


def test_format_text_is_an_aligned_table_with_units():
    cols, status, units = campaign()
    s = summarize(cols, status, NAMES, units=units, footprint=("s", "V"))
    text = s.format_text()
    assert "not averaged" in text and "diverged" in text and "status 5" in text
    lines = text.splitlines()
    head = next(i for i, line in enumerate(lines) if line.lstrip().startswith("column"))
    table = lines[head : head + 1 + len(cols)]
    assert len({len(line) for line in table}) == 1  # aligned
    assert "p50" in table[0] and "m/s" in table[3] and "params.beta" in table[5]
    assert "68.27%" in text and str(s) == text


# ---------------------------------------------------------------- plots
@pytest.fixture
def plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as pyplot

    yield pyplot
    pyplot.close("all")


def test_plot_footprint(plt):
    rng = np.random.default_rng(5)
    xy = rng.multivariate_normal([1e4, 30.0], [[1e4, 50.0], [50.0, 1.0]], size=2000)
    ax = plots.plot_footprint(xy, footprint_ellipses(xy))
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend[0] == "samples (2000)" and legend[-1] == "mean"
    assert [t[:26] for t in legend[1:4]] == [
        "1σ: 68.3 % of a 2-D normal",
        "2σ: 95.4 % of a 2-D normal",
        "3σ: 99.7 % of a 2-D normal",
    ]
    assert ax.get_xlabel() == "downrange s [m]" and ax.get_ylabel() == "V [m/s]"
    assert ax.get_title() and ax.get_aspect() == "auto"
    assert len(ax.get_lines()) == 4


def test_plot_histograms(plt):
    cols, status, units = campaign()
    axes = plots.plot_histograms(cols, ["s", "V", "params.beta"], units, bins=20, status=status)
    assert [a.get_xlabel() for a in axes] == ["s [m]", "V [m/s]", "params.beta [-]"]
    assert all(a.get_ylabel() == "samples" for a in axes)
    assert axes[0].get_title().startswith("s: mean")
    assert sum(p.get_height() for p in axes[1].patches) == (status == 0).sum()
    with pytest.raises(NonFiniteError, match="'V'"):
        plots.plot_histograms(cols, ["V"])  # the failed rows hold NaN


def test_plot_histograms_shows_constant_columns_as_text(plt):
    """An exactly constant column and one varying by an ulp get a text panel with their value,
    not a histogram (numpy cannot make 50 bins of a one-ulp range)."""
    n = 200
    rng = np.random.default_rng(6)
    near = np.full(n, H_EVENT)
    near[17] = H_EVENT_UP
    cols = {"h": near, "h_exact": np.full(n, H_EVENT), "V": rng.normal(500.0, 100.0, n)}
    axes = plots.plot_histograms(cols, ["h", "h_exact", "V"], {"h": "m"}, bins=50)
    for ax, value in zip(axes[:2], ["h = 10000 m", "h_exact = 10000"]):
        assert not ax.patches  # no bars
        assert [t.get_text() for t in ax.texts] == [f"{value}\n(constant over {n} samples)"]
        assert ax.get_title() == f"{value.split()[0]}: constant"
    assert sum(p.get_height() for p in axes[2].patches) == n


def test_plot_histograms_of_a_column_resolved_by_a_few_ulps(plt):
    """A column that varies (over 4 k ulps of 1.0, above the k eps constant bound) but over
    fewer representable values than bins gets the bins that exist (one per ulp at most), not
    numpy's 'Too many bins'."""
    steps = 4 * stats.CONSTANT_EPS
    values = 1.0 + EPS * np.arange(0, steps + 1, dtype=float)
    assert np.isnan(stats.constant_value(values))
    (ax,) = plots.plot_histograms({"x": values}, ["x"], bins=200)
    assert 1 <= len(ax.patches) <= steps
    assert sum(p.get_height() for p in ax.patches) == len(values)


def test_report_figure_with_a_rounding_constant_column(tmp_path):
    cols, status, units = campaign()
    cols["h"] = np.full(len(status), H_EVENT)
    cols["h"][::3] = H_EVENT_UP
    out = plots.report_figure(cols, tmp_path / "report.png", status=status, units=units,
                              histograms=["t_event", "h", "V"])  # fmt: skip
    assert out.read_bytes().startswith(b"\x89PNG")


@pytest.mark.parametrize("ext, magic", [("png", b"\x89PNG"), ("pdf", b"%PDF"), ("svg", b"<?xml")])
def test_report_figure_writes_each_format(tmp_path, ext, magic):
    cols, status, units = campaign()
    out = plots.report_figure(
        cols,
        tmp_path / f"report.{ext}",
        status=status,
        units=units,
        histograms=["t_event", "V"],
        bins=20,
    )
    assert out == tmp_path / f"report.{ext}"
    assert out.read_bytes().startswith(magic)
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"report.{ext}"]


def test_report_figure_checks_the_path_before_drawing(tmp_path, monkeypatch):
    cols, status, units = campaign()

    def no_drawing(*args, **kwargs):
        raise AssertionError("drew before checking the path")

    monkeypatch.setattr(plots, "footprint_ellipses", no_drawing)
    missing = tmp_path / "no" / "such" / "report.png"
    with pytest.raises(CampaignError, match=r"report\.png.*does not exist"):
        plots.report_figure(cols, missing, status=status)
    (tmp_path / "file").write_text("")
    with pytest.raises(CampaignError, match="is not a folder"):
        plots.report_figure(cols, tmp_path / "file" / "report.png", status=status)
    with pytest.raises(CampaignError, match="extension"):
        plots.report_figure(cols, tmp_path / "report.jpg", status=status)
    # Running as root makes a chmod-ed folder writable anyway: ask os.access instead.
    monkeypatch.setattr(plots.os, "access", lambda *args: False)
    with pytest.raises(CampaignError, match="not writable"):
        plots.report_figure(cols, tmp_path / "report.png", status=status)
    assert not missing.parent.exists()


def test_public_api():
    assert set(stats.__all__) == {
        "sigma_probability",
        "ellipse_scale",
        "Ellipse",
        "footprint_ellipses",
        "Summary",
        "summarize",
        "constant_value",
    }
    assert set(plots.__all__) == {"plot_footprint", "plot_histograms", "report_figure"}
