"""symdyn: symbolic-to-numeric modelling of vehicle motion.

Data flows one way: a vehicle described by its physics (rotations, rigid-body laws, actuators)
-> a :class:`Model` with ``f(t, x, u, p)`` -> linearisation, discretisation, simulation and
generated code.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from .actuators import AbstractLoad as AbstractLoad
from .actuators import BodyKinematics as BodyKinematics
from .actuators import ForceInput as ForceInput
from .actuators import Gravity as Gravity
from .actuators import LinearDrag as LinearDrag
from .actuators import Rotor as Rotor
from .actuators import Thruster as Thruster
from .actuators import Wrench as Wrench
from .actuators import rotor_orientation as rotor_orientation
from .actuators import total_wrench as total_wrench
from .backends import NumpyRHS as NumpyRHS
from .backends import ParametricRHS as ParametricRHS
from .backends import casadi_jacobians as casadi_jacobians
from .backends import casadi_rhs as casadi_rhs
from .backends import casadi_symbols as casadi_symbols
from .backends import numpy_rhs as numpy_rhs
from .backends import parametric_rhs as parametric_rhs
from .backends import to_casadi as to_casadi
from .compare import Comparison as Comparison
from .compare import compare as compare
from .constraints import Constraint as Constraint
from .constraints import Singularity as Singularity
from .discretize import Discretization as Discretization
from .discretize import discretize as discretize
from .discretize import discretize_linearization as discretize_linearization
from .discretize import discretize_symbolic as discretize_symbolic
from .eom import EquationsOfMotion as EquationsOfMotion
from .eom import point_mass as point_mass
from .eom import rigid_body_6dof as rigid_body_6dof
from .errors import BatchError as BatchError
from .errors import BudgetError as BudgetError
from .errors import CampaignError as CampaignError
from .errors import CampaignInterrupted as CampaignInterrupted
from .errors import DispersionError as DispersionError
from .errors import DivergenceError as DivergenceError
from .errors import EventError as EventError
from .errors import ExpressionError as ExpressionError
from .errors import GimbalLockError as GimbalLockError
from .errors import InputSpecError as InputSpecError
from .errors import MissingFunctionError as MissingFunctionError
from .errors import MissingJacobianError as MissingJacobianError
from .errors import ModelError as ModelError
from .errors import ModelFileNotFoundError as ModelFileNotFoundError
from .errors import NewtonError as NewtonError
from .errors import NoClosedFormError as NoClosedFormError
from .errors import NonFiniteError as NonFiniteError
from .errors import ParameterError as ParameterError
from .errors import ShapeError as ShapeError
from .errors import SingularityError as SingularityError
from .errors import SymbolicBudgetExceeded as SymbolicBudgetExceeded
from .errors import SymbolicMatrixError as SymbolicMatrixError
from .errors import SymdynError as SymdynError
from .errors import TableauError as TableauError
from .errors import TimeStepError as TimeStepError
from .errors import TrajectoryFileError as TrajectoryFileError
from .errors import TrimError as TrimError
from .errors import UndeclaredNameError as UndeclaredNameError
from .errors import UndeclaredSymbolError as UndeclaredSymbolError
from .errors import UnknownMethodError as UnknownMethodError
from .errors import UnknownModelError as UnknownModelError
from .errors import UnsupportedExpressionError as UnsupportedExpressionError
from .errors import UntranslatableError as UntranslatableError
from .events import Event as Event
from .expm import ExpmBlock as ExpmBlock
from .expm import expm_numeric as expm_numeric
from .expm import expm_plan as expm_plan
from .expm import expm_symbolic as expm_symbolic
from .expressions import parse_expression as parse_expression
from .inputs import AbstractInput as AbstractInput
from .inputs import ClosedLoop as ClosedLoop
from .inputs import LinearFeedback as LinearFeedback
from .inputs import OpenLoop as OpenLoop
from .inputs import Sampled as Sampled
from .inputs import Saturated as Saturated
from .inputs import as_input as as_input
from .integrators import get_stepper as get_stepper
from .integrators import integrate_fixed as integrate_fixed
from .integrators import stiffness_hint as stiffness_hint
from .interop.control import dlqr as dlqr
from .interop.control import lqr as lqr
from .interop.control import to_nlsys as to_nlsys
from .interop.control import to_ss as to_ss
from .linearize import Linearization as Linearization
from .linearize import NonEquilibriumWarning as NonEquilibriumWarning
from .linearize import linearize as linearize
from .linearize import linearize_symbolic as linearize_symbolic
from .lti import lti_response as lti_response
from .lti import lti_response_of as lti_response_of
from .lti import superposition_gap as superposition_gap
from .model import TIME as TIME
from .model import Model as Model
from .model import OperatingPoint as OperatingPoint
from .registry import list_models as list_models
from .registry import load_model as load_model
from .rigid_body import RigidBody as RigidBody
from .rigid_body import inertia_tensor as inertia_tensor
from .rigid_body import transport_theorem as transport_theorem
from .rotations import R1 as R1
from .rotations import R2 as R2
from .rotations import R3 as R3
from .rotations import dcm_321 as dcm_321
from .rotations import euler_rate_matrix as euler_rate_matrix
from .simulate import SaturationWarning as SaturationWarning
from .simulate import simulate as simulate
from .steering import curvature_to_steering as curvature_to_steering
from .steering import curvature_to_turn_rate as curvature_to_turn_rate
from .steering import planar_velocity as planar_velocity
from .steering import steering_to_curvature as steering_to_curvature
from .steering import steering_to_turn_rate as steering_to_turn_rate
from .steering import turn_rate_to_curvature as turn_rate_to_curvature
from .steering import turn_rate_to_steering as turn_rate_to_steering
from .trajectory import Trajectory as Trajectory
from .trim import Trim as Trim
from .trim import trim as trim
from .variables import Input as Input
from .variables import Parameter as Parameter
from .variables import State as State

try:
    __version__ = version("symdyn")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = [
    "AbstractInput", "AbstractLoad", "as_input", "BatchError", "BodyKinematics", "BudgetError",
    "CampaignError", "CampaignInterrupted", "casadi_jacobians", "casadi_rhs", "casadi_symbols",
    "ClosedLoop", "compare", "Comparison", "Constraint", "curvature_to_steering",
    "curvature_to_turn_rate", "dcm_321", "Discretization", "discretize",
    "discretize_linearization", "discretize_symbolic", "DispersionError", "DivergenceError",
    "dlqr", "EquationsOfMotion", "euler_rate_matrix", "Event", "EventError", "expm_numeric",
    "expm_plan", "expm_symbolic", "ExpmBlock", "ExpressionError", "ForceInput", "get_stepper",
    "GimbalLockError", "Gravity", "inertia_tensor", "Input", "InputSpecError",
    "integrate_fixed", "LinearDrag", "LinearFeedback", "Linearization", "linearize",
    "linearize_symbolic", "list_models", "load_model", "lqr", "lti_response", "lti_response_of",
    "MissingFunctionError", "MissingJacobianError", "Model", "ModelError",
    "ModelFileNotFoundError", "NewtonError", "NoClosedFormError", "NonEquilibriumWarning",
    "NonFiniteError", "numpy_rhs", "NumpyRHS",
    "OpenLoop", "OperatingPoint", "Parameter", "ParameterError", "parametric_rhs",
    "ParametricRHS", "parse_expression", "planar_velocity", "point_mass", "R1", "R2", "R3",
    "rigid_body_6dof", "RigidBody", "Rotor", "rotor_orientation", "Sampled", "Saturated",
    "SaturationWarning", "ShapeError", "simulate", "Singularity", "SingularityError", "State",
    "steering_to_curvature", "steering_to_turn_rate", "stiffness_hint", "superposition_gap",
    "SymbolicBudgetExceeded", "SymbolicMatrixError", "SymdynError", "TableauError", "Thruster",
    "TIME", "TimeStepError", "to_casadi", "to_nlsys", "to_ss", "total_wrench", "Trajectory",
    "TrajectoryFileError", "transport_theorem", "Trim", "trim", "TrimError",
    "turn_rate_to_curvature", "turn_rate_to_steering", "UndeclaredNameError",
    "UndeclaredSymbolError", "UnknownMethodError", "UnknownModelError",
    "UnsupportedExpressionError", "UntranslatableError", "Wrench", "__version__",
]  # fmt: skip
