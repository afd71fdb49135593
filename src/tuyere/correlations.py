"""Published empirical raceway correlations, evaluated for a case.

Only relations whose formula could be read in a source are here; each carries
its citation, formula, units and validity, says where we read it, and says
which of its inputs come from which case key (`case_inputs`). A relation that
needs an input the case cannot give (and whose definition we could not
confirm) is evaluated only when that input is passed explicitly; `evaluate`
then reports it as not evaluable, with the reason, instead of guessing.

Registered:

- ``rajneesh_increasing`` and ``rajneesh_decreasing``: the two 2D-slot
  penetration correlations (increasing and decreasing blast) that S. Rajneesh,
  S. Sarkar, G. S. Gupta, ISIJ International 44 (2004) 1298-1307 announce in
  their abstract. The formulas were read in the blast-furnace solver of
  FerdinSagai/BF_Development (``BF_Solver_Version_13/Z.0.2.Functions.h``,
  ``increase_corr`` / ``decrease_corr``), not in the paper, whose body we could
  not read; the code does not name the paper, so the attribution is ours (the
  abstract's "two raceway correlations, one each for increasing and decreasing
  gas velocity", "take care of frictional properties" matches the code's pair
  of correlations with a wall-friction term).
- ``nomura``: D_R/D_T = 0.315 RF^0.587, not evaluated for a case (RF's
  definition not found).

Considered but *not* included (see docs/validation.md for the queries tried):

- formulas not found in any source we could read: Hatano et al. (Tetsu-to-
  Hagane 1976), Nakamura et al. (1977), Flint & Burgess (Metall. Trans. B 23,
  1992), Wagstaff & Holman, Elliott et al., McNallan & King, Gupta & Rudolph,
  Sastry et al. (2003), Apte et al., Mondal et al. (2005), Umekage, Gardner;
  the definition of Nomura's RF;
- found but left out: an uncited plant formula for depth, height and width
  (depth = 0.88 m + 0.0029 KE - 0.0176 M/n, KE the blast kinetic energy per
  tuyere in kJ/s, M the coal rate in kg/t, n the tuyere count) in
  yhcccc/Tuyeres-Status ``Calc_Status/CalcStatus.cs`` -- no publication is
  named and its 0.88 m intercept makes it meaningless for cold models; and
  Nozawa et al.'s D_M/D_T = 0.0963 Rf^0.546 (Tetsu-to-Hagane 81 (1995)
  882-887, abstract), which is the gas-core length inside the raceway, not the
  raceway size.

The reference paper's own refs. [10, 11] are S. Rajneesh, G. S. Gupta,
Powder Technol. 134 (2003) 72-85 and G. S. Gupta et al., Metall. Mater.
Trans. B 36 (2005) 755-764.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from tuyere.constants import STANDARD_GRAVITY


# ---------------------------------------------------------------- the laws


def nomura_depth(tuyere_diameter: float, raceway_factor: float) -> float:
    """Raceway depth from Nomura's penetration-factor relation, m.

    .. math:: D_R / D_T = 0.315 \\, RF^{0.587}

    Parameters
    ----------
    tuyere_diameter : float
        D_T, tuyere (tip) diameter, m.
    raceway_factor : float
        RF, Nomura's dimensionless raceway factor (> 0).

    Returns
    -------
    float
        D_R, raceway depth, m (same length unit as ``tuyere_diameter``).

    Notes
    -----
    Source: S. Nomura (1986), as quoted with the volume relation
    V_R = 0.53 D_R H_R W_R in the introduction of "the fractal method of
    calculating raceway size" (Ironmaking & Steelmaking, DOI
    10.1179/1743281211Y.0000000018). The primary paper and the definition
    of RF (a blast-momentum / bed-weight group) were not available to us, so
    RF is an explicit input and is never derived from a case here. Validity:
    blast-furnace and cold-model raceways of the primary data set (range not
    confirmed). Depth is measured from the tuyere tip.

    Examples
    --------
    >>> round(nomura_depth(0.1, 10.0), 6)
    0.121706
    """
    if tuyere_diameter <= 0 or raceway_factor <= 0:
        raise ValueError("tuyere_diameter and raceway_factor must be positive")
    return tuyere_diameter * 0.315 * raceway_factor ** 0.587


#: g used by the slot correlations (the implementing code's ``gravity``), m/s^2
GRAVITY = STANDARD_GRAVITY

#: where the two slot correlations were read
RAJNEESH_SOURCE = ("FerdinSagai/BF_Development, BF_Solver_Version_13/Z.0.2.Functions.h "
                   "(commit e193b1d9d518eff5ea39f1d0f0a1593c9d28b820)")
RAJNEESH_CITATION = ("S. Rajneesh, S. Sarkar, G. S. Gupta, \"Prediction of raceway size in blast furnace from two "
                     "dimensional experimental correlations\", ISIJ International 44 (2004) 1298-1307")


def _positive(**values):
    for name, value in values.items():
        if not value > 0:
            raise ValueError(f"{name} must be positive, got {value!r}")


def _slot_bed(tuyere_opening, blast_velocity, gas_density, particle_density, particle_diameter, shape_factor,
              bed_voidage, bed_height, bed_width):
    """Check the slot correlations' inputs; returns the implementing code's bed properties
    rho_eff = eps rho_g + (1 - eps) rho_s and d_eff = phi d_p."""
    if not 0.0 <= bed_voidage < 1.0:
        raise ValueError(f"bed_voidage must lie in [0, 1), got {bed_voidage!r}")
    _positive(tuyere_opening=tuyere_opening, blast_velocity=blast_velocity, gas_density=gas_density,
              particle_density=particle_density, particle_diameter=particle_diameter, shape_factor=shape_factor,
              bed_height=bed_height, bed_width=bed_width)
    rho_eff = bed_voidage * gas_density + (1.0 - bed_voidage) * particle_density
    return rho_eff, shape_factor * particle_diameter


def rajneesh_increasing_group(tuyere_opening: float, blast_velocity: float, gas_density: float,
                              particle_density: float, particle_diameter: float, shape_factor: float,
                              bed_voidage: float, bed_height: float, bed_width: float,
                              wall_friction: float) -> float:
    """The increasing-velocity correlation's group rho_g u^2 D_T^2 / (rho_eff g d_eff H W), dimensionless.

    Takes the arguments of `rajneesh_increasing_depth` (``wall_friction`` is not used).
    """
    rho_eff, d_eff = _slot_bed(tuyere_opening, blast_velocity, gas_density, particle_density, particle_diameter,
                               shape_factor, bed_voidage, bed_height, bed_width)
    return (gas_density * blast_velocity ** 2 * tuyere_opening ** 2
            / (rho_eff * GRAVITY * d_eff * bed_height * bed_width))


def rajneesh_decreasing_group(tuyere_opening: float, blast_velocity: float, gas_density: float,
                              particle_density: float, particle_diameter: float, shape_factor: float,
                              bed_voidage: float, bed_height: float, bed_width: float,
                              wall_friction: float) -> float:
    """The decreasing-velocity correlation's group rho_g u^2 D_T / (rho_eff g d_eff W), dimensionless.

    Takes the arguments of `rajneesh_decreasing_depth` (``bed_height`` and ``wall_friction`` are not used).
    """
    rho_eff, d_eff = _slot_bed(tuyere_opening, blast_velocity, gas_density, particle_density, particle_diameter,
                               shape_factor, bed_voidage, bed_height, bed_width)
    return gas_density * blast_velocity ** 2 * tuyere_opening / (rho_eff * GRAVITY * d_eff * bed_width)


def rajneesh_increasing_depth(tuyere_opening: float, blast_velocity: float, gas_density: float,
                              particle_density: float, particle_diameter: float, shape_factor: float,
                              bed_voidage: float, bed_height: float, bed_width: float,
                              wall_friction: float) -> float:
    """Raceway depth in a 2D slot while the blast is *increased*, m.

    .. math::

        \\frac{D_r}{D_T} = 164 \\left(\\frac{\\rho_g u^2 D_T^2}{\\rho_{eff}\\, g\\, d_{eff}\\, H\\, W}\\right)^{0.8}
                          \\mu_w^{-0.25},
        \\qquad \\rho_{eff} = \\varepsilon \\rho_g + (1 - \\varepsilon) \\rho_s,
        \\qquad d_{eff} = \\phi\\, d_p

    Parameters
    ----------
    tuyere_opening : float
        D_T, the tuyere opening (its height in the plane of the slot), m.
    blast_velocity : float
        u, gas velocity at the tuyere, m/s.
    gas_density : float
        rho_g, kg/m^3.
    particle_density : float
        rho_s, kg/m^3.
    particle_diameter : float
        d_p, m.
    shape_factor : float
        phi, particle shape factor (1 for spheres).
    bed_voidage : float
        epsilon, packed-bed voidage, in [0, 1).
    bed_height : float
        H, bed height above the tuyere axis, m.
    bed_width : float
        W, bed width (the slot's horizontal extent), m.
    wall_friction : float
        mu_w, particle-wall friction coefficient (tan of the wall friction angle).

    Returns
    -------
    float
        D_r, raceway depth from the tuyere tip, m (g = 9.81 m/s^2).

    Notes
    -----
    Citation (our attribution): S. Rajneesh, S. Sarkar, G. S. Gupta, "Prediction
    of raceway size in blast furnace from two dimensional experimental
    correlations", ISIJ International 44 (2004) 1298-1307 -- the correlation for
    increasing gas velocity. Read in: FerdinSagai/BF_Development,
    ``BF_Solver_Version_13/Z.0.2.Functions.h`` (commit e193b1d9), function
    ``increase_corr``: ``k=164``, ``C1=pow(rho_g*sqr(v_b*D_T)/(rho_eff*gravity*
    d_eff*H*W),0.8)``, ``C2=pow(mu_w,-0.25)``, ``D_r=D_T*k*C1*C2``, with
    ``rho_eff=eps_g*rho_g+(1-eps_g)*rho_s``, ``d_eff=dp*phi_s`` and the wall
    friction ``mu_w=tan(10.76 deg)=0.190`` hard-coded there; that code places a
    circular raceway of diameter D_r against the tuyere tip, so D_r is the depth
    from the tip. The paper's own text (and so its exact notation and its
    stated range) could not be read; the code does not cite it.

    Dimensionless and 2D-specific: it comes from slot (two-dimensional) cold
    models. Validity: the paper's range was not read. The one operating point
    we can quote is the implementing code's own case (a 0.38 m wide slot, bed
    0.55 m above a 5 mm opening, 5 mm spheres of 2500 kg/m^3, air 1.178 kg/m^3
    at 34.7 m/s, voidage 0.4), where the group is 2.31e-3; see
    `RAJNEESH_REFERENCE`.

    Examples
    --------
    >>> round(rajneesh_increasing_depth(0.1, 10.0, 1.0, 1999.0, 0.01, 1.0, 0.5, 1.0, 1.0, 1 / 16), 5)
    0.83664
    """
    _positive(wall_friction=wall_friction)
    group = rajneesh_increasing_group(tuyere_opening, blast_velocity, gas_density, particle_density,
                                      particle_diameter, shape_factor, bed_voidage, bed_height, bed_width,
                                      wall_friction)
    return tuyere_opening * 164.0 * group ** 0.8 * wall_friction ** -0.25


def rajneesh_decreasing_depth(tuyere_opening: float, blast_velocity: float, gas_density: float,
                              particle_density: float, particle_diameter: float, shape_factor: float,
                              bed_voidage: float, bed_height: float, bed_width: float,
                              wall_friction: float) -> float:
    """Raceway depth in a 2D slot while the blast is *decreased* (after a higher one), m.

    .. math::

        \\frac{D_r}{D_T} = 4.2 \\left(\\frac{\\rho_g u^2 D_T}{\\rho_{eff}\\, g\\, d_{eff}\\, W}\\right)^{0.6}
                          \\left(\\frac{D_T}{H}\\right)^{-0.12} \\mu_w^{-0.24}

    with rho_eff and d_eff as in `rajneesh_increasing_depth`.

    Parameters
    ----------
    tuyere_opening : float
        D_T, the tuyere opening (its height in the plane of the slot), m.
    blast_velocity : float
        u, gas velocity at the tuyere, m/s.
    gas_density : float
        rho_g, kg/m^3.
    particle_density : float
        rho_s, kg/m^3.
    particle_diameter : float
        d_p, m.
    shape_factor : float
        phi, particle shape factor (1 for spheres).
    bed_voidage : float
        epsilon, packed-bed voidage, in [0, 1).
    bed_height : float
        H, bed height above the tuyere axis, m.
    bed_width : float
        W, bed width (the slot's horizontal extent), m.
    wall_friction : float
        mu_w, particle-wall friction coefficient.

    Returns
    -------
    float
        D_r, raceway depth from the tuyere tip, m (g = 9.81 m/s^2).

    Notes
    -----
    Citation (our attribution): Rajneesh, Sarkar & Gupta, ISIJ International 44
    (2004) 1298-1307 -- the correlation for decreasing gas velocity (the
    hysteresis branch: the raceway left after the blast has been higher).
    Read in: FerdinSagai/BF_Development, ``BF_Solver_Version_13/Z.0.2.Functions.h``
    (commit e193b1d9), function ``decrease_corr``: ``k=4.2; //3.3612;``,
    ``C1=k*pow(rho_g*sqr(v_b)*D_T/(rho_eff*gravity*d_eff*W),0.6)``,
    ``C2=pow(D_T/H,-0.12)``, ``C3=pow(mu_w,-0.24)``, ``D_r=D_T*C1*C2*C3``. The
    code keeps a second coefficient, 3.3612, commented out; we use the active
    4.2. The paper's text could not be read.

    Dimensionless and 2D-specific. Our sweep starts every velocity from a bed at
    rest, i.e. the *increasing* branch; this one is listed for the hysteresis
    band it bounds. Validity: as `rajneesh_increasing_depth`; the implementing
    code's own case gives the group 0.254.

    Examples
    --------
    >>> round(rajneesh_decreasing_depth(0.1, 10.0, 1.0, 1999.0, 0.01, 1.0, 0.5, 1.0, 1.0, 1 / 16), 5)
    0.27368
    """
    _positive(wall_friction=wall_friction)
    group = rajneesh_decreasing_group(tuyere_opening, blast_velocity, gas_density, particle_density,
                                      particle_diameter, shape_factor, bed_voidage, bed_height, bed_width,
                                      wall_friction)
    return (tuyere_opening * 4.2 * group ** 0.6 * (tuyere_opening / bed_height) ** -0.12
            * wall_friction ** -0.24)


#: the implementing code's own case (FerdinSagai/BF_Development, BF_Solver_Version_13: A.2.Input_file_read.h,
#: 0.4.Input_Geometry.tmp, A.3.0.Domain_Setup.h, D.0.Solid_Phase_Solver.h): the one operating point of the slot
#: correlations we can quote, used to say how far a case lies from it
RAJNEESH_REFERENCE = dict(
    tuyere_opening=0.005,                                  # Tuyere_opening
    blast_velocity=500.0 / (1000 * 0.005 * 0.048 * 60),    # vin = gas_flowrate/(1000*D_T*Lz*60) = 34.72 m/s
    gas_density=1.178, particle_density=2500.0, particle_diameter=5e-3, shape_factor=1.0,
    bed_voidage=0.40,                                      # Domain_Voidage
    bed_height=0.70 - 0.15,                                # Ly - h
    bed_width=0.38,                                        # Lx
    wall_friction=math.tan(math.radians(10.76)),           # phi_w = 10.76 deg
)


# ---------------------------------------------------------------- the registry


@dataclass(frozen=True)
class Correlation:
    """A published correlation: what it predicts, from what, by whom, where it holds."""

    key: str
    quantity: str  # "depth" or "height"
    function: Callable
    citation: str
    formula: str
    units: str
    validity: str
    #: the function's arguments -> the `case_inputs` key it takes (None: no case key, must be given)
    inputs: dict = field(default_factory=dict)
    notes: str = ""
    #: where the formula was read (URL or repository/path)
    source: str = ""
    #: the correlation's dimensionless group, a function of the same arguments (None: none)
    group: Callable | None = None
    group_formula: str = ""
    #: the group at the one operating point of the source we can quote (None: none known)
    group_reference: float | None = None


#: the slot correlations' arguments -> case keys
_SLOT_INPUTS = {
    "tuyere_opening": "tuyere_opening_m",
    "blast_velocity": "blast_velocity_m_s",
    "gas_density": "gas_density_kg_m3",
    "particle_density": "particle_density_kg_m3",
    "particle_diameter": "particle_diameter_m",
    "shape_factor": "shape_factor",
    "bed_voidage": "bed_voidage",
    "bed_height": "bed_height_above_tuyere_m",
    "bed_width": "bed_width_m",
    "wall_friction": "wall_friction_coefficient",
}

_SLOT_UNITS = ("dimensionless; D_r, D_T, d_eff, H, W in m, u in m/s, densities in kg/m3, g = 9.81 m/s2; "
               "rho_eff = eps rho_g + (1 - eps) rho_s, d_eff = phi d_p")


def _slot_citation(branch: str) -> str:
    return (f"{RAJNEESH_CITATION}, correlation for {branch} gas velocity (attribution ours: the formula "
            f"was read in code that does not cite the paper; the paper's text was not read)")


_SLOT_VALIDITY = ("2D (slot) cold models; the paper's range was not read. Only quotable operating point: the "
                  "implementing code's own 0.38 m slot (5 mm opening, 34.7 m/s air, 5 mm spheres of 2500 kg/m3, "
                  "bed 0.55 m above the tuyere, voidage 0.4, mu_w = tan 10.76 deg = 0.19)")

CORRELATIONS: dict[str, Correlation] = {
    "rajneesh_increasing": Correlation(
        key="rajneesh_increasing",
        quantity="depth",
        function=rajneesh_increasing_depth,
        citation=_slot_citation("increasing"),
        formula="D_r/D_T = 164 * (rho_g u^2 D_T^2 / (rho_eff g d_eff H W))**0.8 * mu_w**-0.25",
        units=_SLOT_UNITS,
        validity=_SLOT_VALIDITY,
        inputs=dict(_SLOT_INPUTS),
        notes=("2D-specific; the branch our sweep follows (every velocity blown into a bed at rest). "
               "mu_w from contact.friction_wall (the code's own 0.19 would give 1.31x the depth)"),
        source=RAJNEESH_SOURCE + ", function increase_corr",
        group=rajneesh_increasing_group,
        group_formula="rho_g u^2 D_T^2 / (rho_eff g d_eff H W)",
        group_reference=rajneesh_increasing_group(**RAJNEESH_REFERENCE),
    ),
    "rajneesh_decreasing": Correlation(
        key="rajneesh_decreasing",
        quantity="depth",
        function=rajneesh_decreasing_depth,
        citation=_slot_citation("decreasing"),
        formula="D_r/D_T = 4.2 * (rho_g u^2 D_T / (rho_eff g d_eff W))**0.6 * (D_T/H)**-0.12 * mu_w**-0.24",
        units=_SLOT_UNITS,
        validity=_SLOT_VALIDITY,
        inputs=dict(_SLOT_INPUTS),
        notes=("2D-specific; the hysteresis branch (blast lowered from a higher one), not the branch our sweep "
               "follows; the code keeps an alternative coefficient 3.3612 commented out (4.2 used)"),
        source=RAJNEESH_SOURCE + ", function decrease_corr",
        group=rajneesh_decreasing_group,
        group_formula="rho_g u^2 D_T / (rho_eff g d_eff W)",
        group_reference=rajneesh_decreasing_group(**RAJNEESH_REFERENCE),
    ),
    "nomura": Correlation(
        key="nomura",
        quantity="depth",
        function=nomura_depth,
        citation=("S. Nomura (1986), penetration-factor relation D_R/D_T = 0.315 RF^0.587, as quoted in "
                  "Ironmaking & Steelmaking, DOI 10.1179/1743281211Y.0000000018 (introduction); "
                  "primary paper not read"),
        formula="D_R / D_T = 0.315 * RF**0.587",
        units="D_R, D_T in m; RF dimensionless",
        validity="blast-furnace and cold-model raceways of Nomura's data set (range not confirmed)",
        inputs={"tuyere_diameter": "tuyere_diameter_m", "raceway_factor": None},
        notes="RF's definition could not be confirmed: pass raceway_factor explicitly",
        source="introduction of the article at DOI 10.1179/1743281211Y.0000000018 (stored web copy)",
    ),
}


# ---------------------------------------------------------------- case mapping

#: how each correlation input is read from a case (documented; tested)
CASE_MAPPING = {
    "blast_velocity_m_s": "blast.velocity (velocity at the tuyere tip)",
    "tuyere_diameter_m": ("tuyere.side (the square tip's hydraulic diameter 4A/P = side), or tuyere.diameter "
                          "(round)"),
    "tuyere_opening_m": ("tuyere.side, or tuyere.diameter (round): the tip's height in the plane of the 2D slot, the "
                         "slot correlations' D_T"),
    "tuyere_area_m2": "tuyere.side ** 2, or pi tuyere.diameter ** 2 / 4 (round)",
    "particle_diameter_m": "particles.diameter (mean)",
    "particle_density_kg_m3": "particles.density",
    "shape_factor": "1.0 by default (every preset uses spheres; no case key); pass shape_factor to change it",
    "bed_voidage": "1 - solid_fraction (default 0.4: the slot correlations' code uses 0.40 for a loose bed of spheres)",
    "bulk_density_kg_m3": "solid_fraction * particles.density (solid_fraction default 0.6)",
    "gas_density_kg_m3": "gas.density",
    "gas_viscosity_pa_s": "gas.viscosity",
    "slot_thickness_m": "domain.thickness (the 2D slot's width through z)",
    "bed_width_m": "domain.length (the slot's horizontal extent: the slot correlations' W)",
    "bed_height_m": "the bed height passed in, else tuyere.case.bed_volume_estimate(case, solid_fraction)",
    "bed_height_above_tuyere_m": ("bed_height_m - tuyere.axis_height (the slot correlations' H: their code passes "
                                  "the domain height less the tuyere height, Ly - h)"),
    "tuyere_axis_height_m": "tuyere.axis_height",
    "wall_friction_coefficient": ("contact.friction_wall (the DEM particle-wall friction, 0.56 in the presets; the "
                                  "slot correlations' code uses tan 10.76 deg = 0.19 for its walls)"),
}


def case_inputs(case, *, solid_fraction: float = 0.6, bed_height: float | None = None,
                shape_factor: float = 1.0) -> dict:
    """The correlation inputs of ``case`` (SI), as `CASE_MAPPING` documents."""
    from tuyere.case import bed_volume_estimate

    p, t, g = case.particles, case.tuyere, case.gas
    height = bed_height if bed_height is not None else bed_volume_estimate(case, solid_fraction)
    return {
        "blast_velocity_m_s": case.blast.velocity,
        "tuyere_diameter_m": t.hydraulic_diameter,
        "tuyere_opening_m": t.hydraulic_diameter,
        "tuyere_area_m2": t.area,
        "particle_diameter_m": p.diameter,
        "particle_density_kg_m3": p.density,
        "shape_factor": float(shape_factor),
        "bed_voidage": 1.0 - solid_fraction,
        "bulk_density_kg_m3": solid_fraction * p.density,
        "gas_density_kg_m3": g.density,
        "gas_viscosity_pa_s": g.viscosity,
        "slot_thickness_m": case.domain.thickness,
        "bed_width_m": case.domain.length,
        "bed_height_m": height,
        "bed_height_above_tuyere_m": height - t.axis_height,
        "tuyere_axis_height_m": t.axis_height,
        "wall_friction_coefficient": case.contact.friction_wall,
    }


def evaluate(case, velocities=None, *, extra: dict | None = None, solid_fraction: float = 0.6,
             bed_height: float | None = None, shape_factor: float = 1.0) -> list[dict]:
    """Every registered correlation for ``case`` at each velocity (default the case's own).

    ``extra`` gives inputs that no case key provides (e.g. ``{"raceway_factor": 12.0}``).
    Returns one dict a correlation: key, quantity, citation, formula, units,
    validity, source, inputs (what was used), ``values_mm`` ({velocity: mm} or
    None), ``reason`` when not evaluable, and, where the correlation has a
    dimensionless group, ``group`` ({velocity: value}) and ``group_ratio``
    ({velocity: value / the group at the source's own operating point}).
    """
    velocities = [case.blast.velocity] if velocities is None else [float(v) for v in velocities]
    extra = dict(extra or {})
    out = []
    for corr in CORRELATIONS.values():
        row = {"key": corr.key, "quantity": corr.quantity, "citation": corr.citation, "formula": corr.formula,
               "units": corr.units, "validity": corr.validity, "notes": corr.notes, "source": corr.source,
               "values_mm": None, "reason": None, "inputs": {}, "group": None, "group_ratio": None,
               "group_formula": corr.group_formula, "group_reference": corr.group_reference}
        missing = [arg for arg, src in corr.inputs.items() if src is None and arg not in extra]
        if missing:
            row["reason"] = f"needs {', '.join(missing)}, which no case key gives ({corr.notes})"
            out.append(row)
            continue
        values, groups = {}, {}
        try:
            for v in velocities:
                ins = case_inputs(case.for_velocity(v), solid_fraction=solid_fraction, bed_height=bed_height,
                                  shape_factor=shape_factor)
                kwargs = {arg: (extra[arg] if src is None else ins[src]) for arg, src in corr.inputs.items()}
                row["inputs"] = {arg: (f"given: {extra[arg]!r}" if src is None else src)
                                 for arg, src in corr.inputs.items()}
                value = corr.function(**kwargs)
                values[v] = 1000.0 * value if math.isfinite(value) else None
                if corr.group is not None:
                    groups[v] = corr.group(**kwargs)
        except ValueError as err:  # inputs outside the correlation's domain, e.g. a bed below the tuyere
            row["reason"] = str(err)
            out.append(row)
            continue
        row["values_mm"] = values
        if corr.group is not None:
            row["group"] = groups
            if corr.group_reference:
                row["group_ratio"] = {v: gv / corr.group_reference for v, gv in groups.items()}
        out.append(row)
    return out
