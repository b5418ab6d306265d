"""Rendering templates: one Jinja environment per templates folder, strict and deterministic.

A target's templates folder comes first; :data:`SHARED` (``symdyn/codegen/templates``) holds
the macros several targets import (``{% from "c_blocks.j2" import body %}``).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import jinja2

__all__ = ["SHARED", "render"]

#: The templates every target may import from, after its own folder.
SHARED = Path(__file__).resolve().parent / "templates"


@cache
def _environment(folder: str) -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader([folder, str(SHARED)]),
        undefined=jinja2.StrictUndefined,  # a missing variable is an error, not empty text
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=False,
    )


def render(templates: Path, name: str, **context: Any) -> str:
    """Render template ``name`` of the folder ``templates`` with ``context``.

    Raises
    ------
    jinja2.UndefinedError
        If the template uses a variable the context does not give.
    """
    return _environment(str(templates)).get_template(name).render(**context)
