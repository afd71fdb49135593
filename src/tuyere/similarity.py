"""Froude similarity between two cases (the paper's Section 2.2).

    Fr_s = rho_g / (rho_p - rho_g) * u^2 / (g d_p)    (particle density rho_p)
    Fr_g = rho_g / (rho_s - rho_g) * u^2 / (g d_p)    (bed bulk density rho_s = phi rho_p)

with u the blast velocity at the tuyere tip and phi the bed's solid fraction.
Two beds are similar when their Froude numbers agree; the velocity that makes
case B similar to case A is u_B = sqrt(Fr_s,A g d_B (rho_p,B - rho_g,B) / rho_g,B),
and its flow rate Q_B = u_B * A_B through the tip (side², or π D²/4 round).

How close the bed is to fluidising (`fluidisation`): the blast spread over
the slot's cross-section, U = Q / (length * thickness), against Ergun's
minimum fluidisation velocity U_mf, the root of

    150 (1-e)^2 mu U / (e^3 d^2) + 1.75 (1-e) rho_g U^2 / (e^3 d) = (1-e)(rho_p - rho_g) g

with e = 1 - phi the bed's void fraction. Near U/U_mf = 1 the gas alone
carries the bed above the tuyere; the ratio goes as about e^-3/2 at fixed
flow, so the packing matters as much as the blast. Beside it: Wen & Yu's
U_mf, which needs no void fraction, and Eisfeld & Schnitzlein's wall-corrected
Ergun for a bed in a narrow tube or slot (its pressure gradient and U_mf).
"""

from __future__ import annotations

import math

from tuyere.constants import STANDARD_GRAVITY as G


def froude_numbers(case, *, solid_fraction: float = 0.6) -> dict:
    """Fr_s, Fr_g and the inputs of ``case`` (SI)."""
    rho_g, rho_p = case.gas.density, case.particles.density
    rho_s = solid_fraction * rho_p
    u, d = case.blast.velocity, case.particles.diameter
    q = u * case.tuyere.area
    return {
        "case": case.name,
        "blast_velocity_m_s": u,
        "flow_rate_m3_h": q * 3600,
        "particle_diameter_m": d,
        "Fr_s": rho_g / (rho_p - rho_g) * u**2 / (G * d),
        "Fr_g": rho_g / (rho_s - rho_g) * u**2 / (G * d),
    }


def minimum_fluidisation_velocity(d, rho_p, rho_g, mu, void_fraction) -> float:
    """U_mf (m/s): the superficial velocity at which Ergun's pressure gradient
    equals the bed's buoyant weight per volume, (1-e)(rho_p - rho_g) g."""
    e = void_fraction
    a = 150 * (1 - e) ** 2 * mu / (e**3 * d**2)
    b = 1.75 * (1 - e) * rho_g / (e**3 * d)
    w = (1 - e) * (rho_p - rho_g) * G
    return 2 * w / (a + math.sqrt(a * a + 4 * b * w))  # the positive root of b U^2 + a U - w, without cancellation


def wen_yu_minimum_fluidisation_velocity(d, rho_p, rho_g, mu) -> float:
    """U_mf (m/s) of Wen & Yu, AIChE Chem. Eng. Prog. Symp. Ser. 62 (1966) 100:
    Re_mf = sqrt(33.7^2 + 0.0408 Ar) - 33.7, Re_mf = rho_g U_mf d / mu,
    Ar = d^3 rho_g (rho_p - rho_g) g / mu^2 (Kunii & Levenspiel, Fluidization
    Engineering, 2nd ed., 1991, eq. 3.25). It needs no void fraction: the
    constants stand for the e_mf of the beds it was fitted to."""
    ar = d**3 * rho_g * (rho_p - rho_g) * G / mu**2
    re = 0.0408 * ar / (math.sqrt(33.7**2 + 0.0408 * ar) + 33.7)  # sqrt(a^2 + x) - a, without cancellation
    return re * mu / (rho_g * d)


def hydraulic_diameter(width, thickness) -> float:
    """D_h = 4 A / P of a rectangular channel, m."""
    return 2 * width * thickness / (width + thickness)


