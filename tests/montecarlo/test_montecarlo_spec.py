"""The dispersion spec: distributions, per-sample seeding, validation against models, files."""

from __future__ import annotations

import dataclasses
import json
import math
import textwrap
import tomllib
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.stats as st
import sympy as sp

import symdyn.montecarlo.spec as spec_module
from symdyn import Input, Model, OperatingPoint, Parameter, State, load_model
from symdyn.errors import DispersionError
from symdyn.montecarlo.seeds import _open_unit, check_seed, seed_words, target_key, uniforms
from symdyn.montecarlo.spec import (
    DISTRIBUTIONS,
    Choice,
    Constant,
    Dispersion,
    Normal,
    Spec,
    TruncatedNormal,
    Uniform,
    distribution_from,
    load_spec,
)

N_MOMENTS = 200_000
Z = 5.0  # tolerance of the moment checks, in standard errors


def example_toml() -> str:
    """The complete example of the spec module's docstring."""
    doc = spec_module.__doc__
    block = doc.split(".. code-block:: toml\n", 1)[1]
    lines = []
    for line in block.splitlines()[1:]:
        if line and not line.startswith("    "):
            break
        lines.append(line)
    return textwrap.dedent("\n".join(lines))


class WithEvents:
    """A model seen with events: the spec reads only ``events`` and each event's name."""

    def __init__(self, model: Model, *events: SimpleNamespace) -> None:
        self._model = model
        self.events = events

    def __getattr__(self, name: str) -> object:
        return getattr(self._model, name)


def entry_model(with_point: bool = True) -> Model:
    """A small model with the example's names, a bounded input and positive parameters."""
    h, gamma, sigma, beta, LD, k_rho = sp.symbols("h gamma sigma beta LD k_rho")
    points = [OperatingPoint("entry", x={"h": 120000.0, "gamma": -0.25}, u={"sigma": 1.0})]
    return Model(
        "mini_entry",
        [State("h"), State("gamma")],
        [Input("sigma", lower=0.5, upper=1.5)],
        [
            Parameter("beta", 146.0, positive=True),
            Parameter("LD", 0.24),
            Parameter("k_rho", 1.0, positive=True),
        ],
        [sp.sin(gamma) * k_rho * 1000.0, LD * sigma / beta - 0.0 * h],
        operating_points=points if with_point else (),
    )


def deploy(terminal: bool = True) -> SimpleNamespace:
    return SimpleNamespace(name="deploy", terminal=terminal)


def spec_of(seed: int = 1, dt: float = 0.1, t_final: float = 1.0, **sections) -> Spec:
    return Spec(Dispersion(seed, **sections), dt=dt, t_final=t_final)


# ---------------------------------------------------------------------------- seeds


def reference_word(seed: int, i: int, key: int) -> int:
    return int(np.random.SeedSequence(seed, spawn_key=(i, key)).generate_state(1, np.uint64)[0])


@pytest.mark.parametrize(
    "seed",
    [0, 1, 2026, 2**32 - 1, 2**32, 2**63 + 11, 2**64 + 5, 2**96 - 1, 2**128 + 17, 2**200 + 3],
)
def test_seed_words_equal_seedsequence_bit_for_bit(seed):
    rng = np.random.default_rng(seed % 2**32)
    indices = np.concatenate(
        [
            [0, 1, 2**31, 2**32 - 1, 2**32, 2**32 + 1, 2**40 + 3, 2**63 - 1],
            rng.integers(0, 2**32, 15),
            rng.integers(2**32, 2**63, 15),
        ]
    ).astype(np.int64)
    for key in (0, 1, target_key("params.beta"), 2**32 - 1, 2**32, 2**45 + 9):
        words = seed_words(seed, indices, key)
        assert words.dtype == np.uint64
        assert [int(w) for w in words] == [reference_word(seed, int(i), key) for i in indices]


def test_seed_words_many_random_triples():
    rng = np.random.default_rng(7)
    for _ in range(200):
        seed = int(rng.integers(0, 2**63)) << int(rng.integers(0, 80))
        key = int(rng.integers(0, 2**32))
        i = int(rng.integers(0, 2**63)) >> int(rng.integers(0, 63))
        assert int(seed_words(seed, [i], key)[0]) == reference_word(seed, i, key)


