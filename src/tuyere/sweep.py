"""Velocity sweeps: one settled bed, one coupled case per blast velocity, on Dask.

A sweep directory is laid out as `tuyere.io.rundir.SweepDir` says: the
manifest ``sweep.json``, the base case, the bed settled once in
``settled/settled.h5``, one run directory per velocity (``v{velocity:g}``)
and the report (`tuyere.report`).

`run_sweep` settles the bed through an injected ``settle_one(case, path)`` and
runs each velocity through an injected ``run_one(case, run_dir, settled_path,
*, resume) -> summary``, so that the orchestration is testable without the
coupled solver; the command line injects ``tuyere.runner.blast_case`` and
``tuyere.runner.settle_one`` (or, while that is absent, an adapter over
``tuyere.runner.start_run``/``settle_bed``/``resume``).

With ``hysteresis`` the sweep is one run instead, of the up-and-down schedule
over the velocities (`hysteresis_schedule`), in ``hysteresis/``; its table has
one row a plateau (`tuyere.report`).

Resume: a re-run with the same arguments skips the cases whose
``summary.json`` says ``stage = "done"``, calls ``run_one(..., resume=True)``
for those with a checkpoint (``checkpoint.h5`` or
``checkpoint/checkpoint.json``, `tuyere.blast`), and starts the others
afresh (a run folder without a checkpoint is cleared first). The settled
bed is reused when the manifest says it was finished.

Scale: cases run as Dask tasks, by default on a `distributed.LocalCluster` of
worker processes sized to the machine (nothing to start by hand), or on an
existing scheduler given by address (``tcp://HOST:PORT``). With a remote
scheduler the workers read and write the sweep directory by path, so it (and
the settled bed in it) must be on a file system the workers share, and
``run_one`` must be importable there (functions from installed modules travel
by reference; others are pickled by value with cloudpickle).
"""

from __future__ import annotations

import asyncio
import math
import os
import shutil
import time
import traceback
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Callable

from tuyere.case import Case, case_from_dict
from tuyere.errors import CaseError, SimulationError, TuyereError
from tuyere.io import rundir
from tuyere.io.rundir import RunDir, SweepDir
#: seconds to wait for an existing scheduler to answer
CONNECT_TIMEOUT_S = 10.0

#: summary keys a case reports (absent keys are missing data, not errors)
SUMMARY_KEYS = ("particles", "blast_velocity_m_s", "wall_time_s", "void_depth_mm", "void_height_mm",
                "void_area_mm2", "best_level", "void_depth_mm_p50", "void_height_mm_p50",
                *(f"void_{q}_{kind}" for kind in ("ci95", "ci95_sampling", "ci95_method")
                  for q in ("depth_mm", "height_mm", "area_mm2", "h_over_d")),
                "void_autocorrelation_frames", "void_stable_from_s")


# ---------------------------------------------------------------- inputs

def parse_velocities(text: str) -> list[float]:
    """``"168,184,200"`` -> [168.0, 184.0, 200.0]; raises `CaseError` naming the bad item."""
    items = [s.strip() for s in str(text).split(",")]
    if not any(items):
        raise CaseError("--velocities: a comma-separated list of blast velocities in m/s expected, e.g. 168,184,200")
    out = []
    for s in items:
        if not s:
            raise CaseError(f"--velocities '{text}': empty item")
        try:
            out.append(float(s))
        except ValueError:
            raise CaseError(f"--velocities: '{s}' is not a number (m/s expected)") from None
    return check_velocities(out)


def check_velocities(velocities) -> list[float]:
    """Positive finite velocities, duplicates dropped, order kept; raises `CaseError`."""
    vs = [float(v) for v in velocities]
    if not vs:
        raise CaseError("velocities: at least one blast velocity expected (blast.sweep is empty)")
    for v in vs:
        if not math.isfinite(v) or v <= 0:
            raise CaseError(f"velocities: {v:g} m/s is not a positive blast velocity")
    seen, out = set(), []
    for v in vs:
        key = SweepDir.case_dir_name(v)
        if key not in seen:
            seen.add(key)
            out.append(v)
    return out


def case_key(case: Case, *, hysteresis: bool = False) -> str:
    """What must agree for two sweeps to share one sweep directory (the settled bed and the blast set-up).

    A plain sweep's runs read no schedule keys (blast.ramp_s, morphology.plateau_window): they are left out.
    """
    data = case.model_dump(mode="json")
    for key in ("velocity", "sweep", "schedule") + (() if hysteresis else ("ramp_s",)):
        data["blast"].pop(key, None)
    if not hysteresis:
        data["morphology"].pop("plateau_window", None)
    data.pop("description", None)
    if data.get("flow") is None:  # a case without [flow] keeps the key it had before the section existed
        data.pop("flow", None)
    return rundir.case_hash(data)


