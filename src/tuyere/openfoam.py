"""OpenFOAM's ``pimpleFoam`` as the gas bench's peer (issue 26, "A peer beside every timing").

`write_case` writes the OpenFOAM v1912 case that `tuyere bench cfd` steps in its own solver: the
case's gas grid (blockMesh, the tuyere box a block left out: its four sides walls, its tip face the
inlet), the blast at the tip, standard k–ε with log-law wall functions (κ = 0.41, E = exp(κ B),
B = 5.2: tuyere's), the top a fixed-pressure outlet, z periodic (cyclic) or walls as the case has
them, and the frozen bed (ε = ``void_fraction`` in the cells whose centre lies below
``bed_height``: a topoSet ``boxToCell`` on the cell centres, the ``bed`` cellZone) as an
``explicitPorositySource`` of type DarcyForchheimer whose coefficients are Ergun's
(`ergun_darcy_forchheimer`). `run_case` runs it serial and times the steps; `peer_bench` does both
in one folder. OpenFOAM is optional: `missing_programs` says whether it can run, and nothing here
is imported by the rest of the package unless the peer is asked for.

The two codes solve different forms of the same problem: pimpleFoam single-phase on the
superficial velocity U with the bed only a momentum sink; tuyere the volume-averaged equations on
the interstitial velocity u = U/ε (docs/gas.md). Where the drag dominates (the packed bed) both
reduce to Ergun's law; ∂/∂t, advection and diffusion inside the bed differ by powers of ε, and
tuyere's k–ε is ε-weighted with a production limiter (G ≤ 10 ε_t) that pimpleFoam's kEpsilon has
not. pimpleFoam runs PISO (1 outer, 2 pressure correctors, tuyere's count), first-order upwind
and Euler (tuyere's scheme), at Courant 1 on its superficial fluxes (``maxCo 1``,
``adjustTimeStep``), where tuyere's implicit step runs at ``gas.courant`` (20 in paper-slot).
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

from tuyere.errors import CaseError, SimulationError

#: the programs the peer runs, in order
PROGRAMS = ("blockMesh", "topoSet", "pimpleFoam")
#: the name of the peer in a bench's output
PEER = "pimpleFoam (OpenFOAM v1912), serial"
#: pimpleFoam's Courant number (``maxCo``): the explicit limit of its PISO step
MAX_COURANT = 1.0
#: the solvers' tolerances (OpenFOAM's normalised residuals): GAMG for p, the non-final corrector
#: to relTol 0.01, the final to TOLERANCE; symGaussSeidel for U, k, ε to TOLERANCE
TOLERANCE = 1e-7

_HEADER = """FoamFile
{{
    version     2.0;
    format      ascii;
    class       {cls};
    object      {obj};
}}
// written by tuyere.openfoam (tuyere bench cfd's peer)
"""


def ergun_darcy_forchheimer(void_fraction: float, diameter: float) -> tuple[float, float]:
    """DarcyForchheimer's d (1/m²) and f (1/m) that give Ergun's pressure gradient.

    Ergun, per unit volume of bed, U the superficial velocity::

        -dp/dx = 150 μ (1-ε)²/(ε³ d_p²) U + 1.75 ρ (1-ε)/(ε³ d_p) |U| U

    OpenFOAM's DarcyForchheimer sink is (μ d + ρ |U| f/2) U (the model halves f: "the leading
    0.5 is from 1/2 rho"), so d = 150 (1-ε)²/(ε³ d_p²) and f = 3.5 (1-ε)/(ε³ d_p). In
    pimpleFoam (incompressible) μ is ν and ρ is 1: the same d and f give the kinematic sink.
    """
    e, dp = float(void_fraction), float(diameter)
    if not 0 < e < 1 or not dp > 0:
        raise ValueError(f"void fraction in (0, 1) and a positive diameter expected, got {e}, {dp}")
    return 150 * (1 - e) ** 2 / (e**3 * dp**2), 3.5 * (1 - e) / (e**3 * dp)


def missing_programs() -> list[str]:
    """The programs of `PROGRAMS` not on PATH (empty where the peer can run)."""
    return [p for p in PROGRAMS if shutil.which(p) is None]


def _openfoam_env() -> dict:
    """The environment the programs run in: Debian's openfoam puts its binaries on PATH; they only need
    WM_PROJECT_DIR to find their etc/ (validation/dpmfoam/run.sh does the same)."""
    env = dict(os.environ)
    env.setdefault("WM_PROJECT_DIR", "/usr/share/openfoam")
    return env


# ---------------------------------------------------------------------------- the case
def _splits(grid):
    """Block planes along x, y, z as cell indices, and the tuyere box (the hole) as interval indices.

    The blocked cells of `GasGrid.from_case` are one box x < tip, j0 <= j < j1, k0 <= k < k1; the
    planes are the box's faces, so that every block is a whole number of the grid's cells.
    """
    nx, ny, nz = grid.shape
    inlet = np.argwhere(grid.inlet)
    n_tip = int(inlet[0, 0])
    (j0, k0), (j1, k1) = inlet[:, 1:].min(axis=0), inlet[:, 1:].max(axis=0) + 1
    xs = sorted({0, n_tip, nx})
    ys = sorted({0, int(j0), int(j1), ny})
    zs = sorted({0, int(k0), int(k1), nz})
    hole = (xs.index(0) if n_tip > 0 else None, ys.index(j0), zs.index(k0))
    return xs, ys, zs, hole


def block_mesh_dict(grid, front_back: str) -> str:
    """blockMeshDict of ``grid``: uniform blocks between the tuyere box's planes, the box left out.

    Patches: ``inlet`` (the tip: the box's +x face, or the left wall's opening when the tuyere is
    flush), ``outlet`` (the top), ``walls`` (left, right, floor, the box's other faces), and
    ``front``/``back`` (cyclic when ``front_back`` is "periodic", else in ``walls``).
    """
    xs, ys, zs, hole = _splits(grid)
    h = grid.spacing
    planes = [[i * h[a] for i in s] for a, s in enumerate((xs, ys, zs))]
    nv = [len(xs), len(ys), len(zs)]

    def vid(i, j, k):
        return i + nv[0] * (j + nv[1] * k)

    verts = [(planes[0][i], planes[1][j], planes[2][k])
             for k in range(nv[2]) for j in range(nv[1]) for i in range(nv[0])]
    nb = [n - 1 for n in nv]
    is_hole = (lambda b: hole[0] is not None and tuple(b) == hole)
    blocks, patches = [], {"inlet": [], "outlet": [], "walls": [], "front": [], "back": []}
    for k in range(nb[2]):
        for j in range(nb[1]):
            for i in range(nb[0]):
                if is_hole((i, j, k)):
                    continue
                c = [vid(i, j, k), vid(i + 1, j, k), vid(i + 1, j + 1, k), vid(i, j + 1, k),
                     vid(i, j, k + 1), vid(i + 1, j, k + 1), vid(i + 1, j + 1, k + 1), vid(i, j + 1, k + 1)]
                n = (xs[i + 1] - xs[i], ys[j + 1] - ys[j], zs[k + 1] - zs[k])
                blocks.append(f"    hex ({' '.join(map(str, c))}) ({n[0]} {n[1]} {n[2]}) simpleGrading (1 1 1)")
                # faces, each ordered so that its normal points out of the block
                faces = {(0, 0): (c[0], c[4], c[7], c[3]), (0, 1): (c[1], c[2], c[6], c[5]),
                         (1, 0): (c[0], c[1], c[5], c[4]), (1, 1): (c[3], c[7], c[6], c[2]),
                         (2, 0): (c[0], c[3], c[2], c[1]), (2, 1): (c[4], c[5], c[6], c[7])}
                for (a, side), f in faces.items():
                    nbr = [i, j, k]
                    nbr[a] += 1 if side else -1
                    if 0 <= nbr[a] < nb[a]:
                        if not is_hole(nbr):
                            continue
                        name = "inlet" if a == 0 and side == 0 else "walls"
                    elif a == 0:
                        tip = hole[0] is None and side == 0 and (j, k) == hole[1:]
                        name = "inlet" if tip else "walls"
                    elif a == 1:
                        name = "outlet" if side else "walls"
                    else:
                        name = ("back" if side else "front") if front_back == "periodic" else "walls"
                    patches[name].append(f)

    def patch(name, kind, faces, extra=""):
        body = "\n".join(f"            ({' '.join(map(str, f))})" for f in faces)
        return f"    {name}\n    {{\n        type {kind};{extra}\n        faces\n        (\n{body}\n        );\n    }}"

    bnd = [patch("inlet", "patch", patches["inlet"]), patch("outlet", "patch", patches["outlet"]),
           patch("walls", "wall", patches["walls"])]
    if front_back == "periodic":
        bnd += [patch("front", "cyclic", patches["front"], "\n        neighbourPatch back;"),
                patch("back", "cyclic", patches["back"], "\n        neighbourPatch front;")]
    vtext = "\n".join(f"    ({x:.10g} {y:.10g} {z:.10g})" for x, y, z in verts)
    return (_HEADER.format(cls="dictionary", obj="blockMeshDict") + "\nconvertToMeters 1;\n\nvertices\n(\n"
            + vtext + "\n);\n\nblocks\n(\n" + "\n".join(blocks) + "\n);\n\nedges\n(\n);\n\nboundary\n(\n"
            + "\n".join(bnd) + "\n);\n\nmergePatchPairs\n(\n);\n")


def _field(obj, dims, internal, patches, cls="volScalarField"):
    body = "\n".join(f"    {name}\n    {{\n" + "".join(f"        {k} {v};\n" for k, v in bc.items()) + "    }"
                     for name, bc in patches.items())
    return (_HEADER.format(cls=cls, obj=obj) + f"\ndimensions      {dims};\n\ninternalField   {internal};\n\n"
            "boundaryField\n{\n" + body + "\n}\n")


def _fields(u_in, k_in, eps_in, periodic, turbulent):
    """The 0/ fields: gas at rest, the inlet at the blast (superficial), k and ε the inlet's everywhere
    (tuyere's `GasSolver.initial_state`), p = 0 at the outlet (kinematic; the outlet pressure is
    0 in the bench's cases)."""
    cyc = {"front": {"type": "cyclic"}, "back": {"type": "cyclic"}} if periodic else {}
    k_wall = {"type": "kqRWallFunction", "value": "$internalField"}
    eps_wall = {"type": "epsilonWallFunction", "value": "$internalField"}
    nut_wall = {"type": "nutkWallFunction", "kappa": 0.41, "E": f"{math.exp(0.41 * 5.2):.6g}", "value": "uniform 0"}
    out = {
        "U": _field("U", "[0 1 -1 0 0 0 0]", "uniform (0 0 0)", {
            "inlet": {"type": "fixedValue", "value": f"uniform ({u_in:.10g} 0 0)"},
            "outlet": {"type": "inletOutlet", "inletValue": "uniform (0 0 0)", "value": "uniform (0 0 0)"},
            "walls": {"type": "noSlip"}, **cyc}, cls="volVectorField"),
        "p": _field("p", "[0 2 -2 0 0 0 0]", "uniform 0", {
            "inlet": {"type": "zeroGradient"}, "outlet": {"type": "fixedValue", "value": "uniform 0"},
            "walls": {"type": "zeroGradient"}, **cyc}),
    }
    if turbulent:
        out["k"] = _field("k", "[0 2 -2 0 0 0 0]", f"uniform {k_in:.10g}", {
            "inlet": {"type": "fixedValue", "value": f"uniform {k_in:.10g}"},
            "outlet": {"type": "inletOutlet", "inletValue": f"uniform {k_in:.10g}", "value": "$internalField"},
            "walls": k_wall, **cyc})
        out["epsilon"] = _field("epsilon", "[0 2 -3 0 0 0 0]", f"uniform {eps_in:.10g}", {
            "inlet": {"type": "fixedValue", "value": f"uniform {eps_in:.10g}"},
            "outlet": {"type": "inletOutlet", "inletValue": f"uniform {eps_in:.10g}", "value": "$internalField"},
            "walls": eps_wall, **cyc})
        out["nut"] = _field("nut", "[0 2 -1 0 0 0 0]", "uniform 0", {
            "inlet": {"type": "calculated", "value": "uniform 0"},
            "outlet": {"type": "calculated", "value": "uniform 0"}, "walls": nut_wall, **cyc})
    return out


def _dict(obj, body):
    return _HEADER.format(cls="dictionary", obj=obj) + "\n" + body


def _control_dict(end_time, probe):
    x, y, z = probe
    return _dict("controlDict", f"""application     pimpleFoam;
startFrom       startTime;
startTime       0;
stopAt          endTime;
endTime         {end_time:.10g};
deltaT          1e-6;
writeControl    adjustableRunTime;
writeInterval   {end_time:.10g};
purgeWrite      0;
writeFormat     ascii;
writePrecision  8;
writeCompression off;
timeFormat      general;
timePrecision   8;
runTimeModifiable false;
adjustTimeStep  yes;
maxCo           {MAX_COURANT:g};
maxDeltaT       1;

functions
{{
    inletPressure
    {{
        type            surfaceFieldValue;
        libs            ("libfieldFunctionObjects.so");
        writeControl    timeStep;
        writeInterval   1;
        log             false;
        writeFields     false;
        regionType      patch;
        name            inlet;
        operation       areaAverage;
        fields          (p);
    }}
    floorPressure
    {{
        type            probes;
        libs            ("libsampling.so");
        writeControl    timeStep;
        writeInterval   1;
        probeLocations  (({x:.10g} {y:.10g} {z:.10g}));
        fields          (p);
    }}
}}
""")


_SCHEMES = """ddtSchemes      { default Euler; }
gradSchemes     { default Gauss linear; }
divSchemes
{
    default         none;
    div(phi,U)      bounded Gauss upwind;
    div(phi,k)      bounded Gauss upwind;
    div(phi,epsilon) bounded Gauss upwind;
    div((nuEff*dev2(T(grad(U))))) Gauss linear;
}
laplacianSchemes { default Gauss linear corrected; }
interpolationSchemes { default linear; }
snGradSchemes   { default corrected; }
"""


def _solution():
    t = f"{TOLERANCE:g}"
    return f"""solvers
{{
    p       {{ solver GAMG; smoother GaussSeidel; tolerance {t}; relTol 0.01; }}
    pFinal  {{ $p; relTol 0; }}
    "(U|k|epsilon)"      {{ solver smoothSolver; smoother symGaussSeidel; tolerance {t}; relTol 0.1; }}
    "(U|k|epsilon)Final" {{ $U; relTol 0; }}
}}

PIMPLE
{{
    nOuterCorrectors 1;
    nCorrectors     2;
    nNonOrthogonalCorrectors 0;
}}
"""


def write_case(directory, case, *, bed_height: float, void_fraction: float = 0.4, end_time: float) -> dict:
    """Write the pimpleFoam case of ``tuyere bench cfd`` for ``case`` into ``directory`` (created).

    Returns what it wrote: ``cells`` (the grid's unblocked cells: blockMesh's count), ``bed_cells``,
    ``darcy_d_per_m2`` and ``forchheimer_f_per_m`` (`ergun_darcy_forchheimer`), ``inlet_velocity_m_s``,
    ``floor_probe_m`` (the far-side floor cell's centre, where both codes read the bed's pressure).

    Raises `CaseError` for what the peer cannot reproduce: a blast that is not one steady plateau from
    t = 0 (ramps, schedules), an outlet pressure other than 0, a tuyere not on the left wall, a round
    tuyere (its blocks are the square box's).
    """
    from tuyere.gas import GasGrid, GasSolver

    if case.tuyere.shape != "square":
        raise CaseError(f"tuyere.shape: the OpenFOAM peer meshes the square tuyere's box only, not "
                        f"{case.tuyere.shape!r}; tuyere.shape = \"square\" expected")

    if case.blast.schedule or case.blast.ramp_time > 0:
        raise CaseError("blast: the OpenFOAM peer runs a steady blast from t = 0; blast.schedule empty and "
                        "blast.ramp_time = 0 expected")
    if case.gas.outlet_pressure != 0:
        raise CaseError(f"gas.outlet_pressure: {case.gas.outlet_pressure:g} Pa; the OpenFOAM peer expects 0")
    grid = GasGrid.from_case(case)
    solver = GasSolver(grid, case)
    if grid.inlet_axis != 0 or not grid.inlet.any():
        raise CaseError("tuyere: the OpenFOAM peer expects the tuyere on the left wall, blowing along x")
    d, f = ergun_darcy_forchheimer(void_fraction, case.particles.diameter)
    k_in, eps_in = solver.inlet_turbulence(0.0)
    periodic = grid.periodic(2)
    xc, yc, zc = grid.centres()
    probe = (float(xc[-1]), float(yc[0]), float(zc[len(zc) // 2]))
    root = Path(directory)
    for sub in ("0", "constant", "system"):
        (root / sub).mkdir(parents=True, exist_ok=True)
    files = {
        "system/blockMeshDict": block_mesh_dict(grid, "periodic" if periodic else "walls"),
        "system/controlDict": _control_dict(end_time, probe),
        "system/fvSchemes": _dict("fvSchemes", _SCHEMES),
        "system/fvSolution": _dict("fvSolution", _solution()),
        "system/topoSetDict": _dict("topoSetDict", f"""actions
(
    {{ name bedCells; type cellSet; action new; source boxToCell;
      sourceInfo {{ box (-1 -1 -1) ({grid.lengths[0] + 1:.10g} {bed_height:.10g} {grid.lengths[2] + 1:.10g}); }} }}
    {{ name bed; type cellZoneSet; action new; source setToCellZone; sourceInfo {{ set bedCells; }} }}
);
"""),
        "constant/transportProperties": _dict("transportProperties",
                                              f"transportModel  Newtonian;\nnu              {solver.nu:.10g};\n"),
        "constant/turbulenceProperties": _dict("turbulenceProperties", (
            "simulationType  RAS;\nRAS\n{\n    RASModel        kEpsilon;\n    turbulence      on;\n"
            "    printCoeffs     off;\n}\n") if solver.turbulent else "simulationType  laminar;\n"),
        "constant/fvOptions": _dict("fvOptions", f"""bed
{{
    type            explicitPorositySource;
    explicitPorositySourceCoeffs
    {{
        selectionMode   cellZone;
        cellZone        bed;
        type            DarcyForchheimer;
        // Ergun at void fraction {void_fraction:g}, diameter {case.particles.diameter:g} m
        d               ({d:.10g} {d:.10g} {d:.10g});
        f               ({f:.10g} {f:.10g} {f:.10g});
        coordinateSystem
        {{
            origin  (0 0 0);
            e1      (1 0 0);
            e2      (0 1 0);
        }}
    }}
}}
"""),
    }
    for name, text in _fields(solver.blast, k_in, eps_in, periodic, solver.turbulent).items():
        files[f"0/{name}"] = text
    for name, text in files.items():
        (root / name).write_text(text)
    bed = (yc < bed_height)[None, :, None] & ~grid.blocked
    return {"cells": int((~grid.blocked).sum()), "bed_cells": int(bed.sum()), "darcy_d_per_m2": d,
            "forchheimer_f_per_m": f, "inlet_velocity_m_s": solver.blast, "floor_probe_m": list(probe)}


# ---------------------------------------------------------------------------- the run
_TIME = re.compile(r"^Time = ([0-9.eE+-]+)\s*$")


def _run(program, directory, env):
    """Run ``program`` in ``directory``, its output to log.<program>; `SimulationError` on failure."""
    log = Path(directory) / f"log.{program}"
    with open(log, "w") as out:
        rc = subprocess.run([program], cwd=directory, stdout=out, stderr=subprocess.STDOUT, env=env).returncode
    if rc != 0:
        tail = [ln for ln in log.read_text(errors="replace").splitlines() if ln.strip()][-3:]
        raise SimulationError(f"{program} failed (exit {rc}) in {directory}: {' / '.join(tail)}")


def _last_value(path: Path) -> float:
    """The last row's last column of a function object's .dat file."""
    rows = [ln.split() for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    return float(rows[-1][-1].strip("()"))


def run_case(directory, *, start: float, rho: float) -> dict:
    """Mesh ``directory`` (blockMesh, topoSet) and run pimpleFoam serial to its endTime.

    The steps are timed by the wall clock as pimpleFoam reports them (each "Time = t" line stamped
    when it arrives; OpenFOAM flushes its log at every step): the rate is the wall time between the
    first step that ends at or after ``start`` (s) and the last, over the simulated time between them,
    so that neither the start-up nor the first steps count (tuyere's bench skips its first 20).
    Returns ``wall_s``, ``simulated_s``, ``wall_s_per_simulated_s``, ``steps``, ``dt_s`` (mean),
    ``pressure_drop_pa`` (the inlet patch's mean pressure at the end, ``rho`` times pimpleFoam's
    kinematic p) and ``floor_pressure_pa`` (the probe's).
    """
    env = _openfoam_env()
    directory = Path(directory)
    for program in PROGRAMS[:2]:
        _run(program, directory, env)
    stamps = []
    log = directory / "log.pimpleFoam"
    with open(log, "w") as out:
        proc = subprocess.Popen(["pimpleFoam"], cwd=directory, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                env=env, text=True, bufsize=1)
        for line in proc.stdout:
            now = time.perf_counter()
            out.write(line)
            m = _TIME.match(line)
            if m:
                stamps.append((float(m.group(1)), now))
        rc = proc.wait()
        end = time.perf_counter()
    if rc != 0 or not stamps:
        tail = [ln for ln in log.read_text(errors="replace").splitlines() if ln.strip()][-3:]
        raise SimulationError(f"pimpleFoam failed (exit {rc}) in {directory}: {' / '.join(tail)}")
    # a "Time = t" line opens the step that ends at t; the next line's stamp (or the exit) closes it
    ends = [(t, stamps[i + 1][1] if i + 1 < len(stamps) else end) for i, (t, _) in enumerate(stamps)]
    first = next((i for i, (t, _) in enumerate(ends) if t >= start), None)
    if first is None or first == len(ends) - 1:
        raise SimulationError(f"pimpleFoam in {directory}: fewer than two steps after t = {start:g} s to time")
    (t0, w0), (t1, w1) = ends[first], ends[-1]
    pp = directory / "postProcessing"
    return {
        "wall_s": w1 - w0, "simulated_s": t1 - t0, "wall_s_per_simulated_s": (w1 - w0) / (t1 - t0),
        "steps": len(ends) - 1 - first, "dt_s": (t1 - t0) / (len(ends) - 1 - first),
        "pressure_drop_pa": rho * _last_value(pp / "inletPressure" / "0" / "surfaceFieldValue.dat"),
        "floor_pressure_pa": rho * _last_value(pp / "floorPressure" / "0" / "p"),
    }


def peer_bench(case, *, bed_height: float, start: float, end: float, directory=None, void_fraction: float = 0.4) -> dict:
    """Write and run the peer case from 0 to ``end`` (s), timing from ``start`` (`run_case`).

    ``directory``: where the case goes (kept); default a temporary folder, removed after.
    Returns `run_case`'s figures and `write_case`'s ``cells``, ``darcy_d_per_m2``, ``forchheimer_f_per_m``.
    Raises `CaseError` when OpenFOAM's programs are not on PATH (naming them).
    """
    import tempfile

    missing = missing_programs()
    if missing:
        raise CaseError(f"OpenFOAM: {', '.join(missing)} not found on PATH (Debian: apt-get install openfoam)")
    if directory is None:
        with tempfile.TemporaryDirectory(prefix="tuyere-peer-") as tmp:
            return peer_bench(case, bed_height=bed_height, start=start, end=end, directory=tmp,
                              void_fraction=void_fraction)
    info = write_case(directory, case, bed_height=bed_height, void_fraction=void_fraction, end_time=end)
    return {**run_case(directory, start=start, rho=case.gas.density), "cells": info["cells"],
            "darcy_d_per_m2": info["darcy_d_per_m2"], "forchheimer_f_per_m": info["forchheimer_f_per_m"]}


def peer_fields(case, *, bed_height: float, start: float, end: float, rate: float, directory=None) -> dict:
    """The peer's figures for a bench's JSON: `peer_bench` over tuyere's window [``start``, ``end``] (s),
    and ``speed_ratio``, the peer's wall s per simulated s over tuyere's ``rate`` (tuyere's speed
    over pimpleFoam's: above 1, tuyere steps the same simulated time in less wall time)."""
    r = peer_bench(case, bed_height=bed_height, start=start, end=end, directory=directory)
    return {
        "peer": PEER, "peer_wall_s_per_simulated_s": r["wall_s_per_simulated_s"], "peer_wall_s": r["wall_s"],
        "peer_simulated_s": r["simulated_s"], "peer_steps": r["steps"], "peer_dt_s": r["dt_s"],
        "peer_courant": MAX_COURANT, "peer_pressure_drop_pa": r["pressure_drop_pa"],
        "peer_floor_pressure_pa": r["floor_pressure_pa"], "speed_ratio": r["wall_s_per_simulated_s"] / rate,
    }