def test_seed_words_mixed_widths_keep_their_order():
    indices = np.array([2**33, 5, 2**40, 0, 7, 2**32], dtype=np.int64)
    words = seed_words(3, indices, 11)
    assert [int(w) for w in words] == [reference_word(3, int(i), 11) for i in indices]
    assert seed_words(3, np.array([], dtype=np.int64), 11).shape == (0,)


def test_uniforms_are_the_documented_map_of_the_words():
    indices = np.arange(0, 5000, 7, dtype=np.int64)
    key = target_key("x0.h")
    words = [reference_word(99, int(i), key) for i in indices]
    expected = [((w >> 11) + 0.5) * 2.0**-53 for w in words]
    u = uniforms(99, indices, key)
    assert u.dtype == np.float64 and u.shape == indices.shape
    assert u.tolist() == expected
    assert np.all((u > 0) & (u < 1))


def test_uniforms_stay_inside_the_open_interval_at_the_extremes():
    u = _open_unit(np.array([0, 2**11 - 1, 2**64 - 1, 2**64 - 2**11], dtype=np.uint64))
    assert u[0] == u[1] == 2.0**-54
    assert u[2] == u[3] == np.nextafter(1.0, 0.0)


def test_uniforms_do_not_depend_on_chunking_or_order():
    key = target_key("params.beta")
    whole = uniforms(5, np.arange(3000), key)
    parts = np.concatenate(
        [
            uniforms(5, np.arange(a, b), key)
            for a, b in [(0, 1), (1, 700), (700, 2999), (2999, 3000)]
        ]
    )
    assert np.array_equal(whole, parts)
    order = np.random.default_rng(0).permutation(3000)
    assert np.array_equal(uniforms(5, order, key), whole[order])


@pytest.mark.parametrize("seed", [-1, 1.5, True, "7", None, np.float64(2.0)])
def test_seeds_must_be_non_negative_integers(seed):
    with pytest.raises(DispersionError, match="non-negative integer"):
        check_seed(seed)
    with pytest.raises(DispersionError, match="non-negative integer"):
        Dispersion(seed)


def test_numpy_integer_seeds_are_accepted():
    assert check_seed(np.int64(12)) == 12
    assert Dispersion(np.uint32(3)).seed == 3


@pytest.mark.parametrize(
    "indices, match",
    [([-1, 2], "non-negative"), ([0.5], "integers"), ([[1, 2]], "1-D")],
)
def test_bad_indices_are_refused(indices, match):
    with pytest.raises(DispersionError, match=match):
        uniforms(1, indices, 0)


def test_bad_keys_are_refused():
    with pytest.raises(DispersionError, match="key"):
        uniforms(1, [0], -3)


# ---------------------------------------------------------------------------- distributions

U = np.array([1e-12, 0.01, 0.3, 0.5, 0.9, 1.0 - 1e-12])


def test_normal_ppf_matches_scipy():
    np.testing.assert_allclose(
        Normal(146.0, 5.0).ppf(U), st.norm.ppf(U, 146.0, 5.0), rtol=1e-14, atol=0
    )
    assert Normal(3.0, 0.0).ppf(U).tolist() == [3.0] * len(U)
    assert Normal(3.0, 0.0).support == (3.0, 3.0)
    assert Normal(3.0, 1.0).support == (-math.inf, math.inf)


def test_uniform_ppf_matches_scipy():
    np.testing.assert_allclose(
        Uniform(0.22, 0.26).ppf(U), st.uniform.ppf(U, 0.22, 0.04), rtol=1e-14, atol=0
    )
    assert Uniform(-1.0, 2.0).support == (-1.0, 2.0)


def test_truncated_normal_ppf_matches_scipy():
    d = TruncatedNormal(1.0, 0.1, 0.7, 1.3)
    expected = st.truncnorm.ppf(U, -3.0, 3.0, loc=1.0, scale=0.1)
    np.testing.assert_allclose(d.ppf(U), expected, rtol=1e-13, atol=0)
    assert np.all((d.ppf(U) >= 0.7) & (d.ppf(U) <= 1.3))
    one_sided = TruncatedNormal(0.0, 1.0, 0.5, 20.0)
    np.testing.assert_allclose(one_sided.ppf(U), st.truncnorm.ppf(U, 0.5, 20.0), rtol=1e-13, atol=0)