def hysteresis_schedule(velocities, duration: float) -> list[list[float]]:
    """The up-and-down protocol: up through ``velocities`` (m/s, sorted), then back down, the top once;
    each plateau ``duration`` s. Raises `CaseError` for fewer than two velocities.

    >>> hysteresis_schedule([55, 40, 70], 0.5)
    [[40.0, 0.5], [55.0, 0.5], [70.0, 0.5], [55.0, 0.5], [40.0, 0.5]]
    """
    up = sorted(check_velocities(velocities))
    if len(up) < 2:
        raise CaseError(f"--hysteresis: at least two velocities expected to go up and down, got {up}")
    return [[v, float(duration)] for v in up + up[-2::-1]]


# ---------------------------------------------------------------- per-case status

def _run_case_task(run_one_blob: bytes, case_data: dict, run_dir: str, settled_path: str, resume: bool,
                   threads: int | None = None) -> dict:
    """What a worker runs for one velocity: ``run_one`` on ``threads`` numba threads, timed; returns its summary.

    ``threads`` None: the worker's share of its machine, cores / the tasks it runs at once.
    """
    import cloudpickle
    import numba

    # numba's thread count is per calling thread, so this holds for a threaded worker too
    numba.set_num_threads(min(int(threads or _worker_share()), numba.config.NUMBA_NUM_THREADS))

    run_one = cloudpickle.loads(run_one_blob)
    case = case_from_dict(case_data, "sweep case")
    t0 = time.perf_counter()
    summary = run_one(case, Path(run_dir), Path(settled_path), resume=resume)
    wall = time.perf_counter() - t0
    if summary is None:
        summary = RunDir(run_dir).summary()
    if not isinstance(summary, dict):
        raise TypeError(f"run_one returned {type(summary).__name__}, a summary dict expected")
    return {"summary": dict(summary), "task_wall_time_s": wall, "host": os.uname().nodename, "pid": os.getpid(),
            "threads": numba.get_num_threads()}


def _worker_share() -> int:
    """Cores of this machine over the tasks this Dask worker runs at once (``dask worker --nthreads``)."""
    from distributed import get_worker

    try:
        tasks = get_worker().state.nthreads
    except ValueError:  # not on a worker: a plain call
        tasks = 1
    return max(1, (os.cpu_count() or 1) // max(1, tasks))


# ---------------------------------------------------------------- the cluster

def check_scheduler_address(scheduler: str) -> str:
    """``SCHEME://HOST:PORT`` (e.g. tcp://10.0.0.5:8786), stripped; raises `CaseError`."""
    address = str(scheduler).strip()
    scheme, sep, rest = address.partition("://")
    host, colon, port = rest.rpartition(":")
    if not sep or not scheme.isalpha() or not colon or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise CaseError(f"--scheduler '{scheduler}': a scheduler address like tcp://HOST:PORT expected")
    return address


async def _probe_scheduler(address: str, timeout: float) -> None:
    """Connect and ask for the scheduler's identity, all within ``timeout``: `Client` waits forever
    on a port whose server accepts but does not speak Dask."""
    from distributed.comm import connect

    comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout)
    try:
        await asyncio.wait_for(comm.write({"op": "identity", "reply": True}), timeout)
        await asyncio.wait_for(comm.read(), timeout)
    finally:
        comm.abort()


def default_workers(n_cases: int) -> int:
    """Worker processes for ``n_cases``: one a core, at most one a case."""
    return max(1, min(n_cases, os.cpu_count() or 1))


