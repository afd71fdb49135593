"""Run and sweep directories: their layout, summary, lock and checksums, and atomic writes.

This module is the one owner of the layout; other modules take the names
from `RunDir` and `SweepDir`. A run directory holds::

    case.toml          the resolved case
    summary.json       the figures of the run (merged by each stage); ``stage`` is one of `STAGES`
    settled.h5         the settled bed (particle state)
    checkpoint.h5      the settle's last checkpoint (full state, exact restart)
    checkpoint/        the blast's last checkpoint and checkpoint.json (`tuyere.blast`)
    settle/            the blast's own settle when the cache cannot be written
    snapshots/p_NNNNNN.h5   particle snapshots (position, velocity, radius)
    gas/g_NNNNNN.h5         gas fields at the same times
    morphology/        the void (`tuyere.morphology`)
    morphology/plateau-NN/  the void of plateau NN (1, 2, ...) of a scheduled blast (`tuyere.schedule`)
    log.txt            what the run did
    lock               the process writing into it

Every file is written to a temporary name in the same folder and renamed into
place, so a killed run never leaves a half-written file under a real name. A
write that fails (a full disk, a read-only folder) raises `WriteError`: one
line, exit 3, and the files already in place stay as they were.

A process that writes into a run directory holds its ``lock`` file (`lock`),
which names the process; a lock whose process is gone is taken over.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import socket
import tempfile
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path

from tuyere.errors import CaseError, SimulationError

CASE = "case.toml"
SUMMARY = "summary.json"
LOG = "log.txt"
LOCK = "lock"
SETTLED = "settled.h5"
SETTLE_CHECKPOINT = "checkpoint.h5"
CHECKPOINT_DIR = "checkpoint"
CHECKPOINT_META = "checkpoint.json"
SETTLE_DIR = "settle"
SNAPSHOT_DIR = "snapshots"
GAS_DIR = "gas"
MORPHOLOGY_DIR = "morphology"
#: the stages a run's summary.json names, in order; ``failed`` from any of them
STAGES = ("created", "settling", "settled", "blasting", "blasted", "done", "failed")
_UMASK = os.umask(0)
os.umask(_UMASK)


class WriteError(SimulationError):
    """A file could not be written (full disk, read-only folder); what was in place is kept."""


def write_error(path, err: BaseException) -> WriteError:
    """`WriteError` naming ``path`` and the system's reason (h5py hides it inside its message)."""
    code = getattr(err, "errno", None)
    found = re.search(r"errno = (\d+)", str(err))
    code = code or (int(found.group(1)) if found else None)
    reason = os.strerror(code) if code else (str(err).splitlines() or [type(err).__name__])[0]
    return WriteError(f"cannot write {path}: {reason}")


def _is_write_failure(err: BaseException) -> bool:
    """An OSError, or h5py's RuntimeError of a failed write or close."""
    return isinstance(err, OSError) or (isinstance(err, RuntimeError) and "errno" in str(err))


@contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    A failed write raises `WriteError` (and leaves no temporary file).
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
    except OSError as err:
        raise write_error(path, err) from None
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the file the usual permissions
        os.replace(tmp, path)
    except BaseException as err:
        Path(tmp).unlink(missing_ok=True)
        if _is_write_failure(err):
            raise write_error(path, err) from None
        raise


@contextmanager
def h5_atomic(path: str | Path):
    """Yield an HDF5 file open for writing that lands at ``path`` atomically on success.

    The file is built in memory and written with one plain write: HDF5 keeps
    no half-written file open after a failed write (at exit it would crash
    on it), and a full disk is one `WriteError`.
    """
    import io

    import h5py

    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        yield f
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.getbuffer())


def write_text_atomic(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json_atomic(path: str | Path, data: dict) -> None:
    write_text_atomic(path, json.dumps(data, indent=2, default=_json_default) + "\n")


def _json_default(obj):
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def read_json(path: str | Path) -> dict:
    """The JSON object in ``path`` ({} if there is no file); `CaseError` if it is damaged."""
    path = Path(path)
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text())
    except (ValueError, OSError) as err:
        raise CaseError(f"{path}: damaged, not readable JSON ({err})") from None
    if not isinstance(data, dict):
        raise CaseError(f"{path}: damaged, a JSON object expected")
    return data


