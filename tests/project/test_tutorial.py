"""The tutorial docs/tutorial/own-vehicle.md runs, and what it claims holds.

The page is a MyST notebook that myst-nb executes when the documentation is built. This test
does the same without Sphinx: it takes the ``{code-cell}`` cells of the page in order, runs
them in one namespace in a temporary folder (headless matplotlib), and checks the facts the
page states against closed forms, reading the page's own variables (``trimmed``, ``K``,
``traj``, ``data``, ...).
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

PAGE = Path(__file__).resolve().parents[2] / "docs" / "tutorial" / "own-vehicle.md"

#: A code cell: the fence line ```{code-cell} ipython3, optional ``:key: value`` option lines,
#: the code, and the closing fence.
_CELL = re.compile(r"^```\{code-cell\}[^\n]*\n(.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)

# The page's model: hover thrust m g at the default mass and lunar gravity.
MASS, GRAVITY = 600.0, 1.62


def code_cells(text: str) -> list[str]:
    """The sources of the ``{code-cell}`` cells of a MyST notebook, in order, without the
    cell options (``:tags: [...]`` lines at the top of a cell)."""
    cells = []
    for body in _CELL.findall(text):
        lines = body.splitlines()
        while lines and re.match(r"^:\w[\w-]*:", lines[0]):
            lines.pop(0)
        cells.append("\n".join(lines) + "\n")
    return cells


def test_code_cells_are_found_without_their_options() -> None:
    text = (
        "prose\n```{code-cell} ipython3\n:tags: [hide-input]\nx = 1\n```\n"
        "```python\nnot = 'a cell'\n```\n```{code-cell} ipython3\ny = x + 1\n```\n"
    )
    assert code_cells(text) == ["x = 1\n", "y = x + 1\n"]


@pytest.fixture(scope="module")
def tutorial(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The namespace after every cell of the page ran, in a temporary working folder."""
    import matplotlib

    matplotlib.use("Agg")  # headless, as MPLBACKEND=Agg
    import matplotlib.pyplot as plt

    cells = code_cells(PAGE.read_text(encoding="utf-8"))
    assert len(cells) >= 10, f"expected the tutorial's cells, found {len(cells)}"
    folder = tmp_path_factory.mktemp("tutorial")
    namespace: dict[str, Any] = {"__name__": "__tutorial__"}
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("MPLBACKEND", "Agg")
        patch.chdir(folder)
        # the page sets NumPy's print options: restored afterwards (np.printoptions), so that
        # no later test or doctest prints with them
        with np.printoptions(), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for number, source in enumerate(cells, 1):
                code = compile(source, f"{PAGE.name}, cell {number}", "exec")
                exec(code, namespace)  # noqa: S102 (the project's own page)
        # symdyn's own warnings only: a library's deprecation notice is not the page's business
        namespace["_warnings"] = [
            w.category.__name__ for w in caught if w.category.__module__.startswith("symdyn")
        ]
        namespace["_figures"] = len(plt.get_fignums())
        plt.close("all")
    return namespace


def test_the_page_draws_its_figures(tutorial: dict[str, Any]) -> None:
    # no timing is asserted (a loaded machine is slower, not wrong): about 15 s on 2 cores
    assert tutorial["_figures"] == 2  # the closed-loop response and the campaign


def test_the_only_warning_is_the_saturation_the_page_explains(tutorial: dict[str, Any]) -> None:
    assert tutorial["_warnings"] == ["SaturationWarning"]


def test_a_thruster_with_a_symbolic_direction_is_refused(tutorial: dict[str, Any]) -> None:
    assert [i.name for i in tutorial["fixed_engine"].inputs] == ["T"]
    # the page's cell keeps the refusal's message (it is not defined if nothing was refused)
    assert "not declared: delta" in tutorial["refusal"]


def test_trim_finds_the_weight_from_a_zero_start(tutorial: dict[str, Any]) -> None:
    trimmed = tutorial["trimmed"]
    assert trimmed.start == {"T": 0.0, "delta": 0.0}
    assert any("from 0" in note for note in trimmed.notes)
    # f's rows are accelerations of the order of g = 1.62 m/s^2; the solver ends at rounding
    # (1e-16 here), so 1e-9 is far above rounding and far below any physical acceleration
    assert trimmed.residual < 1e-9
    # T = m g: the same least squares, relative to the weight (rounding is 1e-16)
    assert trimmed.u["T"] == pytest.approx(MASS * GRAVITY, rel=1e-9)
    assert abs(trimmed.u["delta"]) < 1e-9  # rad: a centred gimbal, to the same accuracy


def test_the_vertical_lqr_gains_have_the_closed_form(tutorial: dict[str, Any]) -> None:
    K, Q, R = tutorial["K"], tutorial["Q"], tutorial["R"]
    k_y = np.sqrt(Q[1, 1] / R[0, 0])  # y'' = dT / m: k_y = sqrt(q_y / r_T)
    k_vy = np.sqrt(Q[4, 4] / R[0, 0] + 2 * MASS * k_y)  # k_vy = sqrt(q_vy / r_T + 2 m k_y)
    # python-control's Riccati solver is accurate to about 1e-12 relative on this
    # well-conditioned 6-state problem; 1e-8 leaves room for other LAPACK builds
    assert K[0, 1] == pytest.approx(k_y, rel=1e-8)
    assert K[0, 4] == pytest.approx(k_vy, rel=1e-8)
    # the page says the channels decouple at hover: the thrust ignores the lateral states and
    # the gimbal the vertical ones (zero up to the solver's rounding, relative to |K| ~ 1e3)
    assert np.abs(K[0, [0, 2, 3, 5]]).max() < 1e-8 * np.abs(K).max()
    assert np.abs(K[1, [1, 4]]).max() < 1e-8 * np.abs(K).max()
    assert np.all(tutorial["E"].real < 0)