class _Cluster:
    """A `distributed.Client` on a fresh LocalCluster, on a scheduler address, or one given."""

    def __init__(self, scheduler, n_workers: int, *, threads: int | None = None,
                 connect_timeout: float = CONNECT_TIMEOUT_S):
        self.cluster = None
        self.own_client = True
        self.description = ""
        self.threads = threads  # numba threads per case; None: the worker's own
        from distributed import Client

        if scheduler is not None and not isinstance(scheduler, str):
            self.client, self.own_client = scheduler, False  # an existing Client
            self.description = f"given client {getattr(scheduler, 'scheduler', '')}"
            return
        if scheduler in (None, "processes", "threads"):
            from distributed import LocalCluster

            processes = scheduler != "threads"
            if threads is None:
                # set in the task: a worker process has imported numba (all cores) before a
                # Nanny's env= would reach it, so 2 workers on 2 cores would run 4 threads
                self.threads = max(1, (os.cpu_count() or 1) // n_workers)
            self.cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=processes,
                                        dashboard_address=None, silence_logs=40)
            self.client = Client(self.cluster)
            self.description = f"LocalCluster ({n_workers} {'processes' if processes else 'threads'})"
            return
        address = check_scheduler_address(scheduler)
        try:
            asyncio.run(_probe_scheduler(address, connect_timeout))
            self.client = Client(address, timeout=connect_timeout)
        except (OSError, TimeoutError) as err:
            raise CaseError(f"--scheduler {address}: no Dask scheduler answered within {connect_timeout:g} s "
                            f"({type(err).__name__})") from None
        self.description = f"scheduler {address}"

    def n_workers(self) -> int:
        try:
            return len(self.client.scheduler_info().get("workers", {}))
        except Exception:  # noqa: BLE001 - informational only
            return 0

    def close(self):
        if self.own_client:
            try:
                self.client.close()
            except Exception:  # noqa: BLE001 - closing must not hide the sweep's own outcome
                pass
        if self.cluster is not None:
            try:
                self.cluster.close()
            except Exception:  # noqa: BLE001 - closing must not hide the sweep's own outcome
                pass


# ---------------------------------------------------------------- the sweep

@dataclass
class SweepResult:
    """What `run_sweep` did: the directory, each case's status and summary, the wall time."""

    out_dir: Path
    cases: dict = field(default_factory=dict)  # "v168" -> {"velocity", "status", "summary", ...}
    wall_time_s: float = 0.0
    settle_wall_time_s: float = 0.0
    failed: list = field(default_factory=list)
    files: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"out_dir": str(self.out_dir), "wall_time_s": self.wall_time_s,
                "settle_wall_time_s": self.settle_wall_time_s, "failed": list(self.failed),
                "cases": self.cases, "files": [str(f) for f in self.files]}


def _now() -> str:
    return datetime.now().isoformat(timespec="seconds")


def _emit(progress, **event):
    if progress is not None:
        progress(event)


def _load_manifest(out_dir: Path, case: Case, hysteresis: bool) -> dict:
    path = SweepDir(out_dir).manifest_file
    if not path.is_file():
        return {}
    try:
        manifest = rundir.read_json(path)
    except CaseError:
        raise CaseError(f"{path}: unreadable sweep manifest (remove it to start the sweep afresh)") from None
    if bool(manifest.get("hysteresis")) != hysteresis:
        held, asked = ("a hysteresis sweep", "a plain one") if not hysteresis else ("a plain sweep", "--hysteresis")
        raise CaseError(f"--out {out_dir}: holds {held}; use another folder for {asked}")
    if manifest.get("case_key") not in (None, case_key(case, hysteresis=hysteresis)):
        raise CaseError(f"--out {out_dir}: holds a sweep of another case set-up ({manifest.get('case')}); "
                        f"use another folder")
    return manifest