def test_choice_ppf_follows_the_cumulative_weights():
    d = Choice([0.9, 1.0, 1.1], weights=[1, 2, 1])
    assert d.probabilities == (0.25, 0.5, 0.25)
    u = np.array([1e-9, 0.2499, 0.2501, 0.7499, 0.7501, 1 - 1e-12])
    assert d.ppf(u).tolist() == [0.9, 0.9, 1.0, 1.0, 1.1, 1.1]
    assert Choice([4.0, 5.0]).probabilities == (0.5, 0.5)
    # a zero weight is never drawn, even at its boundary or last in line
    zero = Choice([1.0, 2.0, 3.0, 4.0], weights=[1, 0, 1, 0])
    assert set(zero.ppf(np.linspace(1e-9, 1 - 1e-12, 10001)).tolist()) == {1.0, 3.0}
    assert zero.ppf([0.5]).tolist() == [3.0]
    assert zero.support == (1.0, 3.0)


def test_constant_ppf():
    assert Constant(7).ppf(np.array([[0.1, 0.2]])).tolist() == [[7.0, 7.0]]
    assert Constant(7).support == (7.0, 7.0)


def test_ppf_keeps_the_shape_of_u():
    u = np.full((2, 3), 0.4)
    for d in (Normal(0, 1), Uniform(0, 1), TruncatedNormal(0, 1, -1, 1), Choice([1, 2])):
        assert d.ppf(u).shape == (2, 3)


def moments(dist) -> tuple[float, float, float]:
    """Closed-form mean, variance and excess kurtosis (scipy's frozen distributions)."""
    if isinstance(dist, Normal):
        frozen = st.norm(dist.mean, dist.std)
    elif isinstance(dist, Uniform):
        frozen = st.uniform(dist.low, dist.high - dist.low)
    else:
        a, b = (dist.low - dist.mean) / dist.std, (dist.high - dist.mean) / dist.std
        frozen = st.truncnorm(a, b, loc=dist.mean, scale=dist.std)
    mean, var, kurt = (float(m) for m in frozen.stats(moments="mvk"))
    return mean, var, kurt


@pytest.mark.parametrize(
    "target, dist",
    [
        ("beta", Normal(146.0, 5.0)),
        ("LD", Uniform(0.22, 0.26)),
        ("k_rho", TruncatedNormal(1.0, 0.1, 0.7, 1.3)),
        ("skewed", TruncatedNormal(0.0, 1.0, -0.5, 3.0)),
    ],
)
def test_large_sample_moments_match_the_closed_forms(target, dist):
    values = Dispersion(2026, params={target: dist}).sample(0, N_MOMENTS)[f"params.{target}"]
    assert values.shape == (N_MOMENTS,) and values.dtype == np.float64
    mean, var, kurt = moments(dist)
    se_mean = math.sqrt(var / N_MOMENTS)
    se_var = math.sqrt((kurt + 2.0) * var**2 / N_MOMENTS)  # (mu4 - sigma^4) / n
    assert abs(values.mean() - mean) < Z * se_mean
    assert abs(values.var(ddof=1) - var) < Z * se_var
    low, high = dist.support
    assert values.min() >= low and values.max() <= high
    cdf = {
        Normal: lambda x: st.norm.cdf(x, dist.mean, dist.std),
        Uniform: lambda x: st.uniform.cdf(x, dist.low, dist.high - dist.low),
    }.get(type(dist))
    if cdf is None:
        a, b = (dist.low - dist.mean) / dist.std, (dist.high - dist.mean) / dist.std
        cdf = lambda x: st.truncnorm.cdf(x, a, b, loc=dist.mean, scale=dist.std)  # noqa: E731
    assert st.kstest(values, cdf).pvalue > 1e-6


def test_large_sample_choice_frequencies():
    d = Choice([0.9, 1.0, 1.1], weights=[1, 2, 1])
    values = Dispersion(3, inputs={"sigma": d}).sample(0, N_MOMENTS)["inputs.sigma"]
    for value, p in zip(d.values, d.probabilities):
        freq = np.mean(values == value)
        assert abs(freq - p) < Z * math.sqrt(p * (1 - p) / N_MOMENTS)
    assert set(values.tolist()) == {0.9, 1.0, 1.1}


