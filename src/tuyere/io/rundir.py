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
    movie.mp4          every particle snapshot as a frame (`tuyere.movie`); movie.gif where no encoder is found
    .movie-XXXX/       the movie's PNG frames while they are rendered (removed after)
    history.png, history.json   the bed's history: pressure drop, kinetic energy (`tuyere.history`)
    log.txt            what the run did
    lock               the process writing into it

Every file is written to a temporary name in the same folder and renamed into
place, so a killed run never leaves a half-written file under a real name. A
write that fails (a full disk, a read-only folder) raises `WriteError`: one
line, exit 3, and the files already in place stay as they were.

A process that writes into a run directory holds its ``lock`` file (`lock`):
an OS lock on it for the life of the process (the kernel releases it when
the process dies), the host and process id in it for the messages; a lock
file that no process locks is taken over.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import re
import socket
import tempfile
import time
import warnings
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path

from tuyere.errors import CaseError, SimulationError, TuyereWarning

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
#: the movie by its container: MP4 (H.264), or the GIF of the fallback (`tuyere.movie`)
MOVIE = {"mp4": "movie.mp4", "gif": "movie.gif"}
#: the prefix of the movie's temporary frame folder inside the run folder
MOVIE_FRAMES_PREFIX = ".movie-"
HISTORY = "history.png"
HISTORY_DATA = "history.json"
#: the gas fields as pictures (`tuyere.fieldmaps`): ``FIELDS_DIR/<field>.png``, ``fields.npz``, ``fields.json``
FIELDS_DIR = "fields"
#: the run's page (`tuyere.report.run_page`)
PAGE = "report.html"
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
#: errors of ``flock`` that mean the file system gives no lock at all (NFS mounted without a lock
#: manager, some FUSE file systems), or none through a read-only descriptor (EBADF: NFS sends
#: ``flock`` as a POSIX lock, whose exclusive kind needs a file open for writing): the lock then
#: falls back to the host and process id in the file
_NO_OS_LOCK = frozenset({errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOTSUP, errno.ENOSYS, errno.EINVAL, errno.EBADF})
#: file systems shared between hosts (``/proc/self/mountinfo``'s type); of these only ``nfs4``
#: carries the lock to every host (the server keeps it), unless mounted with local flock locks
_NETWORK_FS = frozenset({"nfs", "nfs4", "cifs", "smb3", "smbfs", "ceph", "glusterfs", "lustre", "gpfs", "beegfs",
                         "9p", "afs", "ncpfs", "virtiofs", "davfs", "ocfs2", "gfs2"})
#: how long a held lock is tried again before it is refused, s (`lock_holder` holds it for an instant)
_SETTLE_S = 0.5


class _NoOSLock(Exception):
    """The file system gives no OS lock; the lock falls back to the name in the file."""


def _holder(path: Path) -> tuple[str, int] | None:
    """(host, pid) written in a lock file, or None if it is unreadable."""
    try:
        host, pid = path.read_text().split()
        return host, int(pid)
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    """``os.kill(pid, 0)`` finds the process (a zombie too: only the OS lock tells it is gone)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def file_system(path: str | Path) -> tuple[str, str] | None:
    """(type, mount and super options) of the file system holding ``path``, from /proc/self/mountinfo.

    None where that file cannot be read (not Linux).
    """
    target = os.path.realpath(path)
    best = None
    try:
        with open("/proc/self/mountinfo") as f:
            for line in f:
                left, _, right = line.partition(" - ")
                fields, tail = left.split(), right.split()
                if len(fields) < 6 or len(tail) < 3:
                    continue
                mount = fields[4].replace("\\040", " ")
                if (target == mount or target.startswith(mount.rstrip("/") + "/")) and (
                        best is None or len(mount) >= len(best[0])):
                    best = (mount, tail[0], f"{fields[5]},{tail[2]}")
    except OSError:
        return None
    return None if best is None else best[1:]


def lock_reaches_other_hosts(path: str | Path) -> bool:
    """Whether the OS lock on a file in ``path`` stops a process on another host.

    True on a local file system (one kernel holds every lock: other hosts cannot
    mount it) and on NFS version 4 (the server keeps the lock), unless mounted
    with ``local_lock=flock``/``all`` or ``nolock`` (the lock then stays on the
    client); False on other shared file systems and where the file system is
    unknown. There a lock file written by another host is never taken over.
    """
    fs = file_system(path)
    if fs is None:
        return False
    kind, options = fs
    opts = set(options.split(","))
    if kind == "nfs4":
        return not ({"local_lock=flock", "local_lock=all", "nolock"} & opts)
    return kind not in _NETWORK_FS and not kind.startswith("fuse")


def _same_file(fd: int, path: Path) -> bool:
    """``fd`` is the file now at ``path`` (not one unlinked or replaced since it was opened)."""
    try:
        a, b = os.fstat(fd), os.stat(path)
    except FileNotFoundError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _try_flock(fd: int) -> bool:
    """Take the exclusive OS lock on ``fd`` without waiting: True, or False when another holds it."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError as err:
        if err.errno in _NO_OS_LOCK:
            raise _NoOSLock(os.strerror(err.errno)) from None
        raise
    return True


