"""A cache of settled beds, keyed by what decides the packing.

Two cases whose domain, tuyere, particles, walls, contact, dem.settle_step,
dem.skin and settle sections agree settle to the same bed (the packing is
seeded), so the bed is settled once and reused (``tuyere bench dem``, sweeps,
re-runs). The key also holds `packing_version`, a hash of the code that
packs and settles (the particle kernels and their Python side), so that a
changed kernel never serves a bed of the old one. The folder is
``$TUYERE_CACHE`` or ``~/.cache/tuyere``.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path

from tuyere.io.rundir import case_hash

_SECTIONS = ("domain", "tuyere", "particles", "walls", "contact", "settle")
#: the code a settled bed depends on: every module of the particle engine, and gravity
PACKING_SOURCES = ("particles", "constants.py")


def cache_dir() -> Path:
    return Path(os.environ.get("TUYERE_CACHE") or Path.home() / ".cache" / "tuyere")


@lru_cache(maxsize=None)
def packing_version(sources: tuple[str, ...] = PACKING_SOURCES) -> str:
    """Hash of the source of `PACKING_SOURCES` (paths in the package): changes with any kernel or packing change."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for name in sources:
        path = root / name
        for f in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def settled_bed_key(case) -> str:
    """Hash of the case keys that decide the settled bed and of `packing_version`."""
    data = case.model_dump(mode="json")
    picked = {k: data[k] for k in _SECTIONS}
    if case.tuyere.shape == "square":  # the round tuyere's keys: a square tuyere's bed keeps the key it had
        for key in ("shape", "diameter", "wall_thickness"):
            del picked["tuyere"][key]
    if not case.settle.fill_bottom:  # keys a case without them kept
        del picked["settle"]["fill_bottom"]
    for m in picked["walls"]["mesh"]:
        if m["during"] == "always":
            del m["during"]
    picked["settle_step"] = case.dem.settle_step
    picked["skin"] = case.dem.skin
    picked["packing_version"] = packing_version()
    return case_hash(picked)


def settled_bed_path(case) -> Path:
    return cache_dir() / "settled" / f"{case.name}-{settled_bed_key(case)}.h5"