# ---------------------------------------------------------------------------- distribution errors


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Normal(0.0, -1.0), "std must be >= 0"),
        (lambda: Normal(math.nan, 1.0), "finite real number"),
        (lambda: Normal(0.0, math.inf), "finite real number"),
        (lambda: Normal(True, 1.0), "finite real number"),
        (lambda: Normal("1", 1.0), "finite real number"),
        (lambda: Uniform(2.0, 1.0), "low must be < high"),
        (lambda: Uniform(1.0, 1.0), "low must be < high"),
        (lambda: Uniform(-1e308, 1e308), "overflows"),
        (lambda: TruncatedNormal(1.0, 0.0, 0.5, 1.5), "std must be > 0"),
        (lambda: TruncatedNormal(1.0, -0.1, 0.5, 1.5), "std must be > 0"),
        (lambda: TruncatedNormal(1.0, 0.1, 1.3, 0.7), "low must be < high"),
        (lambda: TruncatedNormal(0.0, 1.0, 10.0, 11.0), "probability"),
        (lambda: TruncatedNormal(0.0, 1.0, -11.0, -10.0), "probability"),
        (lambda: TruncatedNormal(0.0, 1.0, 0.0, math.inf), "finite"),
        (lambda: Choice([]), "at least one"),
        (lambda: Choice("abc"), "list of numbers"),
        (lambda: Choice([1.0, math.nan]), "finite"),
        (lambda: Choice([1.0, 2.0], weights=[1.0]), "one weight per value"),
        (lambda: Choice([1.0, 2.0], weights=[1.0, -0.5]), ">= 0"),
        (lambda: Choice([1.0, 2.0], weights=[0, 0]), "not all 0"),
        (lambda: Constant(math.inf), "finite"),
    ],
)
def test_bad_distributions_are_refused(make, match):
    with pytest.raises(DispersionError, match=match):
        make()


def test_truncated_normal_keeps_a_small_but_real_tail():
    d = TruncatedNormal(0.0, 1.0, 5.0, 6.0)  # about 2.9e-7 of the mass
    values = d.ppf(U)
    assert np.all((values >= 5.0) & (values <= 6.0))


@pytest.mark.parametrize(
    "value, match",
    [
        ({"dist": "gauss", "mean": 1, "std": 2}, "unknown dist 'gauss'.*'normal'.*'truncnorm'"),
        ({"dist": "normal", "mean": 1, "sd": 2}, "unknown key.*'sd'.*missing key.*'std'"),
        ({"dist": "normal", "mean": 1}, "missing key.*'std'.*takes mean, std"),
        ({"dist": "uniform", "low": 1, "high": 2, "mean": 3}, "unknown key.*'mean'"),
        ({"mean": 1, "std": 2}, "needs the key 'dist'"),
        ({"dist": "choice", "weights": [1]}, "missing key.*'values'.*weights \\(optional\\)"),
        ({"dist": "normal", "mean": 1, "std": -2}, "std must be >= 0"),
        ("1.0", "must be a number or a table"),
        ([1.0, 2.0], "must be a number or a table"),
        (True, "must be a number or a table"),
    ],
)
def test_distribution_from_names_the_place_and_the_allowed(value, match):
    with pytest.raises(DispersionError, match=match) as info:
        distribution_from(value, "params.beta")
    assert str(info.value).startswith("params.beta: ")


def test_distribution_from_reads_every_registered_distribution():
    tables = {
        "normal": {"dist": "normal", "mean": 1.0, "std": 2.0},
        "uniform": {"dist": "uniform", "low": 0.0, "high": 1.0},
        "truncnorm": {"dist": "truncnorm", "mean": 1.0, "std": 0.1, "low": 0.7, "high": 1.3},
        "choice": {"dist": "choice", "values": [1.0, 2.0], "weights": [3.0, 1.0]},
        "constant": {"dist": "constant", "value": 4.0},
    }
    assert set(tables) == set(DISTRIBUTIONS)
    for name, table in tables.items():
        d = distribution_from(table, "x0.h")
        assert type(d) is DISTRIBUTIONS[name]
        assert d.to_dict() == table
        assert distribution_from(d.to_dict(), "x0.h") == d
    assert distribution_from(3, "x0.h") == Constant(3.0)
    assert Choice([1.0, 2.0]).to_dict() == {"dist": "choice", "values": [1.0, 2.0]}


