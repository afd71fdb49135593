"""The bed's history over a blast: ``RUN/history.png`` and its data, ``RUN/history.json``.

Whether the run reached the stable stage that the morphology window assumes, at a glance:

- the bed pressure drop against time (summary.json's ``bed_pressure_drop_pa``, [t, Δp] pairs, one per
  frame), with the bed's weight per area (`bed_weight_per_area`), the pressure drop that would carry it;
- the void's area and depth in each frame (each frame's own void, by the morphology's rule:
  ``morphology/morphology.json``'s ``frame_void``, the frames before the window included where its
  stability ran), where the run has its morphology;
- the particles' translational kinetic energy (`kinetic_energy`) of each stored snapshot;
- the morphology window, and ``void_stable_from_s`` where the summary has it (the earliest start from
  which every window of the same length gives the same void, `tuyere.morphology.uncertainty.stable_from`).

With the case's ``[flow]`` (`tuyere.particles.flow`), history.json also holds the bed's particle count and
the kg fed and discharged so far at each frame (``flow_time_s``, ``particles``, ``fed_kg``, ``discharged_kg``).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from tuyere.constants import STANDARD_GRAVITY
from tuyere.io.rundir import RunDir, atomic_path, read_json, write_json_atomic


def bed_weight_per_area(density: float, solid_fraction: float | None, height: float | None) -> float | None:
    """The bed's weight per unit floor area, Pa: ρ_p φ g H (ρ_p kg/m³, φ the bulk solid fraction, H the bed
    height, m); None without φ or H."""
    if not solid_fraction or not height:
        return None
    return float(density * solid_fraction * STANDARD_GRAVITY * height)


def kinetic_energy(snapshot: dict, density: float) -> float:
    """Translational kinetic energy of a particle snapshot, J: Σ ½ m |v|², m = ρ_p (4/3) π r³ of each sphere,
    or ρ_p V of each clump (its ``bodies``: the sub-spheres overlap). Rotation is not stored in a snapshot."""
    if "bodies" in snapshot:
        mass, v = density * snapshot["bodies"]["volume"], snapshot["bodies"]["velocity"]
    else:
        mass, v = density * (4.0 / 3.0) * np.pi * snapshot["radius"] ** 3, snapshot["velocity"]
    return float(0.5 * np.sum(mass * np.einsum("ij,ij->i", v, v)))


def run_history(run_dir, case=None) -> dict:
    """The history of a run folder as the JSON object of ``history.json`` (SI units in the keys)."""
    from tuyere.io.snapshots import list_snapshots, read_particle_snapshot

    run = RunDir(run_dir)
    case = case if case is not None else run.case()
    s = run.summary()
    drops = s.get("bed_pressure_drop_pa") or []
    times, energies = [], []
    for p in list_snapshots(run_dir):
        snap = read_particle_snapshot(p)
        times.append(snap["time"])
        energies.append(kinetic_energy(snap, case.particles.density))
    morph = run.morphology_dir / "morphology.json"
    frames = (read_json(morph).get("frame_void") if morph.is_file() else None) or {}
    return {"time_s": [float(t) for t, _ in drops], "bed_pressure_drop_pa": [float(dp) for _, dp in drops],
            "bed_weight_per_area_pa": bed_weight_per_area(case.particles.density, s.get("solid_fraction_bulk"),
                                                          s.get("bed_height_m")),
            "kinetic_energy_time_s": times, "kinetic_energy_j": energies,
            "void_time_s": frames.get("times_s") or [], "void_area_mm2": frames.get("area_mm2", []),
            "void_depth_mm": frames.get("depth_mm", []), "void_height_mm": frames.get("height_mm", []),
            "morphology_window_s": [float(v) for v in case.morphology.window],
            # with [flow]: the bed's count and the kg fed and discharged so far at each frame
            **({"flow_time_s": [row[0] for row in s["flow"]["frames"]],
                "particles": [row[1] for row in s["flow"]["frames"]],
                "fed_kg": [row[2] for row in s["flow"]["frames"]],
                "discharged_kg": [row[3] for row in s["flow"]["frames"]]} if "flow" in s else {}),
            "stable_from_s": s.get("void_stable_from_s")}


def history_figure(path, h: dict, title: str = "") -> Path:
    """``run_history``'s data as three panels against time, PNG at ``path`` (atomically)."""
    fig, (top, middle, bottom) = plt.subplots(3, 1, figsize=(6.4, 7.0), dpi=150, sharex=True)
    top.plot(h["time_s"], h["bed_pressure_drop_pa"], ".-", color="tab:blue", label="bed pressure drop")
    if h["bed_weight_per_area_pa"] is not None:
        top.axhline(h["bed_weight_per_area_pa"], color="0.3", ls="--",
                    label=f"bed weight per area ({h['bed_weight_per_area_pa']:.0f} Pa)")
    top.set_ylabel("Δp (Pa)")
    if h["void_time_s"]:
        middle.plot(h["void_time_s"], h["void_area_mm2"], ".-", color="tab:purple")
        right = middle.twinx()
        right.plot(h["void_time_s"], h["void_depth_mm"], ".-", color="tab:green")
        right.set_ylabel("void depth (mm)", color="tab:green")
    else:
        middle.text(0.5, 0.5, "no morphology: the void per frame is not known", ha="center", va="center",
                    transform=middle.transAxes, fontsize=8, color="0.4")
    middle.set_ylabel("void area (mm²)", color="tab:purple")
    bottom.plot(h["kinetic_energy_time_s"], h["kinetic_energy_j"], ".-", color="tab:orange")
    bottom.set_ylabel("kinetic energy (J)")
    bottom.set_xlabel("t (s)")
    for ax in (top, middle, bottom):
        ax.axvspan(*h["morphology_window_s"], color="0.9", zorder=0,
                   label="morphology window" if ax is top else None)
        if h["stable_from_s"] is not None:
            ax.axvline(h["stable_from_s"], color="tab:green", ls=":",
                       label=f"stable from {h['stable_from_s']:g} s" if ax is top else None)
    top.legend(fontsize=7, loc="best")
    top.set_title(title, fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return Path(path)


def write_history(run_dir, case=None) -> list[Path]:
    """``history.json`` and ``history.png`` of a run folder; returns their paths."""
    run = RunDir(run_dir)
    case = case if case is not None else run.case()
    h = run_history(run_dir, case)
    write_json_atomic(run.history_data, h)
    return [run.history_data, history_figure(run.history, h, f"{case.name}: the bed's history")]
