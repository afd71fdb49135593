"""Where a run or a benchmark ran."""

from __future__ import annotations

import os
import platform
from pathlib import Path


def machine_info() -> dict:
    """The CPU model, its core count and the Python version."""
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version()}


def source_commit() -> str | None:
    """The git commit of the tuyere source this process imported, with ``+dirty`` where its tracked files
    differ from it; None for an installed wheel (no git checkout above the package) or without git."""
    import subprocess

    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if head.returncode != 0:
        return None
    return head.stdout.strip() + ("+dirty" if dirty.returncode == 0 and dirty.stdout.strip() else "")


def provenance() -> dict:
    """What made a run, for its summary.json: the tuyere version, its commit (`source_commit`), the
    machine (`machine_info`) and the host."""
    from tuyere import __version__

    return {"tuyere": __version__, "commit": source_commit(), "machine": machine_info(), "host": platform.node()}