#: Eisfeld & Schnitzlein's constants for spheres (K1, k1, k2)
EISFELD_SCHNITZLEIN_SPHERES = (154.0, 1.15, 0.87)


def eisfeld_schnitzlein_gradient(u, d, rho_g, mu, void_fraction, tube_diameter) -> float:
    """A packed bed's pressure gradient with the wall's effect, Pa/m (Eisfeld & Schnitzlein, Chem. Eng.
    Sci. 56 (2001) 4321, their fit of Reichelt's form to ~2300 points, spheres):

        dp/L = K1 A_w^2 mu U (1-e)^2 / (e^3 d^2) + (A_w / B_w) rho_g U^2 (1-e) / (e^3 d)
        A_w = 1 + 2 / (3 (D/d)(1-e)),   B_w = (k1 (d/D)^2 + k2)^2

    with K1, k1, k2 = `EISFELD_SCHNITZLEIN_SPHERES`, U the superficial velocity (m/s) and D the tube's
    diameter (m; a channel's hydraulic diameter, `hydraulic_diameter`, the usual substitute; inf:
    the unbounded bed, A_w = 1, B_w = k2^2)."""
    big_k1, k1, k2 = EISFELD_SCHNITZLEIN_SPHERES
    e = void_fraction
    ratio = d / tube_diameter
    a_w = 1 + 2 * ratio / (3 * (1 - e))
    b_w = (k1 * ratio**2 + k2) ** 2
    return (big_k1 * a_w**2 * (1 - e) ** 2 * mu * u / (e**3 * d**2)
            + a_w / b_w * (1 - e) * rho_g * u**2 / (e**3 * d))


def eisfeld_schnitzlein_minimum_fluidisation_velocity(d, rho_p, rho_g, mu, void_fraction, tube_diameter) -> float:
    """U_mf (m/s) at which `eisfeld_schnitzlein_gradient` equals the bed's buoyant weight per volume,
    (1-e)(rho_p - rho_g) g."""
    viscous = eisfeld_schnitzlein_gradient(1.0, d, 0.0, mu, void_fraction, tube_diameter)  # Pa s/m^2
    inertial = eisfeld_schnitzlein_gradient(1.0, d, rho_g, 0.0, void_fraction, tube_diameter)  # Pa s^2/m^3
    w = (1 - void_fraction) * (rho_p - rho_g) * G
    return 2 * w / (viscous + math.sqrt(viscous**2 + 4 * inertial * w))


def fluidisation(case, *, solid_fraction: float = 0.6) -> dict:
    """Superficial blast velocity over the slot's cross-section, U_mf and their ratio (SI)."""
    q = case.blast.velocity * case.tuyere.area
    u = q / (case.domain.length * case.domain.thickness)
    u_mf = minimum_fluidisation_velocity(case.particles.diameter, case.particles.density, case.gas.density,
                                         case.gas.viscosity, 1 - solid_fraction)
    return {"solid_fraction": solid_fraction, "superficial_velocity_m_s": u,
            "minimum_fluidisation_velocity_m_s": u_mf, "U_over_U_mf": u / u_mf}


def similar_velocity(reference, target) -> float:
    """Blast velocity (m/s) that gives ``target`` the Fr_s of ``reference``."""
    fr = froude_numbers(reference)["Fr_s"]
    rho_g, rho_p, d = target.gas.density, target.particles.density, target.particles.diameter
    return math.sqrt(fr * G * d * (rho_p - rho_g) / rho_g)


def similarity_report(case_a, case_b, *, solid_fraction: float = 0.6) -> dict:
    u_b = similar_velocity(case_a, case_b)
    return {
        "a": froude_numbers(case_a, solid_fraction=solid_fraction) | fluidisation(case_a, solid_fraction=solid_fraction),
        "b": froude_numbers(case_b, solid_fraction=solid_fraction) | fluidisation(case_b, solid_fraction=solid_fraction),
        "b_similar_velocity_m_s": u_b,
        "b_similar_flow_rate_m3_h": u_b * case_b.tuyere.area * 3600,
    }