# ---------------------------------------------------------------------------- sampling


def example_dispersion(seed: int = 2026) -> Dispersion:
    return Dispersion(
        seed,
        x0={"gamma": Normal(-0.2705, 0.0017), "h": Constant(125000.0)},
        params={
            "beta": Normal(146.0, 5.0),
            "LD": Uniform(0.22, 0.26),
            "k_rho": TruncatedNormal(1.0, 0.1, 0.7, 1.3),
        },
        inputs={"sigma": Choice([0.9, 1.0, 1.1], weights=[1, 2, 1])},
    )


def test_targets_follow_the_spec_order():
    assert example_dispersion().targets == (
        "x0.gamma",
        "x0.h",
        "params.beta",
        "params.LD",
        "params.k_rho",
        "inputs.sigma",
    )


def test_sample_is_the_same_for_any_chunking_and_order():
    d = example_dispersion()
    whole = d.sample(0, 1000)
    assert list(whole) == list(d.targets)
    first, rest = d.sample(0, 137), d.sample(137, 1000)
    shuffled = {t: np.empty(1000) for t in d.targets}
    for i in np.random.default_rng(1).permutation(1000):
        for t, v in d.sample(int(i), int(i) + 1).items():
            shuffled[t][i] = v[0]
    for t in d.targets:
        assert whole[t].shape == (1000,) and whole[t].dtype == np.float64
        assert np.array_equal(whole[t], np.concatenate([first[t], rest[t]]))
        assert np.array_equal(whole[t], shuffled[t])
    assert all(v.shape == (0,) for v in d.sample(5, 5).values())


def test_adding_a_target_changes_no_other():
    small = Dispersion(9, params={"beta": Normal(146.0, 5.0)}).sample(0, 500)
    large = Dispersion(
        9,
        x0={"gamma": Normal(-0.27, 0.002)},
        params={"LD": Uniform(0.2, 0.3), "beta": Normal(146.0, 5.0)},
        inputs={"sigma": Uniform(0.9, 1.1)},
    ).sample(0, 500)
    assert np.array_equal(small["params.beta"], large["params.beta"])


def test_targets_and_seeds_give_different_streams():
    d = Dispersion(9, params={"a": Normal(0, 1), "b": Normal(0, 1)})
    s = d.sample(0, 2000)
    assert abs(np.corrcoef(s["params.a"], s["params.b"])[0, 1]) < Z / math.sqrt(2000)
    other = Dispersion(10, params={"a": Normal(0, 1)}).sample(0, 2000)["params.a"]
    assert not np.array_equal(other, s["params.a"])


def test_sample_values_are_the_ppf_of_the_uniforms():
    d = example_dispersion(seed=77)
    got = d.sample(10, 20)
    for target, dist in d.items():
        u = uniforms(77, np.arange(10, 20), target_key(target))
        assert np.array_equal(got[target], dist.ppf(u))


@pytest.mark.parametrize("start, stop", [(-1, 3), (5, 2), (0.0, 3), (0, True)])
def test_bad_sample_ranges(start, stop):
    with pytest.raises(DispersionError, match="sample"):
        example_dispersion().sample(start, stop)


def test_dispersion_sections_are_checked_and_frozen():
    with pytest.raises(DispersionError, match=r"\[params\] must be a table"):
        Dispersion(1, params=[("beta", 1.0)])
    with pytest.raises(DispersionError, match="not a model name"):
        Dispersion(1, params={"not a name": 1.0})
    with pytest.raises(DispersionError, match="x0.h: normal: std must be >= 0"):
        Dispersion(1, x0={"h": {"dist": "normal", "mean": 1.0, "std": -1.0}})
    d = Dispersion(1, params={"beta": 2.0})
    assert d.params["beta"] == Constant(2.0)
    with pytest.raises(TypeError):
        d.params["beta"] = Constant(3.0)


def test_targets_sharing_a_crc32_key_are_refused():
    # crc32("params.p8505382") == crc32("params.p14000040"): they would draw the same uniforms
    assert target_key("params.p8505382") == target_key("params.p14000040")
    with pytest.raises(DispersionError, match="share a CRC-32 key"):
        Dispersion(1, params={"p8505382": Normal(0, 1), "p14000040": Normal(0, 1)})


