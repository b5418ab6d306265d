"""Optional dependencies, imported when a function needs them.

symdyn's core needs none of pandas, xarray or pyarrow (the ``data`` extra) nor Dask (the
``dist`` extra); the functions that use them import them through :func:`import_optional`,
whose error names the extra to install.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["import_optional"]


def import_optional(module: str, extra: str = "data") -> Any:
    """Import an optional dependency, or raise an ImportError that says how to install it.

    Parameters
    ----------
    module : str
        The module, e.g. ``"pandas"``.
    extra : str, default "data"
        The symdyn extra that installs it.

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    ImportError
        The module is not installed; the message names ``pip install 'symdyn[extra]'``.

    Examples
    --------
    >>> import_optional("numpy").__name__
    'numpy'
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(
            f"{module} is needed for this and is not installed: pip install 'symdyn[{extra}]' "
            f"(or pip install {module})"
        ) from exc
