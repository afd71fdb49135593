"""``tuyere morph`` and ``tuyere bench morph``: the probabilistic void morphology."""

from __future__ import annotations

import json
import math
import os
import platform
import tempfile
import time
from pathlib import Path

import click

from tuyere.cli.options import json_option
from tuyere.errors import CaseError
from tuyere.io.rundir import RunDir
from tuyere.morphology.uncertainty import DEFAULT_REPLICATES


def _parse_tip(text: str) -> tuple[float, float]:
    parts = text.replace(" ", "").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        col, row = float(parts[0]), float(parts[1])
        if not (math.isfinite(col) and math.isfinite(row)):
            raise ValueError
    except ValueError:
        raise CaseError(f"--tip {text!r}: COL,ROW in pixels expected (row 0 at the top), e.g. --tip 148,680") from None
    return col, row


#: below this many independent frames (N / tau) the table notes that the intervals fall short of 95 %
FEW_INDEPENDENT = 10

#: a kilometre per pixel: beyond it areas in mm^2 overflow, and no camera or model is that coarse
MAX_MM_PER_PX = 1e6


def _check_image_sizes(paths) -> None:
    """Refuse images above Pillow's decompression-bomb limit, naming the file, before any is decoded."""
    from PIL import Image

    for path in paths:
        try:
            with Image.open(path):
                pass
        except Image.DecompressionBombError:
            raise CaseError(f"{path}: more than {2 * Image.MAX_IMAGE_PIXELS / 1e6:.0f} Mpx, above the size "
                            "of one image that Pillow decodes; scale it down first") from None
        except (OSError, ValueError, SyntaxError):
            pass  # named by read_image with its reason


def _is_run_dir(path: Path) -> bool:
    return RunDir(path).case_file.is_file()


def _with_interval(value, interval, digits: int) -> str:
    """``283.0 [276.3, 291.9]``; '-' for no value."""
    if value is None:
        return "-"
    text = f"{value:.{digits}f}"
    if interval is not None:
        text += f" [{interval[0]:.{digits}f}, {interval[1]:.{digits}f}]"
    return text


def _interval_text(interval, digits: int) -> str:
    """``[276.3, 291.9]``; '-' for none."""
    return "-" if interval is None else f"[{interval[0]:.{digits}f}, {interval[1]:.{digits}f}]"