# ---------------------------------------------------------------------------- validation


def test_a_valid_spec_passes_validation():
    model = WithEvents(entry_model(), deploy())
    spec = Spec(example_dispersion(), dt=0.1, t_final=600.0, event="deploy", start="entry")
    spec.validate(model)
    spec_of(params={"LD": Normal(0.24, 0.5)}).validate(model)  # LD may be negative


@pytest.mark.parametrize(
    "sections, match",
    [
        (
            {"x0": {"hh": 1.0}},
            r"x0: model 'mini_entry' has no state 'hh' \(did you mean 'h'\?\)"
            r"; its states are: h, gamma",
        ),
        ({"params": {"betta": 1.0}}, r"params: .*no parameter 'betta' \(did you mean 'beta'"),
        ({"params": {"zzz": 1.0}}, r"params: .*no parameter 'zzz'; its parameters are: beta, LD"),
        ({"inputs": {"sigmaa": 1.0}}, r"inputs: .*no input 'sigmaa' \(did you mean 'sigma'"),
        ({"inputs": {"h": 1.0}}, r"inputs: .*no input 'h'"),
    ],
)
def test_unknown_names_are_refused_with_the_valid_ones(sections, match):
    with pytest.raises(DispersionError, match=match):
        spec_of(**sections).validate(entry_model())


@pytest.mark.parametrize(
    "dist",
    [
        Normal(146.0, 20.0),
        Normal(-1.0, 0.1),
        Uniform(0.0, 2.0),
        Uniform(-1.0, 2.0),
        TruncatedNormal(1.0, 0.5, -0.1, 2.0),
        Choice([0.0, 1.0]),
        Constant(-2.0),
    ],
)
def test_a_positive_parameter_refuses_supports_reaching_zero(dist):
    with pytest.raises(DispersionError, match="params.beta: .*must be positive.*truncnorm"):
        spec_of(params={"beta": dist}).validate(entry_model())


@pytest.mark.parametrize(
    "dist",
    [
        Normal(146.0, 18.25),
        Normal(8.0, 1.0),
        Normal(1.0, 0.0),
        Uniform(1e-3, 2.0),
        TruncatedNormal(1.0, 0.5, 1e-6, 2.0),
        Choice([0.0, 1.0], weights=[0, 1]),
        Constant(2.0),
    ],
)
def test_a_positive_parameter_accepts_positive_supports(dist):
    spec_of(params={"beta": dist}).validate(entry_model())


def test_the_eight_sigma_rule_is_tight():
    with pytest.raises(DispersionError, match="normal needs mean >= 8 std"):
        spec_of(params={"k_rho": Normal(8.0, 1.0 + 1e-12)}).validate(entry_model())


@pytest.mark.parametrize(
    "dist",
    [
        Normal(1.0, 0.1),
        Uniform(0.4, 1.0),
        Uniform(1.0, 1.6),
        TruncatedNormal(1.0, 0.2, 0.4, 1.5),
        Choice([0.9, 1.6]),
        Constant(0.2),
    ],
)
def test_an_input_refuses_supports_leaving_its_bounds(dist):
    with pytest.raises(DispersionError, match=r"inputs.sigma: .*outside the bounds \[0.5, 1.5\]"):
        spec_of(inputs={"sigma": dist}).validate(entry_model())


@pytest.mark.parametrize(
    "dist",
    [
        Uniform(0.5, 1.5),
        TruncatedNormal(1.0, 0.2, 0.6, 1.4),
        Choice([0.5, 1.0, 1.5]),
        Normal(1.0, 0.0),
        Constant(1.5),
    ],
)
def test_an_input_accepts_supports_within_its_bounds(dist):
    spec_of(inputs={"sigma": dist}).validate(entry_model())


def test_an_unbounded_input_takes_any_distribution():
    spec_of(inputs={"u": Normal(0.0, 10.0)}).validate(load_model("double_integrator"))


