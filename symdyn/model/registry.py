"""Finding built-in models and loading model files.

A model file is a Python file that defines ``build(**options) -> Model``; its module
docstring's first line is the model's one-line description. The built-in model files live in
``models/`` at the top of the repository. A wheel ships them inside the package as
``symdyn/_builtin_models`` (see ``pyproject.toml``), so no top-level package called ``models``
is installed; an editable install or a source checkout reads ``models/`` directly. Model files
are executed by path under a private module name, never imported as ``models.<name>``.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import inspect
import sys
import traceback
from dataclasses import dataclass, replace
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

from ..errors import ModelError, ModelFileNotFoundError, SymdynError, UnknownModelError
from ..suggest import close_matches, with_hint

if TYPE_CHECKING:  # listing the models needs no sympy: the model is imported to load one
    from .model import Model

__all__ = ["ModelInfo", "builtin_models_dir", "list_models", "load_model", "model_path"]

_PACKAGE_DIR = Path(__file__).resolve().parent.parent  # symdyn/, above symdyn/model/


@dataclass(frozen=True)
class ModelInfo:
    """Name, one-line description and file of a built-in model."""

    name: str
    description: str
    path: Path


def builtin_models_dir() -> Path:
    """The folder holding the built-in model files (installed copy or source ``models/``)."""
    installed = _PACKAGE_DIR / "_builtin_models"
    if installed.is_dir():
        return installed
    source = _PACKAGE_DIR.parent / "models"
    if source.is_dir() and (_PACKAGE_DIR.parent / "pyproject.toml").is_file():
        return source
    raise ModelError(
        f"symdyn's built-in models were not found (looked in {installed} and {source}); "
        "reinstall symdyn"
    )


def _description(path: Path) -> str:
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


def list_models() -> list[ModelInfo]:
    """The built-in models, sorted by name."""
    return [
        ModelInfo(path.stem, _description(path), path)
        for path in sorted(builtin_models_dir().glob("*.py"))
        if not path.name.startswith("_")
    ]


def model_path(name_or_path: str | Path) -> Path:
    """Resolve a built-in model name or a model file path to a file.

    A name that has a path separator (``/``, or ``\\`` as on Windows) or ends in ``.py`` is
    a path; any other is a built-in name.

    Raises
    ------
    ModelFileNotFoundError
        If ``name_or_path`` is a path and no file is there (an :class:`UnknownModelError`
        and a ``FileNotFoundError``).
    UnknownModelError
        If ``name_or_path`` is a name and no built-in model has it.
    """
    text = str(name_or_path)
    candidate = Path(text).expanduser()
    looks_like_path = candidate.suffix == ".py" or "/" in text or "\\" in text
    if looks_like_path:
        if candidate.is_file():
            return candidate.resolve()
        available = tuple(m.name for m in list_models())
        raise ModelFileNotFoundError(
            text, available, is_dir=candidate.is_dir(), nearby=_nearby_files(text)
        )
    for info in list_models():
        if info.name == text:
            return info.path
    raise UnknownModelError(text, tuple(m.name for m in list_models()))


def _nearby_files(text: str) -> tuple[str, ...]:
    """The ``.py`` files in the folder of the path ``text`` whose names are close to its name
    (:func:`~symdyn.suggest.close_matches`), spelled as ``text`` is.

    ``models/quadrotr.py`` gives ``models/quadrotor.py``: what the typo meant.
    """
    head, sep, name = text.replace("\\", "/").rpartition("/")
    prefix = text[: len(head) + len(sep)]  # the folder as the user typed it, separator kept
    folder = Path(prefix or ".").expanduser()
    try:
        names = [p.name for p in folder.glob("*.py") if p.is_file()]
    except OSError:  # an unreadable folder: no suggestion
        return ()
    return tuple(prefix + close for close in close_matches(name, names))


def _import_file(path: Path) -> ModuleType:
    # The name hashes path and content: an edited file is executed again, not served stale.
    digest = hashlib.sha1(str(path).encode() + b"\0" + path.read_bytes()).hexdigest()[:16]
    module_name = f"symdyn._loaded_models.{path.stem}_{digest}"
    if module_name in sys.modules:
        return sys.modules[module_name]
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise ModelError(f"cannot load model file {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # the user's file: its error is a message, not a traceback
        del sys.modules[module_name]
        raise ModelError(f"cannot load model file {path}: {_file_error(exc, path)}") from exc
    except BaseException:  # KeyboardInterrupt, SystemExit: not the file's fault
        del sys.modules[module_name]
        raise
    return module


def _file_error(exc: Exception, path: Path) -> str:
    """``exc`` raised while executing the model file ``path``, as one line with its place."""
    if isinstance(exc, SyntaxError):
        where = f"line {exc.lineno}" + (f", column {exc.offset}" if exc.offset else "")
        text = f": {exc.text.strip()!r}" if exc.text and exc.text.strip() else ""
        return f"syntax error at {where}{text} ({exc.msg})"
    line = next(
        (frame.lineno for frame in reversed(traceback.extract_tb(exc.__traceback__))
         if Path(frame.filename) == path),
        None,
    )  # fmt: skip
    at = f" at line {line}" if line else ""
    return f"{type(exc).__name__}{at}: {exc}"


def _build(build: Any, path: Path, options: dict[str, Any]) -> Any:
    """``build(**options)``; an exception of the user's code as a :class:`ModelError`."""
    try:
        return build(**options)
    except SymdynError:
        raise  # symdyn's own refusal (a bad name, a bad option value) says what is wrong
    except Exception as exc:  # the user's file: its error is a message, not a traceback
        raise ModelError(f"build() in {path} failed: {_file_error(exc, path)}") from exc