def run_sweep(case: Case, velocities, out_dir, *, run_one: Callable, settle_one: Callable,
              scheduler=None, n_workers: int | None = None, threads: int | None = None,
              progress: Callable | None = None, report: bool = True, hysteresis: bool = False,
              connect_timeout: float = CONNECT_TIMEOUT_S) -> SweepResult:
    """Settle ``case``'s bed once and run one case per velocity from it, as Dask tasks.

    Parameters
    ----------
    case : Case
        The base case, without a blast.schedule; each task gets a copy with ``blast.velocity`` set.
    velocities : sequence of float
        Blast velocities at the tuyere tip, m/s (positive; duplicates dropped).
    hysteresis : bool
        One run instead, into ``hysteresis/``: the up-and-down schedule over the velocities
        (`hysteresis_schedule`), each plateau time.end long.
    out_dir : path
        The sweep directory (created; re-use it to resume).
    run_one : callable
        ``run_one(case, run_dir, settled_path, *, resume) -> dict``: runs one
        case into ``run_dir`` from the bed at ``settled_path`` (continuing from
        ``run_dir/checkpoint.h5`` when ``resume``) and returns its summary
        (the content of ``run_dir/summary.json``, with ``stage = "done"``
        when finished). Runs on a Dask worker.
    settle_one : callable
        ``settle_one(case, path) -> None``: writes the settled bed file at
        ``path``. Runs in this process, once per sweep directory.
    scheduler : None, "processes", "threads", str or distributed.Client
        None or "processes": a LocalCluster of worker processes (one thread
        each) started and stopped here; "threads": the same in this process
        (for tests and debugging); "tcp://HOST:PORT": an existing scheduler;
        or a Client to use as it is.
    n_workers : int, optional
        Workers of the LocalCluster; default one a core, at most one a case.
    threads : int, optional
        Numba threads per case; default cores / workers on the LocalCluster,
        and on a scheduler's workers their machine's cores / the tasks each
        worker runs at once (``dask worker --nthreads``; several worker
        processes on one machine need ``threads`` given). Capped at the
        worker's ``NUMBA_NUM_THREADS``.
    progress : callable, optional
        Called with one dict per event (``event`` = settle-start, settle-done,
        case-skip, case-start, case-done, case-failed, done).
    report : bool
        Write the table, figures and ``report.html`` at the end (`tuyere.report`).

    Returns
    -------
    SweepResult

    Raises
    ------
    CaseError
        Bad velocities, an out folder that holds another sweep, an unreachable scheduler.
    """
    velocities = check_velocities(velocities)
    if case.blast.schedule is not None:
        raise CaseError("blast.schedule: a sweep makes its own blasts (one a velocity, or the up-and-down schedule "
                        "of --hysteresis); a case without a schedule expected")
    if hysteresis:
        runs = [(SweepDir.HYSTERESIS, None,
                 case.for_schedule(hysteresis_schedule(velocities, case.time.end)))]
    else:
        runs = [(SweepDir.case_dir_name(v), v, case.for_velocity(v)) for v in velocities]
    from tuyere.gas import GasGrid

    GasGrid.from_case(case)  # a grid that misses the tuyere fails before the settle
    if n_workers is not None and int(n_workers) < 1:
        raise CaseError(f"--workers {n_workers}: a positive number of workers expected")
    if threads is not None and int(threads) < 1:
        raise CaseError(f"--threads {threads}: a positive number of threads expected")
    if isinstance(scheduler, str) and scheduler not in ("processes", "threads"):
        check_scheduler_address(scheduler)
    out_dir = Path(out_dir).resolve()
    if out_dir.exists() and not out_dir.is_dir():
        raise CaseError(f"--out {out_dir}: exists and is not a folder")
    sweep = SweepDir(out_dir)
    if out_dir.is_dir() and not sweep.manifest_file.is_file() and any(out_dir.iterdir()):
        raise CaseError(f"--out {out_dir}: a folder with files that is not a tuyere sweep; "
                        "an empty or new folder expected (nothing in it was touched)")
    out_dir.mkdir(parents=True, exist_ok=True)
    with rundir.lock(out_dir):  # a second sweep of this folder is refused, naming this one
        manifest = _load_manifest(out_dir, case, hysteresis)
        wall0 = time.perf_counter()

        manifest.update(case=case.name, case_key=case_key(case, hysteresis=hysteresis), updated=_now())
        if hysteresis:
            manifest["hysteresis"] = True
        manifest.setdefault("started", _now())
        cases = manifest.setdefault("cases", {})
        for name, v, run_case in runs:
            entry = {"velocity_m_s": v} if v is not None else {"schedule": run_case.blast.schedule}
            cases.setdefault(name, {**entry, "run_dir": name, "status": "pending", "attempts": 0})
        rundir.write_text_atomic(sweep.case_file, case.to_toml())
        sweep.write_manifest(manifest)

        # 1. which cases to run, and how
        todo = []
        for name, v, run_case in runs:
            run_dir = out_dir / name
            status = RunDir(run_dir).status()
            if status == "done":
                cases[name]["status"] = "done"
                cases[name]["summary"] = RunDir(run_dir).summary()
                _emit(progress, event="case-skip", velocity=v, run=name, run_dir=str(run_dir))
                continue
            todo.append((v, name, run_dir, status, run_case))
        SweepDir(out_dir).write_manifest(manifest)

        result = SweepResult(out_dir=out_dir)
        settled_path = sweep.settled
        if todo:
            import cloudpickle

            blob = cloudpickle.dumps(run_one)
            workers = n_workers or default_workers(len(todo))
            # connect first: an unreachable scheduler is found before a long settle
            cluster = _Cluster(scheduler, workers, threads=threads, connect_timeout=connect_timeout)
            manifest["scheduler"] = cluster.description
            try:
                # 2. the settled bed, once
                result.settle_wall_time_s = _settle(case, settled_path, settle_one, manifest, out_dir, progress)
                jobs = []
                for v, name, run_dir, status, run_case in todo:
                    if status == "stale":
                        # files but no checkpoint: nothing to continue from; start afresh
                        shutil.rmtree(run_dir)
                    jobs.append((v, name, run_dir, status == "resume", run_case))
                # 3. the cases, as Dask tasks
                _run_tasks(cluster, blob, jobs, settled_path, manifest, out_dir, progress, cluster.threads)
            finally:
                cluster.close()

        manifest["wall_time_s"] = manifest.get("wall_time_s", 0.0) + (time.perf_counter() - wall0)
        manifest["finished"] = _now()
        SweepDir(out_dir).write_manifest(manifest)
        result.cases = {k: dict(v) for k, v in cases.items()}
        result.failed = [k for k, v in cases.items() if v.get("status") in ("failed", "incomplete")]
        result.wall_time_s = time.perf_counter() - wall0
        if report:
            from tuyere.report import build_report

            result.files = build_report(out_dir)
        _emit(progress, event="done", wall_time_s=result.wall_time_s, failed=result.failed)
        return result


