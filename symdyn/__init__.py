"""symdyn: symbolic-to-numeric modelling of vehicle motion.

Data flows one way: a vehicle described by its physics (rotations, rigid-body laws, actuators)
-> a :class:`Model` with ``f(t, x, u, p)`` -> linearisation, discretisation, simulation and
generated code.

The re-exports are lazy (PEP 562): ``import symdyn`` imports none of the stages, and
``symdyn.Model`` (or ``from symdyn import Model``) imports the module that defines it on first
use, so the command line and a script that needs one stage pay for that stage only (sympy,
scipy and CasADi are imported by the stages that use them). The ``TYPE_CHECKING`` block names
every re-export for static tools; :data:`_EXPORTS` is the same list for the interpreter
(tests/project/test_startup.py keeps them equal).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ._version import __version__ as __version__
    from .errors import BatchError as BatchError
    from .errors import BudgetError as BudgetError
    from .errors import CampaignError as CampaignError
    from .errors import CampaignInterrupted as CampaignInterrupted
    from .errors import DispersionError as DispersionError
    from .errors import DivergenceError as DivergenceError
    from .errors import EventError as EventError
    from .errors import ExpressionError as ExpressionError
    from .errors import GimbalLockError as GimbalLockError
    from .errors import InfeasiblePointError as InfeasiblePointError
    from .errors import InputSpecError as InputSpecError
    from .errors import IntegratorError as IntegratorError
    from .errors import MissingFunctionError as MissingFunctionError
    from .errors import MissingJacobianError as MissingJacobianError
    from .errors import ModelError as ModelError
    from .errors import ModelFileNotFoundError as ModelFileNotFoundError
    from .errors import NewtonError as NewtonError
    from .errors import NoClosedFormError as NoClosedFormError
    from .errors import NonFiniteError as NonFiniteError
    from .errors import NoStructuralRuleError as NoStructuralRuleError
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
    from .errors import UnstableStepError as UnstableStepError
    from .errors import UnsupportedExpressionError as UnsupportedExpressionError
    from .errors import UntranslatableError as UntranslatableError
    from .estimation import Estimate as Estimate
    from .estimation import ExtendedKalmanFilter as ExtendedKalmanFilter
    from .estimation import KalmanFilter as KalmanFilter
    from .estimation import UnscentedKalmanFilter as UnscentedKalmanFilter
    from .interop.control import Observability as Observability
    from .interop.control import dlqe as dlqe
    from .interop.control import dlqr as dlqr
    from .interop.control import lqr as lqr
    from .interop.control import observability as observability
    from .interop.control import to_nlsys as to_nlsys
    from .interop.control import to_ss as to_ss
    from .linear.discretize import Discretization as Discretization
    from .linear.discretize import discretize as discretize
    from .linear.discretize import discretize_linearization as discretize_linearization
    from .linear.discretize import discretize_symbolic as discretize_symbolic
    from .linear.error_state import attitude_error as attitude_error
    from .linear.error_state import linearize_error_state as linearize_error_state
    from .linear.expm import ExpmBlock as ExpmBlock
    from .linear.expm import expm_numeric as expm_numeric
    from .linear.expm import expm_plan as expm_plan
    from .linear.expm import expm_symbolic as expm_symbolic
    from .linear.linearize import Linearization as Linearization
    from .linear.linearize import NonEquilibriumWarning as NonEquilibriumWarning
    from .linear.linearize import linearize as linearize
    from .linear.linearize import linearize_symbolic as linearize_symbolic
    from .linear.lti import lti_response as lti_response
    from .linear.lti import lti_response_of as lti_response_of
    from .linear.lti import superposition_gap as superposition_gap
    from .linear.noise import discretize_noise as discretize_noise
    from .linear.noise import discretize_noise_linearization as discretize_noise_linearization
    from .linear.noise import discretize_noise_symbolic as discretize_noise_symbolic
    from .linear.trim import Trim as Trim
    from .linear.trim import trim as trim
    from .model.bounds import InputBoundsWarning as InputBoundsWarning
    from .model.constraints import Constraint as Constraint
    from .model.constraints import Singularity as Singularity
    from .model.events import Event as Event
    from .model.expressions import parse_expression as parse_expression
    from .model.measurements import Measurement as Measurement
    from .model.measurements import MeasurementSet as MeasurementSet
    from .model.measurements import measurement_set as measurement_set
    from .model.model import TIME as TIME
    from .model.model import Model as Model
    from .model.model import OperatingPoint as OperatingPoint
    from .model.params import BoundParams as BoundParams
    from .model.process_noise import ProcessNoise as ProcessNoise
    from .model.process_noise import process_noise as process_noise
    from .model.registry import list_models as list_models
    from .model.registry import load_model as load_model
    from .model.variables import Input as Input
    from .model.variables import Parameter as Parameter
    from .model.variables import State as State
    from .numeric.casadi import casadi_jacobians as casadi_jacobians
    from .numeric.casadi import casadi_rhs as casadi_rhs
    from .numeric.casadi import casadi_symbols as casadi_symbols
    from .numeric.casadi import to_casadi as to_casadi
    from .numeric.numpy import NumpyRHS as NumpyRHS
    from .numeric.numpy import ParametricRHS as ParametricRHS
    from .numeric.numpy import numpy_rhs as numpy_rhs
    from .numeric.numpy import parametric_rhs as parametric_rhs
    from .physics.actuators import AbstractLoad as AbstractLoad
    from .physics.actuators import BodyKinematics as BodyKinematics
    from .physics.actuators import ForceInput as ForceInput
    from .physics.actuators import Gravity as Gravity
    from .physics.actuators import LinearDrag as LinearDrag
    from .physics.actuators import Rotor as Rotor
    from .physics.actuators import Thruster as Thruster
    from .physics.actuators import Wrench as Wrench
    from .physics.actuators import rotor_orientation as rotor_orientation
    from .physics.actuators import total_wrench as total_wrench
    from .physics.eom import EquationsOfMotion as EquationsOfMotion
    from .physics.eom import point_mass as point_mass
    from .physics.eom import rigid_body_6dof as rigid_body_6dof
    from .physics.planar import rigid_body_3dof as rigid_body_3dof
    from .physics.quaternions import dcm_from_quaternion as dcm_from_quaternion
    from .physics.quaternions import euler_321_from_quaternion as euler_321_from_quaternion
    from .physics.quaternions import quaternion_from_euler_321 as quaternion_from_euler_321
    from .physics.quaternions import quaternion_product as quaternion_product
    from .physics.quaternions import quaternion_rate as quaternion_rate
    from .physics.rigid_body import RigidBody as RigidBody
    from .physics.rigid_body import inertia_tensor as inertia_tensor
    from .physics.rigid_body import transport_theorem as transport_theorem
    from .physics.rotations import R1 as R1
    from .physics.rotations import R2 as R2
    from .physics.rotations import R3 as R3
    from .physics.rotations import dcm_321 as dcm_321
    from .physics.rotations import euler_rate_matrix as euler_rate_matrix
    from .physics.steering import curvature_to_steering as curvature_to_steering
    from .physics.steering import curvature_to_turn_rate as curvature_to_turn_rate
    from .physics.steering import planar_velocity as planar_velocity
    from .physics.steering import steering_to_curvature as steering_to_curvature
    from .physics.steering import steering_to_turn_rate as steering_to_turn_rate
    from .physics.steering import turn_rate_to_curvature as turn_rate_to_curvature
    from .physics.steering import turn_rate_to_steering as turn_rate_to_steering
    from .simulation.compare import Comparison as Comparison
    from .simulation.compare import compare as compare
    from .simulation.inputs import AbstractInput as AbstractInput
    from .simulation.inputs import ClosedLoop as ClosedLoop
    from .simulation.inputs import LinearFeedback as LinearFeedback
    from .simulation.inputs import OpenLoop as OpenLoop
    from .simulation.inputs import Sampled as Sampled
    from .simulation.inputs import Saturated as Saturated
    from .simulation.inputs import as_input as as_input
    from .simulation.integrators import get_stepper as get_stepper
    from .simulation.integrators import integrate_fixed as integrate_fixed
    from .simulation.integrators import stiffness_hint as stiffness_hint
    from .simulation.simulate import SaturationWarning as SaturationWarning
    from .simulation.simulate import simulate as simulate
    from .simulation.trajectory import Trajectory as Trajectory

#: The defining module of every re-export (relative to this package), imported on first use.
_EXPORTS: dict[str, tuple[str, ...]] = {
    "._version": ("__version__",),
    ".errors": (
        "BatchError", "BudgetError", "CampaignError", "CampaignInterrupted", "DispersionError",
        "DivergenceError", "EventError", "ExpressionError", "GimbalLockError",
        "InfeasiblePointError", "InputSpecError", "IntegratorError", "MissingFunctionError",
        "MissingJacobianError", "ModelError", "ModelFileNotFoundError", "NewtonError",
        "NoClosedFormError", "NoStructuralRuleError", "NonFiniteError", "ParameterError",
        "ShapeError", "SingularityError",
        "SymbolicBudgetExceeded", "SymbolicMatrixError", "SymdynError", "TableauError",
        "TimeStepError", "TrajectoryFileError", "TrimError", "UndeclaredNameError",
        "UndeclaredSymbolError", "UnknownMethodError", "UnknownModelError", "UnstableStepError",
        "UnsupportedExpressionError", "UntranslatableError",
    ),
    ".estimation": ("Estimate", "ExtendedKalmanFilter", "KalmanFilter", "UnscentedKalmanFilter"),
    ".interop.control": ("Observability", "dlqe", "dlqr", "lqr", "observability", "to_nlsys",
                         "to_ss"),  # fmt: skip
    ".linear.discretize": (
        "Discretization", "discretize", "discretize_linearization", "discretize_symbolic",
    ),
    ".linear.expm": ("ExpmBlock", "expm_numeric", "expm_plan", "expm_symbolic"),
    ".linear.noise": (
        "discretize_noise", "discretize_noise_linearization", "discretize_noise_symbolic",
    ),
    ".linear.error_state": ("attitude_error", "linearize_error_state"),
    ".linear.linearize": (
        "Linearization", "NonEquilibriumWarning", "linearize", "linearize_symbolic",
    ),
    ".linear.lti": ("lti_response", "lti_response_of", "superposition_gap"),
    ".linear.trim": ("Trim", "trim"),
    ".model.bounds": ("InputBoundsWarning",),
    ".model.constraints": ("Constraint", "Singularity"),
    ".model.events": ("Event",),
    ".model.expressions": ("parse_expression",),
    ".model.measurements": ("Measurement", "MeasurementSet", "measurement_set"),
    ".model.process_noise": ("ProcessNoise", "process_noise"),
    ".model.model": ("TIME", "Model", "OperatingPoint"),
    ".model.params": ("BoundParams",),
    ".model.registry": ("list_models", "load_model"),
    ".model.variables": ("Input", "Parameter", "State"),
    ".numeric.casadi": ("casadi_jacobians", "casadi_rhs", "casadi_symbols", "to_casadi"),
    ".numeric.numpy": ("NumpyRHS", "ParametricRHS", "numpy_rhs", "parametric_rhs"),
    ".physics.actuators": (
        "AbstractLoad", "BodyKinematics", "ForceInput", "Gravity", "LinearDrag", "Rotor",
        "Thruster", "Wrench", "rotor_orientation", "total_wrench",
    ),
    ".physics.eom": ("EquationsOfMotion", "point_mass", "rigid_body_6dof"),
    ".physics.planar": ("rigid_body_3dof",),
    ".physics.quaternions": (
        "dcm_from_quaternion", "euler_321_from_quaternion", "quaternion_from_euler_321",
        "quaternion_product", "quaternion_rate",
    ),
    ".physics.rigid_body": ("RigidBody", "inertia_tensor", "transport_theorem"),
    ".physics.rotations": ("R1", "R2", "R3", "dcm_321", "euler_rate_matrix"),
    ".physics.steering": (
        "curvature_to_steering", "curvature_to_turn_rate", "planar_velocity",
        "steering_to_curvature", "steering_to_turn_rate", "turn_rate_to_curvature",
        "turn_rate_to_steering",
    ),
    ".simulation.compare": ("Comparison", "compare"),
    ".simulation.inputs": (
        "AbstractInput", "ClosedLoop", "LinearFeedback", "OpenLoop", "Sampled", "Saturated",
        "as_input",
    ),
    ".simulation.integrators": ("get_stepper", "integrate_fixed", "stiffness_hint"),
    ".simulation.simulate": ("SaturationWarning", "simulate"),
    ".simulation.trajectory": ("Trajectory",),
}  # fmt: skip

_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}


def _load_c_backend() -> None:
    """Import ``simulate(backend="c")``'s module, which registers it (on first use only)."""
    importlib.import_module(".compiled.simulate_c", __name__)


