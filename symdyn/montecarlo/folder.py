"""A campaign's output folder before any work: checked, guarded, and its manifest.

:func:`prepare_folder` checks (and creates) the folder that
:func:`~symdyn.montecarlo.runner.run_campaign` writes into, before anything is computed; it is
where ``force`` is guarded, so that a library call and ``symdyn montecarlo run --force`` alike
delete only a symdyn campaign.
:func:`resumed_settings` checks a resumed run against the manifest it finds;
:func:`new_manifest` is the manifest of a new campaign.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from .._version import __version__
from ..errors import CampaignError, OutputError
from ..files import inside, writable_folder
from ..model.model import Model
from .chunkfile import SUFFIX
from .engines import AbstractEngine, Backend
from .integrity import check_manifest
from .lock import LOCK
from .propagate import STATUS
from .spec import Spec
from .storage import MANIFEST, legacy_format, read_manifest

__all__ = ["campaign_columns", "new_manifest", "prepare_folder", "resumed_settings"]


def campaign_columns(model: Model, spec: Spec) -> list[dict[str, str]]:
    """The manifest's ``columns``: each column's name, unit and description, in table order."""
    units = {s.name: s.unit for s in model.states} | {i.name: i.unit for i in model.inputs}
    units |= {p.name: p.unit for p in model.params}
    desc = {s.name: s.description for s in model.states}
    desc |= {i.name: i.description for i in model.inputs}
    desc |= {p.name: p.description for p in model.params}
    cols = [
        {"name": "index", "unit": "", "description": "sample number"},
        {"name": "status", "unit": "",
         "description": "end of the sample: " + ", ".join(f"{k} {v}" for k, v in STATUS.items())},
        {"name": "t_end", "unit": "s", "description": "time of the event (or of the end)"},
    ]  # fmt: skip
    cols += [{"name": s, "unit": units[s] or "", "description": f"at the end: {desc[s]}"}
             for s in model.state_names]  # fmt: skip
    if spec.control is not None or spec.noise is not None:
        cols.append({"name": "clipped", "unit": "",
                     "description": "1 where feedback or noise met an input's bounds"})  # fmt: skip
    for target in spec.dispersion.targets:
        name = target.partition(".")[2]
        cols.append({"name": target, "unit": units.get(name) or "",
                     "description": f"dispersed: {desc.get(name, name)}"})  # fmt: skip
    return cols


def prepare_folder(out: Path, resume: bool, force: bool) -> bool:
    """Check and create the output folder before any work; True if a run is to be resumed.

    ``force`` deletes only a symdyn campaign: a folder that is not empty and holds no
    manifest of symdyn's is refused, whatever ``force`` says, and nothing in it is touched.
    """
    if resume and force:
        raise CampaignError("--resume and --force exclude each other")
    has_manifest = (out / MANIFEST).is_file()
    if out.exists():  # a file in the way: before the campaign's checks
        _writable(out, create=False, check_access=False)
    if resume and not has_manifest:
        if legacy_format(out) is not None:
            read_manifest(out)  # the message that says how to convert it
        raise CampaignError(f"there is no campaign to resume in {out} (no {MANIFEST})")
    # an empty chunks/ folder is what a run that failed before its first chunk leaves; the
    # lock is a writer's (live or stale: campaign_lock decides)
    leftovers = [
        p for p in (out.iterdir() if out.is_dir() else ())
        if not (p.name == "chunks" and p.is_dir() and not any(p.iterdir())) and p.name != LOCK
    ]  # fmt: skip
    if leftovers and not resume and not (force and legacy_format(out) is not None):
        try:
            read_manifest(out)
        except CampaignError as exc:
            if force:
                raise CampaignError(
                    f"--force deletes only a symdyn campaign, and {exc}; choose a new --out "
                    "folder (or empty this one yourself)"
                ) from None
            raise CampaignError(
                f"{out} exists and is not empty, and is not a symdyn campaign ({exc}): choose "
                "a new folder (or empty this one yourself)"
            ) from None
        if not force:
            raise CampaignError(
                f"{out} already holds a campaign: pass --resume to finish it or --force to "
                "start it again (which deletes its chunks)"
            )
    _writable(inside(out, "chunks"), create=True)  # a link out of the folder is refused
    return resume


def _writable(folder: Path, *, create: bool, check_access: bool = True) -> None:
    try:
        writable_folder(folder, create=create, check_access=check_access)
    except OutputError as exc:
        raise CampaignError(str(exc)) from None


def _same(a: Any, b: Any) -> bool:
    return json.loads(json.dumps(a, default=str)) == json.loads(json.dumps(b, default=str))


def resumed_settings(
    out: Path, fingerprint: str, spec: Spec, n: int, chunk: int | None, backend: Backend
) -> tuple[int, Backend]:
    """The chunk size and backend of the campaign in ``out``, which a resumed run keeps;
    refused where the model, spec, ``n``, ``chunk`` or ``backend`` differ from its manifest."""
    manifest = read_manifest(out)
    check_manifest(manifest, out / MANIFEST)  # a hand-edited n, chunk or n_chunks
    for what, mine, theirs in (
        ("model", fingerprint, manifest["model"]["fingerprint"]),
        ("spec", spec.to_dict(), manifest["spec"]),
        ("n", n, manifest["n"]),
    ):
        if not _same(mine, theirs):
            raise CampaignError(
                f"{out} holds a campaign of another {what} ({theirs!r} there, {mine!r} "
                "here): resume it with the same model, spec and n, or pass --force to "
                "start again"
            )
    if chunk is not None and chunk != manifest["chunk"]:
        raise CampaignError(
            f"{out} was started with chunk {manifest['chunk']}; resume it with that chunk "
            "size or without one"
        )
    recorded = manifest["backend"]["name"]
    if backend != "auto" and {"c": "batch-c"}.get(backend, backend) != recorded:
        raise CampaignError(
            f"{out} was run on the {recorded} backend; a resumed run keeps it (results "
            "differ in the last bits between backends)"
        )
    return int(manifest["chunk"]), "c" if recorded == "batch-c" else "numpy"


def new_manifest(
    model: Model, spec: Spec, n: int, chunk: int, engine: AbstractEngine, fingerprint: str
) -> dict[str, Any]:
    """The manifest of a new campaign: what it is, how it is cut, its columns."""
    return {
        "symdyn": __version__,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "model": {"name": model.name, "source": model.source,
                  "options": dict(model.options), "fingerprint": fingerprint},
        "spec": spec.to_dict(),
        "n": n, "chunk": chunk, "n_chunks": -(-n // chunk),
        "backend": {"name": engine.name, "description": engine.description},
        "status": {str(k): v for k, v in STATUS.items()},
        "columns": campaign_columns(model, spec),
        "chunk_files": "chunks/chunk-{index:06d}" + SUFFIX,
    }  # fmt: skip
