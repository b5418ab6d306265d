"""What both benchmarks share (not a benchmark itself): what they record about the machine
they ran on, and how they show where they wrote their results."""

from __future__ import annotations

import platform
from pathlib import Path

#: The repository: results written inside it are shown relative to it.
ROOT = Path(__file__).resolve().parent.parent


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo, else what ``platform`` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def shown_path(path: Path) -> str:
    """``path`` for printing: relative to the repository when inside it, else as given.

    ``--out DIR`` may be anywhere (outside the repository, or relative to the working folder):
    ``Path.relative_to`` alone raises there, after the results were written.
    """
    if path.is_absolute() and path.is_relative_to(ROOT):
        return str(path.relative_to(ROOT))
    return str(path)