def test_the_discrete_gain_approaches_the_continuous_one(tutorial: dict[str, Any]) -> None:
    K, Kd, Kd_fast = tutorial["K"], tutorial["Kd"], tutorial["Kd_fast"]
    scale = np.abs(K).max()
    # holding the command for dt changes the gain by O(dt): a few percent at 50 ms (the page
    # says "a little smaller") and under 0.5 % at 1 ms, where the page says they agree closely
    assert 0.01 < np.abs(Kd - K).max() / scale < 0.1
    assert np.abs(Kd_fast - K).max() / scale < 5e-3
    # "a little smaller": no entry of the 20 Hz gain is larger than the continuous one
    assert np.all(np.abs(Kd) <= np.abs(K) + 1e-9 * scale)  # 1e-9: the zero entries' rounding
    assert np.all(np.abs(tutorial["Ed"]) < 1.0)  # the discrete loop is stable


def test_the_closed_loop_saturates_and_returns_to_hover(tutorial: dict[str, Any]) -> None:
    traj, law = tutorial["traj"], tutorial["law"]
    delta_max = np.deg2rad(10.0)
    # the page's numbers for the first command: about 2470 N and about 32 degrees
    T0, delta0 = law(0.0, traj.x[0])
    assert T0 == pytest.approx(2470.0, abs=5.0)
    assert np.rad2deg(abs(delta0)) == pytest.approx(32.0, abs=0.5)
    T_clipped = traj.saturated[:, traj.input_names.index("T")]
    delta_clipped = traj.saturated[:, traj.input_names.index("delta")]
    # clipped from the start: T at 2000 N for the first quarter second, delta at its stop for
    # the first 0.1 s (grid times 0, 0.05, ... of dt = 0.05 s; exact grid values, no tolerance)
    assert traj.t[T_clipped].tolist() == pytest.approx([0.0, 0.05, 0.1, 0.15, 0.2, 0.25])
    assert np.all(traj.input("T")[T_clipped] == 2000.0)
    assert traj.t[delta_clipped].tolist() == pytest.approx([0.0, 0.05, 0.1])
    assert np.all(np.abs(traj.input("delta")[delta_clipped]) == pytest.approx(delta_max))
    # "the lean reaches about 10.6 degrees": the page rounds to 0.1 degree
    assert np.rad2deg(np.abs(traj.state("theta")).max()) == pytest.approx(10.6, abs=0.05)
    # "within 1e-4 of hover after 40 s": the slowest closed-loop mode decays as exp(-0.29 t),
    # so a 5 m offset is down to about 5 m * 1e-5 = 5e-5 (6e-5 m in x here, deterministic up
    # to rounding); the page's bound is the test's
    assert np.abs(traj.x_final).max() < 1e-4


def test_the_compiled_model_agrees_with_the_symbolic_one(tutorial: dict[str, Any]) -> None:
    if tutorial["compiled"] is None:
        pytest.skip("no C compiler: the page skipped compiling")
    # f is of order 1 (accelerations ~ T/m ~ 1.5 m/s^2): both evaluate the same expressions in
    # IEEE double, so they differ by a few rounding steps, 1e-12 is a thousand times that
    assert tutorial["f_gap"] < 1e-12
    assert tutorial["zoh_gap"] < 1e-12  # entries of Ad, Bd are at most 1; the same rounding


def test_the_campaign_settles_where_the_closed_form_says(tutorial: dict[str, Any]) -> None:
    data, K = tutorial["data"], tutorial["K"]
    assert len(data) == 500
    assert set(np.asarray(data["status"]).tolist()) == {2}  # no_event: all ran to t_final
    mass = np.asarray(data["params.m"])
    assert mass.min() >= 540.0 and mass.max() <= 660.0
    y_inf = -(mass - MASS) * GRAVITY / K[0, 1]
    # the vertical loop's slowest mode has a real part of about -0.7 1/s for these masses, so
    # after 60 s its transient is down by e^-40; the lateral residual (theta ~ 1e-8 rad) enters
    # the vertical force only through cos(theta + delta) - 1 ~ 1e-16; what remains is RK4's
    # rounding over 1200 steps (1e-15 m here): 1e-9 m is far above it and far below the
    # offsets themselves (up to 0.19 m)
    assert np.abs(np.asarray(data["y"]) - y_inf).max() < 1e-9
    # the lateral channel's slowest mode, exp(-0.29 t), leaves about 1e-7 of offsets of up to
    # 7 m after 60 s (3e-7 m here); 1e-4 m bounds a converged lateral loop with margin
    assert np.abs(np.asarray(data["x"])).max() < 1e-4
    # the spread is the mass spread times g / k_y (uniform: std = 120 kg / sqrt(12)); the
    # sample std of 500 uniform draws has a relative standard error of sqrt(0.8 / (4 * 500))
    # = 2 %, so 10 % is five of them
    expected_std = 120.0 / np.sqrt(12.0) * GRAVITY / K[0, 1]
    assert np.std(np.asarray(data["y"]), ddof=1) == pytest.approx(expected_std, rel=0.1)
