"""The ``symdyn`` command line: models, show, linearize, trim, discretize, kalman, envelope,
simulate, compare, generate, pipeline, cache and montecarlo.

Each command lives in its own module and only parses arguments and prints; the rendering is
:mod:`symdyn.model.printing`. Every command runs inside one error boundary
(:mod:`symdyn.cli._boundary`): a failure is a one-paragraph message and an exit code (2 for
usage, 1 otherwise, 130 when interrupted), its traceback only with ``symdyn --debug``.

A command's module is imported when the command runs (or its own ``--help`` is shown), not
when ``symdyn`` starts (:mod:`symdyn.cli._lazy`): ``symdyn --help`` and ``--version`` import
no sympy, scipy or CasADi, and each command pays only for what it uses. A new command is one
entry of :data:`COMMANDS`.
"""

from __future__ import annotations

import click

from ._boundary import debug_option
from ._lazy import LazyCommand, LazyGroup, version_option
from ._vocabulary import vocabulary_text

__all__ = ["COMMANDS", "main"]

#: Every command: its module, the attribute holding it, and the first paragraph of its help
#: (what ``symdyn --help`` lists; tests/project/test_startup.py keeps it equal to the help).
COMMANDS: dict[str, LazyCommand] = {
    "models": LazyCommand(".models_cmd", "models", "List the built-in models."),
    "show": LazyCommand(
        ".show_cmd", "show",
        "Show MODEL (a built-in name or a model file path): quantities and equations.",
    ),
    "linearize": LazyCommand(
        ".linearize_cmd", "linearize_command",
        "Linearise MODEL at an operating point (--at NAME and/or --x0, --u values).",
    ),
    "trim": LazyCommand(
        ".trim_cmd", "trim_command",
        "Trim MODEL: the inputs (and --free states) with f = 0, in closed form where possible.",
    ),
    "discretize": LazyCommand(
        ".discretize_cmd", "discretize_command",
        "Discretise MODEL's linearisation: x_{k+1} = Ad x_k + Bd u_k (+ offset).",
    ),
    "kalman": LazyCommand(
        ".kalman_cmd", "kalman_command",
        "Design MODEL's steady-state Kalman filter at a point, sampled every --dt.",
    ),
    "envelope": LazyCommand(
        ".envelope_cmd", "envelope_command",
        "Validity envelope and error scaling of MODEL's linearisation, per direction.",
    ),
    "simulate": LazyCommand(
        ".simulate_cmd", "simulate_command",
        "Simulate MODEL from --x0 under the input laws --u on the grid 0, dt, ..., t_final.",
    ),
    "compare": LazyCommand(
        ".simulate_cmd", "compare_command",
        "Run one scenario through several integrators; tabulate the errors against DOP853.",
    ),
    "generate": LazyCommand(
        ".generate_cmd", "generate_command",
        "Generate TARGET code for MODEL (or --all built-in models) into the folder --out.",
    ),
    "pipeline": LazyCommand(
        ".pipeline_cmd", "pipeline_command",
        "Run MODEL through symdyn: derive, linearise, discretise, generate code, compile.",
    ),
    "cache": LazyCommand(
        ".cache_cmd", "cache",
        "The compiled C simulators kept on disk: show them or remove them.",
    ),
    "montecarlo": LazyCommand(
        ".montecarlo_cmd", "montecarlo",
        "Monte-Carlo campaigns: run, report, compare, LinCov, convert.",
    ),
}  # fmt: skip


@click.group(
    cls=LazyGroup,
    lazy=COMMANDS,
    context_settings={"help_option_names": ["-h", "--help"]},
    epilog=vocabulary_text(),
)
@version_option()
@debug_option()
def main(debug: bool) -> None:
    """Derive, linearise, discretise, simulate, generate code and run Monte-Carlo.

    symdyn works on symbolic vehicle models (the built-in ones, or a model file): it shows
    their equations, linearises and discretises them at an operating point, designs their
    Kalman filters, simulates them and compares integrators, generates code, and runs
    Monte-Carlo campaigns. Each command's --help says more. A failure is one message on
    stderr (exit 2 for a usage error, 1 otherwise, 130 when interrupted); --debug shows its
    traceback instead.
    """
