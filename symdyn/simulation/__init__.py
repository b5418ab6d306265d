"""The simulation stage: integrate a model in time.

:mod:`.integrators` (Butcher tableaux and the steppers built from them), :mod:`.inputs` (input
laws), :mod:`.simulate` (the fixed-grid driver with events and checks), :mod:`.trajectory` (the
result and its files), :mod:`.casadi_integrators` (CasADi's integrators as peers) and
:mod:`.compare` (methods side by side against references).
"""