def load_model(name_or_path: str | Path, **options: Any) -> Model:
    """Build a model by built-in name or from a model file.

    Parameters
    ----------
    name_or_path : str or Path
        A built-in name (see :func:`list_models`) or the path of a ``.py`` file that defines
        ``build(**options) -> Model``.
    **options
        Build options of the model (e.g. ``layout="x"`` for the quadrotor); unknown options
        are an error that lists the accepted ones.

    Returns
    -------
    Model

    Raises
    ------
    ModelFileNotFoundError
        A path (with a separator, or ending in ``.py``) where there is no file.
    UnknownModelError
        An unknown built-in name (and the base of ``ModelFileNotFoundError``).
    ModelError
        A file without ``build``, an unknown option, or ``build`` not returning a Model.

    Examples
    --------
    >>> load_model("quadrotor").state_names[:3]
    ('x', 'y', 'z')
    """
    path = model_path(name_or_path)
    module = _import_file(path)
    build = getattr(module, "build", None)
    if not callable(build):
        raise ModelError(f"model file {path} must define a function build(**options) -> Model")
    signature = inspect.signature(build)
    accepts_any = any(p.kind is p.VAR_KEYWORD for p in signature.parameters.values())
    accepted = [n for n, p in signature.parameters.items() if p.kind is not p.VAR_KEYWORD]
    unknown = [k for k in options if k not in accepted]
    if unknown and not accepts_any:
        message = (
            f"model {path.stem!r} has no option {', '.join(map(repr, unknown))}; "
            f"its options are: {', '.join(accepted) or 'none'}"
        )
        raise ModelError(with_hint(message, unknown, accepted))
    from .model import Model

    model = _build(build, path, options)
    if not isinstance(model, Model):
        raise ModelError(f"build() in {path} returned {type(model).__name__}, not a Model")
    # one replace: each one builds the model again, and its checks cost a tenth of a second
    found: dict[str, Any] = {}  # replace() checks each field's type
    if model.source is None:
        found["source"] = str(path)
    if not model.description:
        found["description"] = _description(path)
    return replace(model, **found) if found else model