def _print_table(res, out_dir: Path) -> None:
    seed = f"void within {res.seed_radius_px * res.mm_per_px:.4g} mm of the tip"
    if res.void_rule == "mouth":
        seed += " or within that plus its own equivalent radius sqrt(area/pi) (mouth rule)"
    camera = ""
    if res.camera is not None:
        camera = (", camera: projection of every layer" if res.camera["kind"] == "projection"
                  else f", camera: front wall, spheres within {res.camera['slab_mm']:.4g} mm of it")
    click.echo(f"{res.n_frames} frames, {res.mm_per_px:.4g} mm/px, tip at col {res.tip[0]:.1f}, row {res.tip[1]:.1f}, "
               f"pores excluded below a radius of {res.pore_radius_px:.3g} px, {seed}{camera}")
    ci = res.bootstrap is not None
    widths = (22, 22, 22, 18) if ci else (9, 9, 10, 6)
    heads = ("depth mm", "height mm", "area mm2", "H/D")
    click.echo(f"{'level':>12s} " + " ".join(f"{h:>{w}s}" for h, w in zip(heads, widths))
               + f" {'mean IoU':>8s} {'region':>16s}")
    for key, lv in res.levels.items():
        s = lv.size
        cells = [_with_interval(v, (lv.ci95 or {}).get(k), d)
                 for v, k, d in ((s.depth_mm, "depth_mm", 1), (s.height_mm, "height_mm", 1),
                                 (s.area_mm2, "area_mm2", 0), (s.aspect, "h_over_d", 2))]
        mi = "-" if lv.mean_iou is None else f"{lv.mean_iou:.3f}"
        region = f"lifted, {lv.gap_mm:.1f} mm" if lv.region == "lifted" else lv.region
        mark = "  <- best" if res.best_level is not None and lv.level == res.best_level else ""
        click.echo(f"{lv.rule:>12s} " + " ".join(f"{c:>{w}s}" for c, w in zip(cells, widths))
                   + f" {mi:>8s} {region:>16s}{mark}")
    if ci:
        b, tau = res.bootstrap, res.autocorrelation_frames
        click.echo("[low, high]: 95 % intervals, the frames' sampling and the method's own error combined "
                   "(docs/morphology.md); each part alone:")
        click.echo(f"{'level':>12s} " + " ".join(f"{h:>22s}" for h in ("depth mm: sampling", "method",
                                                                     "height mm: sampling", "method")))
        for lv in res.levels.values():
            cells = [_interval_text((getattr(lv, attr) or {}).get(q), 1)
                     for q in ("depth_mm", "height_mm") for attr in ("ci95_sampling", "ci95_method")]
            click.echo(f"{lv.rule:>12s} " + " ".join(f"{c:>22s}" for c in cells))
        click.echo(f"sampling: circular block bootstrap of {b['replicates']} replicates in blocks "
                   f"of {b['block_frames']} frames (the void area's autocorrelation time is {tau:.2f} frames: "
                   f"{res.n_frames / tau:.1f} independent frames of {res.n_frames}); method: the threshold (its Otsu "
                   "level's bootstrap), the colour weights (BT.709 for BT.601) and the pixels (half a pixel at each "
                   "end, and the ends a particle-sized square does not reach)")
        if res.n_frames / tau < FEW_INDEPENDENT:
            click.echo(f"note: fewer than {FEW_INDEPENDENT} independent frames: such sampling intervals cover the "
                       "truth less often than 95 % (on correlated synthetic frames about 75 % at 4 independent "
                       "frames, 90 % at 17; docs/morphology.md); more frames or a longer window steady them")
    p50 = res.levels.get("50")
    if res.stability is not None and p50 is not None:
        n = res.stability["window_frames"]
        if not p50.size.pixels:
            click.echo("P > 50 %: no void in the window, so no stable start")
        elif p50.stable_from_s is None:
            click.echo("P > 50 %: no stable start (the window's own depth or height lies outside its interval)")
        else:
            click.echo(f"P > 50 %: dynamically stable from t = {p50.stable_from_s:.3g} s (every window of {n} frames "
                       "starting there or later agrees with this one: depth and height within sqrt(2) x the "
                       "intervals)")
    for warning in res.warnings:
        click.echo(f"warning: {warning}")
    d = res.to_dict()
    if res.best_level is None:
        click.echo("no void: no frame shows a white region at the tuyere tip")
    elif "level_50" in d:
        n = sum(1 for v in res.levels.values() if v.mean_iou is not None)
        click.echo(f"P > 50 %: mean IoU {d['level_50']['mean_iou']:.3f}, rank {d['level_50']['rank']} of {n}")
    click.echo(f"written to {out_dir}")


@click.command()
@click.argument("inputs", nargs=-1, required=True, type=click.Path())
@click.option("--mm-per-px", type=float, help="Pixel size in mm (images only; a run's comes from its case).")
@click.option("--tip", metavar="COL,ROW", help="Tuyere tip in pixels, row 0 at the top (images only).")
@click.option("--levels", metavar="L,L,...", help="Percent levels: P > L % for L < 100, P = 100 % for 100 "
              "[default: 0,20,40,50,60,80,100, or the case's].")
@click.option("--window", metavar="T0:T1", help="Analysis window in s (run directories; default the case's).")
@click.option("--particle-radius-mm", type=float, help="Particle radius, mm: the pore-exclusion opening radius "
              "[runs: the case's smallest radius; images: estimated from the pores].")
