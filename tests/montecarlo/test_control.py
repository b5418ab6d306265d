"""Closed-loop campaigns: ``[control]`` in the spec (an LQR or a given gain about a point).

References:
- the batch kernel wired by hand (``BatchKernel.run(feedback=(u0, K, x_ref))`` with the gain of
  ``symdyn.lqr``), which the campaign must equal to 1e-12 (the same C, the same flags: in
  practice the same bits);
- the linear closed loop ``e^{(A - B K) t}`` (scipy's expm), whose infinity norm bounds the
  linear response: every sample must end inside that bound (times a margin for the
  nonlinearity at the attitude dispersed, 0.1 rad, whose second-order terms are about a tenth);
- the NumPy engine against the C engine (1e-12: the same sums, FMA contraction aside), and
  NumPy against itself in other chunks (bit for bit: a sample's numbers are its own).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import symdyn
from symdyn.compiled import has_compiler
from symdyn.errors import DispersionError
from symdyn.montecarlo import ControlSpec, load_campaign, load_spec, run_campaign

needs_cc = pytest.mark.skipif(not has_compiler(), reason="no C compiler")

DT, T_FINAL = 0.01, 5.0
HOVER = {
    "seed": 5,
    "simulation": {"dt": DT, "t_final": T_FINAL, "start": "hover"},
    "x0": {"x": {"dist": "normal", "mean": 0.0, "std": 0.5},
           "z": {"dist": "normal", "mean": 0.0, "std": 0.5},
           "phi": {"dist": "normal", "mean": 0.0, "std": 0.1}},
    "control": {"at": "hover", "lqr": {"Q": [1.0] * 12, "R": {f"T{i}": 1.0 for i in range(1, 5)}}},
}  # fmt: skip


def _run(model, spec, tmp_path, name, **kwargs):
    out = tmp_path / name
    run_campaign(model, load_spec(spec), out=out, **kwargs)
    return load_campaign(out).columns


def _states(columns, model):
    return np.column_stack([columns[s] for s in model.state_names])


@needs_cc
def test_lqr_hover_converges_in_every_sample_and_is_the_kernel_wired_by_hand(tmp_path):
    quad = symdyn.load_model("quadrotor")
    table = _run(quad, HOVER, tmp_path, "c", n=300, backend="c")
    assert np.all(table["status"] == 2)  # no_event: every sample flew the 5 s
    assert not table["clipped"].any()  # a hover this close never meets the thrust bounds
    x_ref, u0 = quad.operating_point_values("hover")
    X0 = np.tile(x_ref, (300, 1))
    for name in ("x", "z", "phi"):
        X0[:, quad.state_names.index(name)] = table[f"x0.{name}"]
    lin = symdyn.linearize(quad, "hover")
    K, _, _ = symdyn.lqr(lin, np.eye(12), np.eye(4))
    kernel = symdyn.compiled.BatchKernel.build(quad)
    by_hand = kernel.run(X0, dt=DT, n_steps=500, feedback=(u0, K, x_ref), bounds=True).final
    assert np.max(np.abs(_states(table, quad) - by_hand)) <= 1e-12
    # the linear closed loop bounds the response: |x(T) - x_ref| <= |e^{Acl T}| |x0 - x_ref|
    Acl = np.asarray(lin.A, dtype=float) - np.asarray(lin.B, dtype=float) @ K
    bound = np.linalg.norm(scipy.linalg.expm(Acl * T_FINAL), np.inf)
    start = np.abs(X0 - x_ref).max(axis=1)
    end = np.abs(_states(table, quad) - x_ref).max(axis=1)
    assert np.all(end <= 1.5 * bound * start), np.max(end / (bound * start))
    assert bound < 0.05  # the loop regulates: what is left after 5 s is a few per cent


@needs_cc
def test_saturated_feedback_agrees_between_engines_and_is_counted(tmp_path):
    quad = symdyn.load_model("quadrotor")
    spec = {**HOVER, "x0": {"z": {"dist": "normal", "mean": 0.0, "std": 2.0}},
            "control": {"at": "hover", "lqr": {"Q": [1.0] * 12, "R": [0.1] * 4}}}  # fmt: skip
    spec["simulation"] = {**spec["simulation"], "t_final": 1.0}
    c = _run(quad, spec, tmp_path, "c", n=200, backend="c")
    numpy = _run(quad, spec, tmp_path, "numpy", n=200, backend="numpy")
    assert 20 < c["clipped"].sum() < 100  # a sample far above hover asks for thrust below 0
    assert np.array_equal(c["clipped"], numpy["clipped"])
    assert np.max(np.abs(_states(c, quad) - _states(numpy, quad))) <= 1e-12
    chunked = _run(quad, spec, tmp_path, "chunked", n=200, backend="numpy", chunk=64)
    assert np.array_equal(_states(chunked, quad), _states(numpy, quad), equal_nan=True)


@needs_cc
def test_a_given_gain_to_a_terminal_event_agrees_between_engines(tmp_path):
    """mars_entry to its parachute deployment with a bank feedback on the flight-path angle:
    the kernel locates the event in C, NumPy between segments (the documented agreement of
    the two event paths: 1e-9 s)."""
    entry = symdyn.load_model("mars_entry")
    spec = load_spec("mars_entry_edl").to_dict()
    del spec["inputs"]  # the feedback gives the bank angle
    spec["control"] = {"at": "entry", "K": [[0.0, 0.0, -2.0, 0.0]]}  # bank up as gamma falls
    c = _run(entry, spec, tmp_path, "c", n=100, backend="c")
    numpy = _run(entry, spec, tmp_path, "numpy", n=100, backend="numpy")
    assert np.all(c["status"] == 0) and np.array_equal(c["status"], numpy["status"])
    assert np.max(np.abs(c["t_end"] - numpy["t_end"])) < 1e-9
    assert np.array_equal(c["clipped"], numpy["clipped"])
    open_loop = _run(entry, load_spec("mars_entry_edl").to_dict(), tmp_path, "open", n=100,
                     backend="c")  # fmt: skip
    assert "clipped" not in open_loop  # the column belongs to closed-loop campaigns


def test_the_step_check_judges_the_closed_loop(tmp_path):
    """A gain this high makes the hover's closed loop fast (eigenvalues near -2.8e4 1/s):
    the campaign's dt of 10 ms is refused before any work, as RK4 would blow up; the same
    spec without the controller passes the check."""
    quad = symdyn.load_model("quadrotor")
    fast = {**HOVER, "control": {"at": "hover", "lqr": {"Q": [1.0] * 12, "R": [1e-6] * 4}}}
    with pytest.raises(symdyn.errors.UnstableStepError, match="lambda = -28284"):
        run_campaign(quad, load_spec(fast), 10, tmp_path / "fast")
    assert not (tmp_path / "fast").exists() or not list((tmp_path / "fast").glob("chunks/*"))
    open_loop = {k: v for k, v in fast.items() if k != "control"}
    run_campaign(quad, load_spec(open_loop), 10, tmp_path / "open")


@pytest.mark.parametrize(
    ("control", "match"),
    [
        ({"at": "cruise", "K": [[0.0] * 12] * 4}, "no operating point 'cruise'"),
        ({"at": "hover", "K": [[0.0] * 12] * 3}, "K must be 4 rows of 12"),
        ({"at": "hover"}, "needs lqr"),
        ({"at": "hover", "K": [[0.0] * 12] * 4, "lqr": {"Q": [1.0] * 12, "R": [1.0] * 4}},
         "one of them"),
        ({"at": "hover", "lqr": {"Q": [1.0] * 12}}, "needs both Q and R"),
        ({"at": "hover", "lqr": {"Q": {"w": 1.0}, "R": [1.0] * 4}}, "names 'w'"),
        ({"at": "hover", "lqr": {"Q": [1.0] * 12, "R": {"T1": 1.0}}}, "missing: T2, T3, T4"),
        ({"at": "hover", "lqr": {"Q": [1.0] * 11, "R": [1.0] * 4}}, "12 finite numbers"),
        ({"at": "hover", "lqr": {"Q": [1.0] * 12, "R": [-1.0] * 4}}, r"\[control\] lqr:"),
        ({"at": "hover", "gain": 1.0}, "gain"),
    ],
)  # fmt: skip
def test_bad_control_sections_are_refused_before_any_work(control, match):
    quad = symdyn.load_model("quadrotor")
    with pytest.raises(DispersionError, match=match):
        load_spec({**HOVER, "control": control}).validate(quad)


def test_inputs_and_control_exclude_each_other_and_the_section_round_trips():
    spec = {**HOVER, "inputs": {"T1": 1.0}}
    with pytest.raises(DispersionError, match=r"\[inputs\] and \[control\]"):
        load_spec(spec)
    again = load_spec(load_spec(HOVER).to_dict())
    assert again == load_spec(HOVER) and isinstance(again.control, ControlSpec)
    built_in = load_spec("quadrotor_hover_lqr")  # models/quadrotor_hover_lqr.toml
    built_in.validate(symdyn.load_model("quadrotor"))
    assert built_in.control == ControlSpec("hover", Q=[1.0] * 12, R=[1.0] * 4)
