"""A LIGGGHTS ``dump custom`` reader, for the validation scripts that start from or compare with a peer's bed."""

from pathlib import Path

import numpy as np


def read_dump(path: Path) -> dict:
    """A LIGGGHTS ``dump custom`` of one frame: columns by name."""
    lines = Path(path).read_text().splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("ITEM: ATOMS"))
    names = lines[head].split()[2:]
    data = np.loadtxt(lines[head + 1:], ndmin=2)
    return {name: data[:, k] for k, name in enumerate(names)}
