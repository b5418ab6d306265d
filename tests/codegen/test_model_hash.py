"""One model hash: the Monte-Carlo fingerprint is the generated headers' model_hash."""

from __future__ import annotations

import sympy as sp

import symdyn
from symdyn.codegen.header import header_lines, model_hash
from symdyn.montecarlo.runner import model_fingerprint


def falling(
    *,
    upper: float = 1.0,
    ground: float = 0.0,
    k: float = 0.5,
    description: str = "",
    options: dict | None = None,
) -> symdyn.Model:
    h, v, a, kk = sp.symbols("h v a k")
    return symdyn.Model(
        "falling", [symdyn.State("h"), symdyn.State("v")], [symdyn.Input("a", upper=upper)],
        [symdyn.Parameter("k", k)], [v, a - kk * v], description=description,
        events=(symdyn.Event("ground", h - ground, direction=-1),), options=options or {},
    )  # fmt: skip


def test_the_fingerprint_is_model_hash_with_bounds_and_events():
    model = falling()
    fingerprint = model_fingerprint(model)
    assert len(fingerprint) == 16
    assert fingerprint != model_hash(model, "montecarlo", model.param_values())
    assert model_hash(model, "c", None) in header_lines(model, "c", None)[1]


def test_the_fingerprint_follows_what_determines_the_numbers():
    reference = model_fingerprint(falling())
    assert model_fingerprint(falling(description="another text")) == reference
    for changed in (falling(upper=2.0), falling(ground=1.0), falling(k=0.25),
                    falling(options={"method": "rk4"})):  # fmt: skip
        assert model_fingerprint(changed) != reference
