"""The physics stage: rotations, rigid bodies, actuators and the equations of motion.

Building blocks that write a vehicle's laws in the model stage's vocabulary (states, inputs,
constraints, singularities): :mod:`.rotations` (Euler angles, the transport theorem),
:mod:`.quaternions` (attitude without singularities), :mod:`.rigid_body` (Newton-Euler),
:mod:`.actuators` (thrusters, rotors, loads), :mod:`.eom` (point mass and 6-DOF equations of
motion), :mod:`.planar` (the planar 3-DOF rigid body) and :mod:`.steering` (bicycle
steering conversions).
:meth:`symdyn.Model.from_eom` turns their result into a model.
"""
