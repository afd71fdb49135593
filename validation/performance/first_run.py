"""What a first `tuyere demo` spends its time on: the install, the compiler (per kernel family), the settle
and the blast (issue 26, "The first run").

Usage: python validation/performance/first_run.py [--repo PATH] [--work DIR] [--json]

Clones the repository at PATH (default: this checkout's committed HEAD) into DIR (default: a new temporary
folder), makes a fresh virtualenv there, times `pip install .`, then runs `tuyere demo` in that venv
with empty numba and bed caches (NUMBA_CACHE_DIR and TUYERE_CACHE inside DIR) under numba's compile
events, and again with the caches warm. Prints the wall times: install, the whole first demo, its
compile time by module of the kernels compiled (exclusive: a kernel's compile less the kernels it
compiled in turn), the kernels compiled with more than one signature, its settle, its blast (each with the compiles it triggered) and what follows (the morphology, the pictures,
the movie) from the run's log, and the second demo.
The machine (`lscpu`'s model name) and load (`os.getloadavg`) are printed with the figures; time on a
machine with other work running is an upper bound.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

# the demo, run inside the fresh venv, with numba's compile events summed by the kernel's module
_PROBE = r"""
import json, sys, time
from collections import defaultdict
from numba.core import event

totals, stack, count = defaultdict(float), [], defaultdict(int)

class Compiles(event.Listener):
    def on_start(self, ev):
        stack.append([time.perf_counter(), 0.0])
    def on_end(self, ev):
        start, inner = stack.pop()
        took = time.perf_counter() - start
        f = ev.data["dispatcher"].py_func
        totals[f.__module__] += took - inner
        count[f"{f.__module__}.{f.__qualname__}"] += 1
        if stack:
            stack[-1][1] += took

event.register("numba:compile", Compiles())
from tuyere.cli import main
start = time.perf_counter()
try:
    main(["demo", "--out", sys.argv[1], "--quiet"])
finally:
    json.dump({"demo_s": time.perf_counter() - start, "compile_s": dict(totals),
               "specialisations": {k: n for k, n in count.items() if n > 1}, "kernels": len(count)},
              open(sys.argv[2], "w"))
"""


def _timed(args, **kw) -> float:
    start = time.perf_counter()
    subprocess.run(args, check=True, **kw)
    return time.perf_counter() - start


def _phases(run: Path) -> dict:
    """Seconds from the run's log: the settle (its creation to the blast's start), the blast, and what
    follows it (the morphology, the pictures, the movie)."""
    stamps = {}
    for line in (run / "log.txt").read_text().splitlines():
        when, _, what = line.partition(" ")
        for key, start in (("created", "created run"), ("blast", "blast at"), ("done", "blast done"),
                           ("movie", "movie:")):
            if what.startswith(start):
                stamps[key] = datetime.fromisoformat(when)
    gap = lambda a, b: (stamps[b] - stamps[a]).total_seconds() if a in stamps and b in stamps else None
    return {"settle_s": gap("created", "blast"), "blast_s": gap("blast", "done"), "after_s": gap("done", "movie")}


def _machine() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        name = next(line.split(":", 1)[1].strip() for line in out.splitlines() if line.startswith("Model name"))
    except (OSError, StopIteration):
        name = platform.processor() or "unknown CPU"
    return f"{name}, {os.cpu_count()} cores"


def measure(repo: Path, work: Path) -> dict:
    """The install, the first (empty caches) and the second demo in a fresh clone of REPO under WORK."""
    clone = work / "clone"
    subprocess.run(["git", "clone", "-q", str(repo), str(clone)], check=True)
    venv = clone / ".venv"
    python = venv / "bin" / "python"
    load = os.getloadavg()[0]
    venv_s = _timed([sys.executable, "-m", "venv", str(venv)])
    install_s = _timed([str(python), "-m", "pip", "install", "-q", "."], cwd=clone)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(work / "numba"), "TUYERE_CACHE": str(work / "tuyere"),
           "MPLBACKEND": "Agg"}
    probe = work / "probe.py"
    probe.write_text(_PROBE)
    runs = []
    for k in (1, 2):
        record = work / f"demo{k}.json"
        wall = _timed([str(python), str(probe), str(work / f"run{k}"), str(record)], cwd=work, env=env,
                      stdout=subprocess.DEVNULL)
        runs.append({"wall_s": wall, **json.loads(record.read_text()), **_phases(work / f"run{k}")})
    return {"machine": _machine(), "load_1min": load, "commit": subprocess.run(
        ["git", "-C", str(clone), "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip(),
        "venv_s": venv_s, "pip_install_s": install_s, "first": runs[0], "second": runs[1],
        "total_first_s": venv_s + install_s + runs[0]["wall_s"]}


def main(argv: list[str]) -> int:
    repo = Path(argv[argv.index("--repo") + 1]) if "--repo" in argv else Path(__file__).resolve().parents[2]
    if not (repo / ".git").exists():
        print(f"error: --repo {repo}: not a git checkout", file=sys.stderr)
        return 2
    work = Path(argv[argv.index("--work") + 1]) if "--work" in argv else Path(tempfile.mkdtemp(prefix="first-run-"))
    work.mkdir(parents=True, exist_ok=True)
    if any(work.iterdir()):
        print(f"error: --work {work}: the folder must be empty", file=sys.stderr)
        return 2
    result = measure(repo, work)
    if "--json" in argv:
        print(json.dumps(result, indent=1))
        return 0
    first = result["first"]
    print(f"{result['machine']}, load {result['load_1min']:.2f}, commit {result['commit']}")
    print(f"venv {result['venv_s']:.1f} s, pip install . {result['pip_install_s']:.1f} s")
    print(f"first demo (empty caches) {first['wall_s']:.1f} s (in Python {first['demo_s']:.1f} s): settle "
          f"{first['settle_s']} s, blast {first['blast_s']} s, each with its compiles, then the morphology, "
          f"pictures and movie {first['after_s']} s (the run's log, whole seconds); "
          f"compile {sum(first['compile_s'].values()):.1f} s:")
    for module, s in sorted(first["compile_s"].items(), key=lambda kv: -kv[1]):
        print(f"  {module:40s} {s:6.1f} s")
    print(f"{first['kernels']} kernels compiled; more than one signature: {first['specialisations'] or 'none'}")
    print(f"second demo {result['second']['wall_s']:.1f} s (compile {sum(result['second']['compile_s'].values()):.1f} s)")
    print(f"clone to first result: {result['total_first_s']:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
