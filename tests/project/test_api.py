"""The public API: explicit re-exports, each documented."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import symdyn


def test_all_lists_exactly_the_explicit_reexports():
    source = Path(symdyn.__file__).read_text()
    reexported = set(re.findall(r"import (\w+) as \1\n", source))
    assert set(symdyn.__all__) == reexported | {"__version__"}
    assert len(symdyn.__all__) == len(set(symdyn.__all__))


def test_every_public_callable_has_a_docstring_with_a_summary_line():
    for name in symdyn.__all__:
        obj = getattr(symdyn, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            doc = inspect.getdoc(obj)
            assert doc and doc.splitlines()[0].strip(), name
