"""Froude similarity, by hand."""

import math

import pytest

from tuyere.case import load_case
from tuyere.similarity import froude_numbers, similar_velocity, similarity_report


def test_paper_slot_froude_by_hand():
    fr = froude_numbers(load_case("paper-slot"))
    # 0.716 / (1000 - 0.716) * 232^2 / (9.81 * 0.04)
    assert fr["Fr_s"] == pytest.approx(0.716 / 999.284 * 232**2 / (9.81 * 0.04), rel=1e-12)
    assert fr["Fr_g"] == pytest.approx(0.716 / (600 - 0.716) * 232**2 / (9.81 * 0.04), rel=1e-12)


def test_similar_velocity_reproduces_froude_number():
    a, b = load_case("paper-slot"), load_case("cold-model")
    u = similar_velocity(a, b)
    b2 = load_case("cold-model", [f"blast.velocity={u!r}"])
    assert froude_numbers(b2)["Fr_s"] == pytest.approx(froude_numbers(a)["Fr_s"], rel=1e-12)
    rep = similarity_report(a, b)
    assert rep["b_similar_flow_rate_m3_h"] == pytest.approx(u * 0.00886**2 * 3600)


def test_minimum_fluidisation_balances_ergun_and_has_both_limits():
    from tuyere.similarity import G, minimum_fluidisation_velocity

    def ergun(u, d, rho_g, mu, e):
        return 150 * (1 - e) ** 2 * mu * u / (e**3 * d**2) + 1.75 * (1 - e) * rho_g * u**2 / (e**3 * d)

    d, rho_p, rho_g, mu, e = 0.04, 1000.0, 0.716, 1.88e-5, 0.4
    u = minimum_fluidisation_velocity(d, rho_p, rho_g, mu, e)
    assert ergun(u, d, rho_g, mu, e) == pytest.approx((1 - e) * (rho_p - rho_g) * G, rel=1e-12)
    # viscous limit (Re_mf << 1): U_mf = d^2 (rho_p - rho_g) g e^3 / (150 mu (1 - e))
    d = 5e-5
    assert minimum_fluidisation_velocity(d, rho_p, rho_g, mu, e) == pytest.approx(
        d**2 * (rho_p - rho_g) * G * e**3 / (150 * mu * (1 - e)), rel=2e-3)
    # inertial limit (Re_mf >> 1000): U_mf = sqrt(d (rho_p - rho_g) g e^3 / (1.75 rho_g))
    d = 2.0
    assert minimum_fluidisation_velocity(d, rho_p, rho_g, mu, e) == pytest.approx(
        (d * (rho_p - rho_g) * G * e**3 / (1.75 * rho_g)) ** 0.5, rel=2e-3)


def test_paper_slot_blast_over_the_slot_by_hand():
    from tuyere.similarity import fluidisation

    f = fluidisation(load_case("paper-slot"), solid_fraction=0.6)
    assert f["superficial_velocity_m_s"] == pytest.approx(232 * 0.0886**2 / (2.6 * 0.1772), rel=1e-12)
    assert f["U_over_U_mf"] == pytest.approx(f["superficial_velocity_m_s"] / f["minimum_fluidisation_velocity_m_s"])
    # the looser bed is further from fluidising: U/U_mf ~ e^-3/2 at fixed flow (inertial regime)
    loose = fluidisation(load_case("paper-slot"), solid_fraction=0.54)
    assert loose["U_over_U_mf"] < f["U_over_U_mf"]
    assert f["U_over_U_mf"] / loose["U_over_U_mf"] == pytest.approx((0.46 / 0.40) ** 1.5, rel=0.03)


def test_wen_yu_solves_its_published_quadratic_and_has_both_limits():
    """Wen & Yu (1966) published Ar = 1650 Re_mf + 24.5 Re_mf^2; the root form's 33.7 and 0.0408 are its
    constants rounded (1650 / 49 = 33.67, 1 / 24.5 = 0.04082), so the root solves it to 2e-3."""
    from tuyere.similarity import G, wen_yu_minimum_fluidisation_velocity

    rho_p, rho_g, mu = 1190.0, 1.23, 1.78e-5
    for d in (1e-4, 3.5e-3, 0.04):
        u = wen_yu_minimum_fluidisation_velocity(d, rho_p, rho_g, mu)
        re, ar = rho_g * u * d / mu, d**3 * rho_g * (rho_p - rho_g) * G / mu**2
        assert 1650 * re + 24.5 * re**2 == pytest.approx(ar, rel=2e-3)
    # small particles: Re_mf = 0.0408 Ar / 67.4 (Kunii & Levenspiel's Ar / 1650); large: sqrt(0.0408 Ar)
    d = 2e-5
    assert wen_yu_minimum_fluidisation_velocity(d, rho_p, rho_g, mu) == pytest.approx(
        0.0408 / 67.4 * d**2 * (rho_p - rho_g) * G / mu, rel=1e-4)
    d = 2.0
    ar = d**3 * rho_g * (rho_p - rho_g) * G / mu**2
    assert wen_yu_minimum_fluidisation_velocity(d, rho_p, rho_g, mu) == pytest.approx(
        (0.0408 * ar) ** 0.5 * mu / (rho_g * d), rel=1e-3)


def test_eisfeld_schnitzlein_unbounded_limit_wall_trends_and_fluidisation():
    from tuyere.similarity import (G, eisfeld_schnitzlein_gradient, eisfeld_schnitzlein_minimum_fluidisation_velocity,
                                   hydraulic_diameter)

    d, rho_g, mu, e = 3.5e-3, 1.23, 1.78e-5, 0.44
    # no wall: A_w = 1, B_w = k2^2 = 0.87^2
    for u in (0.01, 1.0):
        assert eisfeld_schnitzlein_gradient(u, d, rho_g, mu, e, math.inf) == pytest.approx(
            154 * (1 - e) ** 2 * mu * u / (e**3 * d**2) + (1 - e) * rho_g * u**2 / (0.87**2 * e**3 * d), rel=1e-12)
    # a near wall raises the viscous loss (A_w^2 > 1: the wall's own surface); in a tube of two beads the
    # inertial loss falls (B_w > A_w k2^2: the loose wall layer), the opposing trends the literature reports
    narrow = hydraulic_diameter(0.26, 0.0177)
    assert narrow == pytest.approx(4 * 0.26 * 0.0177 / (2 * (0.26 + 0.0177)), rel=1e-12)
    slow, fast = 1e-3, 500.0
    assert eisfeld_schnitzlein_gradient(slow, d, rho_g, mu, e, narrow) > eisfeld_schnitzlein_gradient(slow, d, rho_g, mu, e, math.inf)
    assert eisfeld_schnitzlein_gradient(fast, d, rho_g, mu, e, 2 * d) < eisfeld_schnitzlein_gradient(fast, d, rho_g, mu, e, math.inf)
    u = eisfeld_schnitzlein_minimum_fluidisation_velocity(d, 1190.0, rho_g, mu, e, narrow)
    assert eisfeld_schnitzlein_gradient(u, d, rho_g, mu, e, narrow) == pytest.approx((1 - e) * (1190.0 - rho_g) * G, rel=1e-12)
