"""The simulation stage: integrate a model in time.

:mod:`.integrators` (Butcher tableaux and the steppers built from them), :mod:`.inputs` (input
laws), :mod:`.driver` (the fixed-grid driver with terminal events, which ``simulate`` and the
Monte-Carlo propagation share), :mod:`.event_location` (the crossing step and the crossing on
the step's Hermite cubic), :mod:`.simulate` (a model, an initial state and an input law on the
driver, with its checks), :mod:`.trajectory` (the result and its files),
:mod:`.casadi_integrators` (CasADi's integrators as peers) and :mod:`.compare` (methods side
by side against references).
"""