@click.option("--seed-radius-mm", type=float, help="How near the tuyere tip, mm, a white region must come to count "
              "as the void [runs: half the tuyere's outer size, plus one particle diameter if the tuyere is narrower than "
              "the slot; images: the pore radius + 1.5 px].")
@click.option("--void-rule", type=click.Choice(["mouth", "tip"]), default="mouth", show_default=True,
              help="mouth: a region in front of the tip also counts when its gap to the tip is at most the seed "
              "radius plus its own equivalent radius sqrt(area/pi) (a void lifted off the mouth); "
              "tip: only the seed radius.")
@click.option("--camera", type=click.Choice(["projection", "front"]), help="Runs: render every layer (projection) "
              "or only the spheres next to the front wall (front) [the case's morphology.camera].")
@click.option("--slab-mm", type=float, help="Front camera: spheres whose centres lie within this distance, mm, of "
              "the front wall (z = 0) [the case's morphology.slab, else one largest diameter].")
@click.option("--out", type=click.Path(file_okay=False), help="Output folder [RUN_DIR/morphology, or ./morphology for images].")
@click.option("--no-figures", is_flag=True, help="Skip the figures (JSON, CSV and the probability map data only).")
@click.option("--replicates", type=int, default=DEFAULT_REPLICATES, show_default=True,
              help="Replicates of the block bootstrap over the frames that gives the 95 % intervals (0: none).")
@click.option("--block", type=int, help="Frames per bootstrap block [the void area's autocorrelation time].")
@click.option("--no-stability", is_flag=True, help="Runs: do not measure the void in windows starting at the "
              "snapshots before the window (stable_from_s).")