def case_hash(data: dict) -> str:
    """The one hash of case data (a dict of JSON values): 16 hex digits of SHA-256 of its sorted JSON."""
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def update_summary(run_dir: str | Path, **fields) -> dict:
    """Merge ``fields`` into ``run_dir/summary.json`` (atomically) and return it."""
    path = Path(run_dir) / SUMMARY
    summary = read_json(path)
    summary.update(fields)
    write_json_atomic(path, summary)
    return summary


def new_run_dir(case_name: str, root: str | Path = "runs") -> Path:
    """A fresh folder ``root/<case>-<timestamp>`` (suffixed if it exists)."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path(root) / f"{case_name}-{stamp}"
    path, k = base, 1
    while path.exists():
        path, k = Path(f"{base}-{k}"), k + 1
    try:
        path.mkdir(parents=True)
    except OSError as err:
        raise write_error(path, err) from None
    return path


def log(run_dir: str | Path, message: str) -> None:
    """Append a time-stamped line to ``run_dir/log.txt`` (skipped when it cannot be written)."""
    try:
        with open(Path(run_dir) / LOG, "a") as f:
            f.write(f"{datetime.now().isoformat(timespec='seconds')} {message}\n")
    except OSError:
        pass


_held: dict[Path, int] = {}


def _holder(path: Path) -> tuple[str, int] | None:
    """(host, pid) written in a lock file, or None if it is unreadable."""
    try:
        host, pid = path.read_text().split()
        return host, int(pid)
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextmanager
def lock(run_dir: str | Path):
    """Hold ``run_dir/lock`` while writing into ``run_dir``; re-entrant within one process.

    Raises `CaseError` naming the process that holds it; a lock left by a
    process of this host that is gone is stale and taken over.
    """
    path = Path(run_dir).resolve() / LOCK
    if path in _held:
        _held[path] += 1
        try:
            yield
        finally:
            _held[path] -= 1
        return
    host = socket.gethostname()
    for _ in range(2):
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{LOCK}.", suffix=".tmp", dir=path.parent)
            with os.fdopen(fd, "w") as f:
                f.write(f"{host} {os.getpid()}\n")
            try:
                os.link(tmp, path)  # made with its content at once, or not at all
            finally:
                os.unlink(tmp)
            break
        except FileExistsError:
            holder = _holder(path)
            if holder is not None and (holder[0] != host or _alive(holder[1])):
                raise CaseError(f"{run_dir}: in use by process {holder[1]} on {holder[0]} (lock file {path}); "
                                "wait for it to finish or stop it") from None
            path.unlink(missing_ok=True)  # stale: its process is gone
        except OSError as err:
            raise write_error(path, err) from None
    else:
        raise CaseError(f"{run_dir}: another process took the lock {path} at the same moment; try again")
    _held[path] = 1
    try:
        yield
    finally:
        del _held[path]
        if _holder(path) == (host, os.getpid()):
            path.unlink(missing_ok=True)



class RunDir:
    """One run directory: where each file lies, its summary, log, lock and state.

    ``RunDir(path) / name`` is a path inside it.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    def __str__(self) -> str:
        return str(self.path)

    @property
    def case_file(self) -> Path:
        return self.path / CASE

    @property
    def settled(self) -> Path:
        return self.path / SETTLED

    @property
    def settle_checkpoint(self) -> Path:
        return self.path / SETTLE_CHECKPOINT

    @property
    def checkpoint_dir(self) -> Path:
        return self.path / CHECKPOINT_DIR

    @property
    def checkpoint_meta(self) -> Path:
        return self.path / CHECKPOINT_DIR / CHECKPOINT_META

    @property
    def settle_dir(self) -> Path:
        return self.path / SETTLE_DIR

    def checkpoint_files(self, generation: int) -> dict[str, Path]:
        """The blast checkpoint of one generation: its particles, gas and gas-solver files."""
        return {kind: self.checkpoint_dir / f"{kind}_{generation}.h5" for kind in ("particles", "gas", "solver")}

    @property
    def morphology_dir(self) -> Path:
        return self.path / MORPHOLOGY_DIR

    def plateau_morphology_dir(self, number: int) -> Path:
        """The void of plateau ``number`` (1, 2, ...) of a scheduled blast: ``morphology/plateau-NN``."""
        return self.morphology_dir / f"plateau-{number:02d}"

    @property
    def last_good_gas(self) -> Path:
        """The gas state before a gas step that diverged."""
        return self.checkpoint_dir / "gas_last_good.h5"

    def is_run(self) -> bool:
        """Holds a tuyere run: its summary.json (a case.toml alone may be the user's own)."""
        return (self.path / SUMMARY).is_file()

    def case(self):
        """The resolved case of the run; `CaseError` if the folder holds none."""
        from tuyere.case import case_from_dict, read_case_dict

        if not self.case_file.is_file():
            raise CaseError(f"{self.path}: not a run directory (no {CASE})")
        return case_from_dict(*read_case_dict(self.case_file))

    def write_case(self, case) -> None:
        write_text_atomic(self.case_file, case.to_toml())

    def summary(self) -> dict:
        return read_json(self.path / SUMMARY)

    def update(self, **fields) -> dict:
        """Merge ``fields`` into summary.json and return it."""
        return update_summary(self.path, **fields)

    def log(self, message: str) -> None:
        log(self.path, message)

    def lock(self):
        return lock(self.path)

    def writer(self) -> tuple[str, int] | None:
        """(host, pid) of the live process that holds the lock, or None."""
        holder = _holder(self.path / LOCK)
        if holder is None or (holder[0] == socket.gethostname() and not _alive(holder[1])):
            return None
        return holder

    def has_checkpoint(self) -> bool:
        """A checkpoint to continue from: the settle's or the blast's."""
        return self.settle_checkpoint.is_file() or self.checkpoint_meta.is_file()

    def status(self) -> str:
        """``done`` (stage done), ``resume`` (a checkpoint exists), ``stale`` (files, no checkpoint) or ``new``."""
        if self.summary().get("stage") == "done":
            return "done"
        if self.has_checkpoint():
            return "resume"
        if self.path.is_dir() and any(self.path.iterdir()):
            return "stale"
        return "new"