def _open_lock_file(path: Path) -> int:
    """``path`` open for writing (an exclusive lock over NFS needs it), else for reading (another user's)."""
    try:
        return os.open(path, os.O_RDWR)
    except PermissionError:
        return os.open(path, os.O_RDONLY)


def _in_use(run_dir, path: Path, holder) -> CaseError:
    who = "another process" if holder is None else f"process {holder[1]} on {holder[0]}"
    return CaseError(f"{run_dir}: in use by {who} (lock file {path}); wait for it to finish or stop it")


def _take(run_dir, path: Path, host: str) -> int:
    """Hold the OS lock on ``path``, a file naming this process; returns its descriptor.

    The file is made beside ``path`` with its content and its lock, then
    linked to ``path`` (made whole at once, or not at all) or, when ``path``
    holds a file that no process locks, renamed over it. A lock that stays
    held for `_SETTLE_S` (a writer, not a probe of `lock_holder`) raises
    `CaseError` naming the process in the file; `_NoOSLock` when the file
    system gives no lock.
    """
    me = (host, os.getpid())
    deadline = time.monotonic() + _SETTLE_S
    while True:
        fd, tmp = tempfile.mkstemp(prefix=f".{LOCK}.", suffix=".tmp", dir=path.parent)
        keep = False
        try:
            os.write(fd, f"{host} {os.getpid()}\n".encode())
            os.chmod(tmp, 0o666 & ~_UMASK)
            _try_flock(fd)                         # a new file: free, unless locks are unsupported
            try:
                os.link(tmp, path)                 # no lock file yet: ours, whole
                keep = True
                return fd
            except FileExistsError:
                pass
            try:
                old = _open_lock_file(path)
            except FileNotFoundError:              # released meanwhile: try again
                continue
            try:
                if not _try_flock(old):
                    if time.monotonic() < deadline:
                        time.sleep(0.02)
                        continue
                    raise _in_use(run_dir, path, _holder(path))
                if not _same_file(old, path):      # replaced or released meanwhile: try again
                    continue
                holder = _holder(path)             # nobody holds it: a stale lock
                if holder is not None and holder[0] != host and not lock_reaches_other_hosts(path.parent):
                    kind = (file_system(path.parent) or ("an unknown file system",))[0]
                    raise CaseError(f"{run_dir}: in use by process {holder[1]} on {holder[0]} (lock file {path}; "
                                    f"on {kind} a lock does not reach other hosts, so the name in it decides); "
                                    "wait for it to finish, or delete the lock file if that process is gone")
                os.replace(tmp, path)              # ours, locked, in its place
            finally:
                os.close(old)
            if holder is not None and holder != me and (holder[0] != host or _alive(holder[1])):
                warnings.warn(f"{path} named process {holder[1]} on {holder[0]}, which holds no lock on it "
                              "(it is not writing this folder); taken over", TuyereWarning, stacklevel=4)
            keep = True
            return fd
        finally:
            if not keep:
                os.close(fd)
            Path(tmp).unlink(missing_ok=True)


def _take_by_name(run_dir, path: Path, host: str) -> None:
    """The lock without an OS lock: the file's host and process id decide (the fallback).

    A lock of this host whose process is gone (``os.kill``) is stale and
    taken over; a lock of another host never is.
    """
    for _ in range(2):
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{LOCK}.", suffix=".tmp", dir=path.parent)
            with os.fdopen(fd, "w") as f:
                f.write(f"{host} {os.getpid()}\n")
            try:
                os.link(tmp, path)  # made with its content at once, or not at all
            finally:
                os.unlink(tmp)
            return
        except FileExistsError:
            holder = _holder(path)
            if holder is not None and (holder[0] != host or _alive(holder[1])):
                raise _in_use(run_dir, path, holder) from None
            path.unlink(missing_ok=True)  # stale: its process is gone
    raise CaseError(f"{run_dir}: another process took the lock {path} at the same moment; try again")