def test_events_are_checked_by_name():
    model = entry_model()
    spec = Spec(Dispersion(1), dt=0.1, t_final=1.0, event="deploy")
    with pytest.raises(DispersionError, match="no event 'deploy'; its events are: none"):
        spec.validate(model)
    spec.validate(WithEvents(model, deploy()))
    with pytest.raises(DispersionError, match=r"no event 'deploy' \(did you mean 'deploy_"):
        spec.validate(WithEvents(model, SimpleNamespace(name="deploy_chute", terminal=True)))
    with pytest.raises(DispersionError, match="not terminal"):
        spec.validate(WithEvents(model, deploy(terminal=False)))


def test_start_points_are_checked_by_name():
    spec = Spec(Dispersion(1), dt=0.1, t_final=1.0, start="entri")
    with pytest.raises(
        DispersionError,
        match=r"operating point 'entri' \(did you mean 'entry'"
        r"\?\); its operating points are: entry",
    ):
        spec.validate(entry_model())
    with pytest.raises(DispersionError, match="its operating points are: none"):
        spec.validate(entry_model(with_point=False))


def test_a_model_without_operating_points_needs_every_state_and_input():
    model = entry_model(with_point=False)
    partial = spec_of(x0={"h": 1.0}, inputs={"sigma": 1.0})
    with pytest.raises(DispersionError, match="no operating point.*missing: gamma"):
        partial.validate(model)
    full = spec_of(
        x0={"h": Uniform(1.0, 3.0), "gamma": -0.2},
        inputs={"sigma": Choice([0.9, 1.1], weights=[3, 1])},
    )
    full.validate(model)
    x0, u = full.nominal(model)
    assert x0.tolist() == [2.0, -0.2] and u.tolist() == [0.9]


def test_nominal_is_the_start_point_with_the_dispersed_medians():
    model = entry_model()
    x0, u = spec_of().nominal(model)
    assert x0.tolist() == [120000.0, -0.25] and u.tolist() == [1.0]
    x0, u = spec_of(
        x0={"h": 125000.0, "gamma": Normal(-0.27, 0.01)}, inputs={"sigma": Uniform(0.6, 1.4)}
    ).nominal(model)
    assert x0.tolist() == [125000.0, -0.27] and u.tolist() == [1.0]
    assert x0.shape == (2,) and u.shape == (1,)
    x0, u = spec_of(x0={"v": 3.0}).nominal(load_model("double_integrator"))
    assert x0.tolist() == [0.0, 3.0] and u.tolist() == [0.0]
    with pytest.raises(DispersionError, match="no state"):
        spec_of(x0={"w": 3.0}).nominal(model)


@pytest.mark.parametrize(
    "dt, t_final, match",
    [
        (0.0, 1.0, "simulation.dt must be a finite number > 0"),
        (-0.1, 1.0, "simulation.dt must be a finite number > 0"),
        (math.nan, 1.0, "simulation.dt must be a finite number > 0"),
        (0.1, math.inf, "t_final must be a finite"),
        (0.1, 0.05, "t_final must be >= dt"),
        (0.1, -1.0, "t_final must be >= dt"),
        ("0.1", 1.0, "simulation.dt must be a real number"),
    ],
)
def test_bad_simulation_settings(dt, t_final, match):
    with pytest.raises(DispersionError, match=match):
        Spec(Dispersion(1), dt=dt, t_final=t_final)


def test_bad_event_and_start_values():
    with pytest.raises(DispersionError, match="simulation.event must be a name"):
        Spec(Dispersion(1), dt=0.1, t_final=1.0, event="")
    with pytest.raises(DispersionError, match="simulation.start must be a name"):
        Spec(Dispersion(1), dt=0.1, t_final=1.0, start=3)
    with pytest.raises(DispersionError, match="must be a Dispersion"):
        Spec({"seed": 1}, dt=0.1, t_final=1.0)


# ---------------------------------------------------------------------------- files and dicts


