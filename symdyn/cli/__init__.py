"""The ``symdyn`` command line: models, show, linearize, discretize, envelope, simulate,
compare, generate, pipeline and montecarlo.

Each command lives in its own module and only parses arguments and prints; the rendering is
:mod:`symdyn.model.printing`. Every command runs inside one error boundary
(:mod:`symdyn.cli._boundary`): a failure is a one-paragraph message and an exit code (2 for
usage, 1 otherwise, 130 when interrupted), its traceback only with ``symdyn --debug``.
"""

from __future__ import annotations

import click

from .._version import __version__
from ._boundary import SymdynGroup, debug_option
from ._common import vocabulary_text
from .discretize_cmd import discretize_command
from .envelope_cmd import envelope_command
from .generate_cmd import generate_command
from .linearize_cmd import linearize_command
from .models_cmd import models
from .montecarlo_cmd import montecarlo
from .pipeline_cmd import pipeline_command
from .show_cmd import show
from .simulate_cmd import compare_command, simulate_command

__all__ = ["main"]


@click.group(
    cls=SymdynGroup,
    context_settings={"help_option_names": ["-h", "--help"]},
    epilog=vocabulary_text(),
)
@click.version_option(__version__, "--version", "-V", prog_name="symdyn")
@debug_option()
def main(debug: bool) -> None:
    """Derive, linearise, discretise, simulate, generate code and run Monte-Carlo.

    symdyn works on symbolic vehicle models (the built-in ones, or a model file): it shows
    their equations, linearises and discretises them at an operating point, simulates them
    and compares integrators, generates code, and runs Monte-Carlo campaigns. Each command's
    --help says more. A failure is one message on stderr (exit 2 for a usage error, 1
    otherwise, 130 when interrupted); --debug shows its traceback instead.
    """


main.add_command(models)
main.add_command(show)
main.add_command(linearize_command)
main.add_command(discretize_command)
main.add_command(envelope_command)
main.add_command(simulate_command)
main.add_command(compare_command)
main.add_command(generate_command)
main.add_command(pipeline_command)
main.add_command(montecarlo)