@json_option
def morph(inputs, mm_per_px, tip, levels, window, particle_radius_mm, seed_radius_mm, void_rule, camera, slab_mm, out,
          no_figures, replicates, block, no_stability, as_json):
    """The void from many frames: tuyere morph RUN_DIR, or tuyere morph IMAGE... --mm-per-px S --tip COL,ROW.

    Each frame is binarised (ITU-R 601 gray, Otsu, white = void); the white
    probability of every pixel gives the void at each level (the white
    region at the tuyere tip, or lifted off the mouth by less than its own
    equivalent radius; pores smaller than a particle excluded); every level
    is scored against every frame's void by IoU.
    Writes the figures, morphology.json and morphology.csv to --out.
    """
    from tuyere.morphology.analysis import DEFAULT_LEVELS, IMAGE_SUFFIXES, analyse_images, image_paths, parse_levels
    from tuyere.runner import morph_run

    paths = [Path(p) for p in inputs]
    if particle_radius_mm is not None and not (particle_radius_mm > 0 and math.isfinite(particle_radius_mm)):
        raise CaseError(f"--particle-radius-mm {particle_radius_mm}: a positive radius in mm expected")
    if seed_radius_mm is not None and not (seed_radius_mm >= 0 and math.isfinite(seed_radius_mm)):
        raise CaseError(f"--seed-radius-mm {seed_radius_mm}: a distance in mm >= 0 expected")
    if slab_mm is not None and not (slab_mm > 0 and math.isfinite(slab_mm)):
        raise CaseError(f"--slab-mm {slab_mm}: a positive thickness in mm expected")
    if replicates < 0:
        raise CaseError(f"--replicates {replicates}: 0 (no intervals) or more expected, e.g. 1000")
    if block is not None and block < 1:
        raise CaseError(f"--block {block}: at least 1 frame expected")
    boot = dict(replicates=replicates, block=block)
    lv = parse_levels(levels) if levels is not None else None
    if len(paths) == 1 and _is_run_dir(paths[0]):
        run_dir = paths[0]
        if mm_per_px is not None or tip is not None:
            raise CaseError(f"{run_dir} is a run directory: its scale and tuyere tip come from its case "
                            "(--mm-per-px and --tip are for images)")
        from tuyere.case import load_case
        from tuyere.morphology.render import View

        case = load_case(RunDir(run_dir).case_file, force=True)
        if slab_mm is not None and slab_mm > 1000 * case.domain.thickness:
            raise CaseError(f"--slab-mm {slab_mm:g}: thicker than the slot ({1000 * case.domain.thickness:g} mm)")
        mm = View.from_case(case).mm_per_px
        pore = None if particle_radius_mm is None else particle_radius_mm / mm
        seed = None if seed_radius_mm is None else seed_radius_mm / mm
        res, out_dir = morph_run(run_dir, out_dir=out, figures=not no_figures, window=window, levels=lv,
                                 pore_radius_px=pore, seed_radius_px=seed, void_rule=void_rule, camera=camera,
                                 slab=None if slab_mm is None else slab_mm / 1000, stability=not no_stability,
                                 **boot)
    else:
        if window is not None:
            raise CaseError("--window T0:T1 applies to run directories; for images pass the frames of the window")
        if camera is not None or slab_mm is not None:
            raise CaseError("--camera and --slab-mm apply to run directories (images are already photographed)")
        if len(paths) == 1 and paths[0].is_dir() and not any(
                q.suffix.lower() in IMAGE_SUFFIXES for q in paths[0].iterdir()):
            raise CaseError(f"{paths[0]}: neither a run directory (no case.toml) nor a folder of images "
                            f"({', '.join(IMAGE_SUFFIXES)})")
        paths = image_paths(paths)     # missing files, empty folders: named first
        if mm_per_px is None or tip is None:
            missing = " and ".join(o for o, v in (("--mm-per-px S", mm_per_px), ("--tip COL,ROW", tip)) if v is None)
            first = Path(inputs[0])
            hint = f" ({first} is not a run directory: no case.toml)" if first.is_dir() else ""
            raise CaseError(f"images need {missing}{hint}")
        if not (0 < mm_per_px <= MAX_MM_PER_PX):
            raise CaseError(f"--mm-per-px {mm_per_px}: a positive pixel size in mm, at most {MAX_MM_PER_PX:g}, expected")
        _check_image_sizes(paths)
        pore = None if particle_radius_mm is None else particle_radius_mm / mm_per_px
        seed = None if seed_radius_mm is None else seed_radius_mm / mm_per_px
        res = analyse_images(paths, mm_per_px=mm_per_px, tip=_parse_tip(tip),
                             levels=DEFAULT_LEVELS if lv is None else lv, pore_radius_px=pore,
                             seed_radius_px=seed, void_rule=void_rule, keep_frames=not no_figures, **boot)
        out_dir = Path(out) if out else Path("morphology")
        import matplotlib

        # a '$' in a file name would start matplotlib's mathtext in the figure titles
        with matplotlib.rc_context({"text.parse_math": not any("$" in n for n in res.names)}):
            res.write(out_dir, figures=not no_figures)
    if as_json:
        click.echo(res.to_json())
    else:
        _print_table(res, out_dir)


@click.command("morph")
@click.option("--frames", "n_frames", default=51, show_default=True, help="Frames of the sequence.")
@click.option("--size", default="1280x960", show_default=True, metavar="WxH", help="Frame size, px.")
@click.option("--workers", type=int, default=None, help="Threads for decoding [the CPU count, at most 8].")
@click.option("--replicates", type=int, default=DEFAULT_REPLICATES, show_default=True,
              help="Bootstrap replicates timed after the analysis (bootstrap_s; 0: none).")
