"""The model stage: a vehicle's states, inputs, parameters and ``f(t, x, u, p)``.

What a model is made of (:mod:`.variables`, :mod:`.expressions`, :mod:`.constraints`,
:mod:`.events`), the :class:`~symdyn.model.model.Model` itself with its operating points
(:mod:`.operating_point`), the registry of model files (:mod:`.registry`) and the model's
readable printouts (:mod:`.printing`). The physics building blocks (:mod:`symdyn.physics`) are
written in this stage's vocabulary; everything numeric sits above it.
"""
