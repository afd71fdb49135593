"""Open a report in headless Chromium: a screenshot, the rendered DOM and the console errors.

``python -m tuyere.report.browser REPORT.html [OUT.png]`` prints one JSON
object (exit 0 when the page rendered non-blank, every image decoded, its
movie (a run's page, `tuyere.report.run_page`) played where it has one, and
nothing was logged as a console error; 1 otherwise; 2 without Chromium).
Debian's ``chromium`` package is looked up on PATH (``chromium``,
``chromium-browser``, ``google-chrome``) or taken from ``$CHROMIUM``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-dev-shm-usage", "--hide-scrollbars", "--mute-audio")
CONSOLE_ERROR = re.compile(r"(Uncaught|ERROR:CONSOLE|CONSOLE\(\d+\)\].*(error|Error))")


def find_chromium() -> str | None:
    env = os.environ.get("CHROMIUM")
    if env and shutil.which(env):
        return shutil.which(env)
    for name in NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def _run(cmd, timeout):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def _console_errors(stderr: str) -> list[str]:
    return [line.strip() for line in stderr.splitlines() if CONSOLE_ERROR.search(line)]


def _png_stats(path: Path) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    img = plt.imread(path)[..., :3]
    gray = img.mean(axis=2)
    return {"shape": list(img.shape[:2]), "std": float(gray.std()),
            "non_white_fraction": float(np.mean(gray < 0.97)), "distinct_colors": int(len(np.unique(
                (img[::4, ::4] * 255).astype("uint8").reshape(-1, 3), axis=0)))}


def check_page(html_path, png_path=None, *, chromium: str | None = None, window=(1280, 2400),
               timeout: float = 90.0) -> dict:
    """Screenshot ``html_path`` (to ``png_path``) and dump its DOM in headless Chromium.

    Returns a dict: png, png stats (std, non-white fraction), images_ok
    ("N/M" as the page's own check found), movie (the page's ``data-movie``:
    ``plays``, ``error``, ``loading``, ``none``; None on a page without the
    check), console_errors (lines of Chromium's log), dom_chars, ok. Raises
    FileNotFoundError without Chromium.
    """
    exe = chromium or find_chromium()
    if exe is None:
        raise FileNotFoundError("chromium not found (apt-get install -y chromium)")
    html_path = Path(html_path).resolve()
    png_path = Path(png_path) if png_path else html_path.with_suffix(".png")
    png_path = png_path.resolve()
    url = html_path.as_uri()
    with tempfile.TemporaryDirectory(prefix="tuyere-chromium-") as profile:
        common = [exe, *FLAGS, f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0",
                  "--virtual-time-budget=5000"]
        shot = _run([*common, f"--screenshot={png_path}", f"--window-size={window[0]},{window[1]}", url], timeout)
        dom = _run([*common, "--dump-dom", url], timeout)
    errors = _console_errors(shot.stderr) + _console_errors(dom.stderr)
    m = re.search(r'data-images-ok="(\d+)/(\d+)"', dom.stdout)
    images_ok = f"{m.group(1)}/{m.group(2)}" if m else None
    mv = re.search(r'data-movie="(\w+)"', dom.stdout)
    movie = mv.group(1) if mv else None
    stats = _png_stats(png_path) if png_path.is_file() else {}
    nonblank = bool(stats) and stats["std"] > 0.01 and stats["non_white_fraction"] > 0.005
    ok = (nonblank and not errors and m is not None and m.group(1) == m.group(2) and movie in (None, "none", "plays")
          and shot.returncode == 0 and dom.returncode == 0)
    return {"png": str(png_path), "png_stats": stats, "nonblank": nonblank, "images_ok": images_ok, "movie": movie,
            "console_errors": errors, "dom_chars": len(dom.stdout), "dom": dom.stdout,
            "returncodes": [shot.returncode, dom.returncode], "ok": ok}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if argv else 2
    try:
        res = check_page(argv[0], argv[1] if len(argv) > 1 else None)
    except FileNotFoundError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    res.pop("dom")
    print(json.dumps(res))
    return 0 if res["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
