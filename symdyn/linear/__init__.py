"""The linear stage: from ``f`` to A, B, their exponentials and discrete maps.

:mod:`.trim` finds operating points, :mod:`.linearize` gives A and B (exact Jacobians),
:mod:`.error_state` the same in a quaternion's 3-dimensional attitude error,
:mod:`.expm` the matrix exponential (numeric and exact), :mod:`.discretize` Ad, Bd (ZOH, FOH,
Euler), :mod:`.noise` the process noise's Qd by Van Loan's method (numeric and exact),
:mod:`.lti` closed-form responses and :mod:`.accuracy` how far the linearisation holds.
"""