# the simulation stage finds the C backend by name without importing a later stage; the
# registry imports nothing heavy, so this costs ``import symdyn`` nothing
from .simulation.backends import register_loader as _register_loader  # noqa: E402

_register_loader("c", _load_c_backend)

#: The package's modules and stages, also reachable as attributes (``symdyn.linear``) before
#: their first import, as they were when this package imported them all.
_SUBMODULES = frozenset({
    "checks", "cli", "codegen", "compiled", "errors", "files", "interop", "linear", "model",
    "montecarlo", "numeric", "physics", "pipeline", "simulation", "suggest", "tables",
})  # fmt: skip


def __getattr__(name: str) -> Any:
    """A re-export or a submodule, imported on first use and then kept (PEP 562)."""
    module = _MODULE_OF.get(name)
    if module is not None:
        value = getattr(importlib.import_module(module, __name__), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The public names (all of :data:`__all__`, imported or not) and the module's own."""
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "AbstractInput", "AbstractLoad", "as_input", "BatchError", "BodyKinematics", "BoundParams",
    "BudgetError", "CampaignError", "CampaignInterrupted", "casadi_jacobians", "casadi_rhs",
    "casadi_symbols",
    "ClosedLoop", "compare", "Comparison", "Constraint", "curvature_to_steering",
    "curvature_to_turn_rate", "dcm_321", "dcm_from_quaternion", "Discretization", "discretize",
    "discretize_linearization", "discretize_noise", "discretize_noise_linearization",
    "discretize_noise_symbolic", "discretize_symbolic", "DispersionError", "DivergenceError",
    "dlqe", "dlqr", "Estimate", "EquationsOfMotion", "euler_321_from_quaternion",
    "euler_rate_matrix", "Event", "EventError",
    "expm_numeric", "ExtendedKalmanFilter",
    "expm_plan", "expm_symbolic", "ExpmBlock", "ExpressionError", "ForceInput", "get_stepper",
    "GimbalLockError", "Gravity", "inertia_tensor", "InfeasiblePointError", "Input",
    "InputBoundsWarning", "InputSpecError", "integrate_fixed", "IntegratorError", "LinearDrag",
    "LinearFeedback", "Linearization", "linearize", "Measurement", "MeasurementSet",
    "measurement_set", "ProcessNoise", "process_noise",
    "linearize_error_state", "linearize_symbolic", "attitude_error", "list_models",
    "load_model", "lqr", "lti_response", "lti_response_of",
    "MissingFunctionError", "MissingJacobianError", "Model", "ModelError",
    "ModelFileNotFoundError", "KalmanFilter", "NewtonError", "NoClosedFormError",
    "NoStructuralRuleError",
    "NonEquilibriumWarning",
    "NonFiniteError", "numpy_rhs", "NumpyRHS", "Observability", "observability",
    "OpenLoop", "OperatingPoint", "Parameter", "ParameterError", "parametric_rhs",
    "ParametricRHS", "parse_expression", "planar_velocity", "point_mass",
    "quaternion_from_euler_321", "quaternion_product", "quaternion_rate", "R1", "R2", "R3",
    "rigid_body_3dof", "rigid_body_6dof", "RigidBody", "Rotor", "rotor_orientation", "Sampled",
    "Saturated",
    "SaturationWarning", "ShapeError", "simulate", "Singularity", "SingularityError", "State",
    "steering_to_curvature", "steering_to_turn_rate", "stiffness_hint", "superposition_gap",
    "SymbolicBudgetExceeded", "SymbolicMatrixError", "SymdynError", "TableauError", "Thruster",
    "TIME", "TimeStepError", "to_casadi", "to_nlsys", "to_ss", "total_wrench", "Trajectory",
    "TrajectoryFileError", "transport_theorem", "Trim", "trim", "TrimError", "UnstableStepError",
    "turn_rate_to_curvature", "turn_rate_to_steering", "UndeclaredNameError",
    "UndeclaredSymbolError", "UnknownMethodError", "UnknownModelError", "UnscentedKalmanFilter",
    "UnsupportedExpressionError", "UntranslatableError", "Wrench", "__version__",
]  # fmt: skip