def _settle(case: Case, settled_path: Path, settle_one: Callable, manifest: dict, out_dir: Path, progress) -> float:
    """Settle the bed unless the manifest says it is settled; returns the wall time spent."""
    settle = manifest.setdefault("settle", {})
    if settle.get("done") and settled_path.is_file():
        _emit(progress, event="settle-skip", path=str(settled_path))
        return 0.0
    settled_path.parent.mkdir(parents=True, exist_ok=True)
    _emit(progress, event="settle-start", path=str(settled_path))
    t0 = time.perf_counter()
    settle_one(case, settled_path)
    wall = time.perf_counter() - t0
    if not settled_path.is_file():
        raise SimulationError(f"settling wrote no settled bed at {settled_path}")
    settle.update(done=True, path=str(settled_path.relative_to(out_dir)), wall_time_s=wall, finished=_now())
    SweepDir(out_dir).write_manifest(manifest)
    _emit(progress, event="settle-done", path=str(settled_path), wall_time_s=wall)
    return wall


def _run_tasks(cluster: _Cluster, blob: bytes, todo, settled_path: Path, manifest: dict,
               out_dir: Path, progress, threads: int | None) -> None:
    from distributed import as_completed

    client = cluster.client
    cases = manifest["cases"]
    futures = {}
    for v, name, run_dir, resume, run_case in todo:
        data = run_case.model_dump(mode="json")
        fut = client.submit(_run_case_task, blob, data, str(run_dir), str(settled_path), resume, threads,
                            key=f"tuyere-case-{name}-{time.time_ns()}", pure=False)
        futures[fut] = (v, name, run_dir, resume)
        cases[name].update(status="running", resume=resume, submitted=_now(),
                           attempts=cases[name].get("attempts", 0) + 1)
        cases[name].pop("error", None)
        _emit(progress, event="case-start", velocity=v, run=name, run_dir=str(run_dir), resume=resume)
    SweepDir(out_dir).write_manifest(manifest)
    for fut in as_completed(list(futures)):
        v, name, run_dir, resume = futures[fut]
        entry = cases[name]
        try:
            out = fut.result()
        except Exception as err:  # noqa: BLE001 - one failed case must not stop the others
            msg = str(err) if isinstance(err, TuyereError) else f"{type(err).__name__}: {err}"
            entry.update(status="failed", error=msg.strip().splitlines()[0] if msg.strip() else type(err).__name__,
                         finished=_now())
            entry["traceback_tail"] = "".join(traceback.format_exception(err))[-2000:]
            _emit(progress, event="case-failed", velocity=v, run=name, run_dir=str(run_dir), error=entry["error"])
        else:
            summary = out["summary"]
            done = summary.get("stage", "done") == "done" or RunDir(run_dir).status() == "done"
            entry.update(status="done" if done else "incomplete", summary=summary,
                         task_wall_time_s=out["task_wall_time_s"], host=out["host"], pid=out["pid"],
                         threads=out["threads"], finished=_now())
            _emit(progress, event="case-done", velocity=v, run=name, run_dir=str(run_dir), summary=summary,
                  wall_time_s=out["task_wall_time_s"])
        SweepDir(out_dir).write_manifest(manifest)