def base_dict() -> dict:
    return {"seed": 1, "simulation": {"dt": 0.1, "t_final": 1.0}}


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda d: d.pop("seed"), "no seed: give one"),
        (
            lambda d: d.update(sead=1),
            r"spec: unknown key\(s\) 'sead'; allowed are seed, "
            r"simulation, x0, params, inputs",
        ),
        (
            lambda d: d["simulation"].update(dT=1),
            r"\[simulation\]: unknown key\(s\) 'dT'; "
            r"allowed are dt, t_final, event, start",
        ),
        (lambda d: d.pop("simulation"), r"needs a \[simulation\] table"),
        (lambda d: d["simulation"].pop("t_final"), r"\[simulation\] needs t_final"),
        (lambda d: d.update(params=3.0), r"\[params\] must be a table"),
        (lambda d: d.update(seed=-4), "non-negative integer"),
        (
            lambda d: d.update(params={"beta": {"dist": "normal", "mean": 1, "std": -1}}),
            "params.beta: normal: std must be >= 0",
        ),
    ],
)
def test_bad_spec_mappings(change, match):
    d = base_dict()
    change(d)
    with pytest.raises(DispersionError, match=match):
        Spec.from_dict(d)


def test_dispersion_round_trip():
    d = example_dispersion()
    assert Dispersion.from_dict(d.to_dict()) == d
    assert Dispersion.from_dict(json.loads(json.dumps(d.to_dict()))) == d
    assert d.to_dict()["x0"]["h"] == 125000.0
    assert "inputs" not in Dispersion(1, params={"m": 1.0}).to_dict()
    with pytest.raises(DispersionError, match="unknown key.*'simulation'"):
        Dispersion.from_dict({"seed": 1, "simulation": {}})


def test_spec_round_trip():
    spec = Spec(example_dispersion(), dt=0.1, t_final=600.0, event="deploy", start="entry")
    d = spec.to_dict()
    assert list(d) == ["seed", "simulation", "x0", "params", "inputs"]
    assert d["simulation"] == {"dt": 0.1, "t_final": 600.0, "event": "deploy", "start": "entry"}
    assert Spec.from_dict(d) == spec
    assert load_spec(json.loads(json.dumps(d))) == spec
    bare = Spec(Dispersion(5), dt=1, t_final=2)
    assert bare.to_dict() == {"seed": 5, "simulation": {"dt": 1.0, "t_final": 2.0}}
    assert Spec.from_dict(bare.to_dict()) == bare


def test_the_documented_example_loads_and_round_trips(tmp_path):
    text = example_toml()
    assert "seed = 2026" in text and "[inputs]" in text
    path = tmp_path / "campaign.toml"
    path.write_text(text)
    spec = load_spec(path)
    assert spec == Spec(
        example_dispersion(),
        dt=0.1,
        t_final=600.0,
        event="deploy",
        start="entry",
        footprint=("s", "V"),
    )
    assert spec.to_dict() == tomllib.loads(text)
    assert load_spec(str(path)) == spec
    assert Spec.from_dict(spec.to_dict()) == spec
    # the small test model has no s and V: the example's footprint columns
    with pytest.raises(DispersionError, match="report.footprint: .* no column 's'"):
        spec.validate(WithEvents(entry_model(), deploy()))
    dataclasses.replace(spec, footprint=("h", "x0.gamma")).validate(
        WithEvents(entry_model(), deploy())
    )


def test_a_toml_syntax_error_names_the_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("seed = 1\n[simulation\ndt = 0.1\n")
    with pytest.raises(DispersionError, match="broken.toml is not valid TOML: .*line 2"):
        load_spec(path)


def test_an_invalid_entry_in_a_file_names_the_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[simulation]\ndt = 0.1\nt_final = 1.0\n")
    with pytest.raises(DispersionError, match="bad.toml: the spec has no seed"):
        load_spec(path)


def test_unreadable_sources(tmp_path):
    with pytest.raises(DispersionError, match="cannot read the spec file"):
        load_spec(tmp_path / "missing.toml")
    with pytest.raises(DispersionError, match="cannot read the spec file"):
        load_spec(tmp_path)  # a folder
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(DispersionError, match="cannot read the spec file"):
        load_spec(binary)
    with pytest.raises(DispersionError, match="TOML file path or a mapping"):
        load_spec(42)


def test_a_builtin_spec_loads_by_name():
    by_name = load_spec("mars_entry_edl")
    root = Path(__file__).resolve().parents[2]
    assert by_name == load_spec(root / "models" / "mars_entry_edl.toml")
    by_name.validate(load_model("mars_entry"))
    with pytest.raises(DispersionError, match="cannot read the spec file no_such_spec"):
        load_spec("no_such_spec")