class SweepDir:
    """A sweep directory::

        sweep.json         the manifest: case, velocities, where each case stands, wall times
        case.toml          the base case (blast.velocity is set per case)
        settled/settled.h5 the bed, settled once, that every case starts from
        v168/ v184/ ...    one run directory per velocity (``v{velocity:g}``)
        hysteresis/        instead, with ``--hysteresis``: the one run of the up-and-down schedule
        table.csv, table.parquet, figures/*.png, report.html   (`tuyere.report`)
        lock               the sweep process writing into it
    """

    MANIFEST = "sweep.json"
    #: the run directory of a hysteresis sweep
    HYSTERESIS = "hysteresis"

    def __init__(self, path: str | Path):
        self.path = Path(path)

    @property
    def manifest_file(self) -> Path:
        return self.path / self.MANIFEST

    @property
    def case_file(self) -> Path:
        return self.path / CASE

    @property
    def settle_run(self) -> RunDir:
        return RunDir(self.path / "settled")

    @property
    def settled(self) -> Path:
        return self.settle_run.settled

    @staticmethod
    def case_dir_name(velocity: float) -> str:
        """Run directory name of one velocity: ``v{velocity:g}``."""
        return f"v{velocity:g}"

    def run(self, velocity: float) -> RunDir:
        return RunDir(self.path / self.case_dir_name(velocity))

    def manifest(self) -> dict:
        return read_json(self.manifest_file)

    def write_manifest(self, manifest: dict) -> None:
        write_json_atomic(self.manifest_file, manifest)