@contextmanager
def lock(run_dir: str | Path):
    """Hold ``run_dir/lock`` while writing into ``run_dir``; re-entrant within one process.

    The file names the host and process; the process holds an OS lock on it
    (``flock``) for as long as it writes, and the kernel drops that lock when
    the process dies, however it dies (a zombie that no parent reaps holds
    none). So a lock file whose lock nobody holds is stale and is taken over
    (with a warning when it names a live process: one that is not writing
    here), and `CaseError` names the process that holds it. A lock file of
    another host is taken over only where the lock reaches other hosts
    (`lock_reaches_other_hosts`). Where the file system gives no OS lock,
    the name in the file decides, as before OS locks (`_take_by_name`), with
    a warning that says so.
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
    try:
        fd = _take(run_dir, path, host)
    except _NoOSLock as err:
        warnings.warn(f"{path}: the file system gives no lock ({err}); the lock falls back to the host and "
                      "process id written in it (a process of another host is never taken over)", TuyereWarning,
                      stacklevel=3)
        fd = None
        try:
            _take_by_name(run_dir, path, host)
        except OSError as err2:
            raise write_error(path, err2) from None
    except OSError as err:
        raise write_error(path, err) from None
    _held[path] = 1
    try:
        yield
    finally:
        del _held[path]
        try:
            if fd is None:
                if _holder(path) == (host, os.getpid()):
                    path.unlink(missing_ok=True)
            elif _same_file(fd, path):
                path.unlink(missing_ok=True)     # while it is held: a process that opened it retries
        finally:
            if fd is not None:
                os.close(fd)


def lock_holder(path: str | Path) -> tuple[str, int] | None:
    """(host, pid) named in the lock file ``path`` when a process holds it, else None.

    Held means: its OS lock is taken (tried without waiting, and released at
    once), or, where the file system gives no OS lock, the name's rule of
    `_take_by_name`.
    """
    path = Path(path)
    holder = _holder(path)
    if holder is None:
        return None
    if path.resolve() in _held:
        return holder
    try:
        fd = _open_lock_file(path)
    except OSError:
        return None
    try:
        free = _try_flock(fd)
    except _NoOSLock:
        return None if holder[0] == socket.gethostname() and not _alive(holder[1]) else holder
    except OSError:
        return holder
    finally:
        os.close(fd)
    if free:
        return holder if holder[0] != socket.gethostname() and not lock_reaches_other_hosts(path.parent) else None
    return holder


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

    def movie(self, container: str) -> Path:
        """The run's movie in ``container`` (a key of `MOVIE`: ``mp4`` or ``gif``)."""
        return self.path / MOVIE[container]

    @property
    def history(self) -> Path:
        return self.path / HISTORY

    @property
    def history_data(self) -> Path:
        return self.path / HISTORY_DATA

    @property
    def fields_dir(self) -> Path:
        return self.path / FIELDS_DIR

    @property
    def page(self) -> Path:
        return self.path / PAGE

    def owns(self, path: str | Path) -> bool:
        """``path`` is absent, or a file this run wrote: summary.json's ``outputs`` names it (relative to the
        run folder) with its SHA-256 (`record_outputs`). A file there that it does not name is the user's."""
        path = Path(path)
        if not path.exists():
            return True
        try:
            name = str(path.resolve().relative_to(self.path.resolve()))
        except ValueError:
            return False
        return path.is_file() and (self.summary().get("outputs") or {}).get(name) == file_sha256(path)

    def record_outputs(self, paths) -> dict:
        """Name ``paths`` (files inside the run folder) in summary.json's ``outputs`` with their SHA-256."""
        outputs = dict(self.summary().get("outputs") or {})
        for p in paths:
            outputs[str(Path(p).resolve().relative_to(self.path.resolve()))] = file_sha256(p)
        return self.update(outputs=outputs)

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
        """(host, pid) of the process that holds the lock (`lock_holder`), or None."""
        return lock_holder(self.path / LOCK)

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