@json_option
def bench_morph(n_frames, size, workers, replicates, as_json):
    """Full morphology analysis (no figures) of synthetic PNG frames read from disk.

    Writes a breathing-void sequence as PNG to a temporary folder, then times
    decoding, binarisation, levels, IoU and fluctuation (wall_s; cpu_s is
    the process CPU time, a fairer number on a shared machine), and then,
    apart, the block bootstrap of the intervals on the same frames
    (bootstrap_s). The numba kernels are compiled or loaded from cache
    before the clock starts.
    """
    import numpy as np
    from PIL import Image

    from tuyere.morphology.analysis import analyse, analyse_images
    from tuyere.morphology.probability import min_count
    from tuyere.morphology.synthetic import breathing_void_frames
    from tuyere.morphology.uncertainty import block_length, block_weights, replicate_sizes

    try:
        w, h = (int(v) for v in size.lower().split("x"))
        if w < 64 or h < 48:
            raise ValueError
    except ValueError:
        raise CaseError(f"--size {size!r}: WxH of at least 64x48 expected, e.g. 1280x960") from None
    if n_frames < 1:
        raise CaseError(f"--frames {n_frames}: at least 1 expected")
    if replicates < 0:
        raise CaseError(f"--replicates {replicates}: 0 or more expected")
    radius = 10.0 * w / 1280
    t = time.perf_counter()
    small, st = breathing_void_frames(3, width=128, height=96, particle_radius=4, seed=1)
    analyse(small, mm_per_px=1.0, tip=st.tip, pore_radius_px=4, replicates=2)  # compile / load the numba kernels
    warmup = time.perf_counter() - t
    frames, truth = breathing_void_frames(n_frames, width=w, height=h, particle_radius=radius, seed=3)
    with tempfile.TemporaryDirectory(prefix="tuyere-bench-morph-") as tmp:
        for i, f in enumerate(frames):
            Image.fromarray(f).save(Path(tmp) / f"frame_{i:04d}.png", compress_level=1)
        del frames
        t, c = time.perf_counter(), time.process_time()
        res = analyse_images(tmp, mm_per_px=1.0, tip=truth.tip, pore_radius_px=radius, workers=workers,
                             keep_frames=replicates > 0, replicates=0)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
    boot = None
    if replicates > 0 and res.binaries is not None:
        rs, cs = res.crop
        t = time.perf_counter()
        weights = block_weights(res.n_frames, block_length(res.autocorrelation_frames, res.n_frames), replicates,
                                np.random.default_rng(0))
        replicate_sizes(res.binaries[:, rs, cs], weights, [min_count(res.n_frames, lv.level) for lv in
                                                            res.levels.values()],
                        origin=(rs.start, cs.start), tip=res.tip, pore_radius=res.pore_radius_px,
                        seed_radius=res.seed_radius_px, rule=res.void_rule,
                        workers=workers or min(8, os.cpu_count() or 1))
        boot = time.perf_counter() - t
    got = res.levels.get("50")
    want = truth.truth(50)
    info = {
        "frames": res.n_frames,
        "pixels": w * h,
        "image_size": [w, h],
        "wall_s": round(wall, 3),
        "frames_per_s": round(res.n_frames / wall, 1),
        "cpu_s": round(cpu, 3),
        "load_average_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
        "warmup_s": round(warmup, 3),
        "bootstrap_replicates": replicates,
        "bootstrap_s": None if boot is None else round(boot, 3),
        "bootstrap_crop_px": None if boot is None else int(res.binaries[0][res.crop].size),
        "workers": workers or min(8, os.cpu_count() or 1),
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
        "best_level": res.to_dict()["best_level"],
        "depth_error_pct_at_50": None if got is None else round(100 * (got.size.depth_mm / want["depth_px"] - 1), 3),
        "height_error_pct_at_50": None if got is None else round(100 * (got.size.height_mm / want["height_px"] - 1), 3),
    }
    if as_json:
        click.echo(json.dumps(info))
    else:
        click.echo(f"{info['frames']} frames of {w} x {h} px from PNG: {wall:.2f} s "
                   f"({info['frames_per_s']} frames/s, {info['workers']} threads; warm-up {warmup:.2f} s)")
        if boot is not None:
            click.echo(f"bootstrap of the intervals, {replicates} replicates of the void's crop "
                       f"({info['bootstrap_crop_px']} px): {boot:.2f} s")
