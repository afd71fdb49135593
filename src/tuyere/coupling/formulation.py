"""How the gas pressure enters the coupled equations (Zhou et al., J. Fluid Mech. 661 (2010) 482).

With K_i the drag coefficient of particle i (`tuyere.coupling.drag`), e the
gas volume fraction and p the pressure:

- "A" (their model A): the gas has -e grad p, the particles the drag
  K_i (u - v_i) and the pressure-gradient force -V_i grad p;
- "B" (their model B): the gas has -grad p, the particles the drag
  K_i / e (u - v_i), which carries the pressure gradient, and the buoyancy
  -V_i rho_g g only;
- "paper": the gas has -grad p (the paper's eq. 5 as printed) with the model-A
  drag (eq. 8), the pressure-gradient force as ``coupling.pressure_gradient_force``.

In a steady uniform bed A and B give Ergun's gradient and the particles exactly
the momentum the gas loses; "paper" gives e times Ergun's gradient
(tests/test_coupling_bed.py). `FORMULATIONS` registers them by the names
``coupling.formulation`` takes.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Formulation:
    """Where one formulation puts the pressure."""

    #: the gas momentum's pressure term is -e grad p (else -grad p)
    gas_pressure_weighted: bool
    #: the particles' drag coefficient is K_i / e (else K_i)
    drag_over_void_fraction: bool
    #: the particles feel the buoyancy -V_i rho_g g in place of the pressure-gradient force
    buoyancy: bool


#: registry of formulations (name -> `Formulation`); `coupling.formulation` takes its names
FORMULATIONS = {
    "A": Formulation(gas_pressure_weighted=True, drag_over_void_fraction=False, buoyancy=False),
    "B": Formulation(gas_pressure_weighted=False, drag_over_void_fraction=True, buoyancy=True),
    "paper": Formulation(gas_pressure_weighted=False, drag_over_void_fraction=False, buoyancy=False),
}
