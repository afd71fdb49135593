"""The gas solver: volume-averaged incompressible flow with standard k–ε.

Equations (per unit gas density ρ, e the gas volume fraction, u the
interstitial velocity, ν_eff = ν + ν_t)::

    ∂e/∂t + ∇·(e u) = 0
    ∂(e u)/∂t + ∇·(e u u) = -(e/ρ) ∇P + ∇·(e ν_eff ∇u) + [K (u_p - u) + S_e]/ρ

with P = p - ρ g·x the modified pressure: -e∇p + eρg = -e∇P exactly, so
gravity adds nothing to the gas flow and is kept out of the solved pressure
(the hydrostatic head ρ g y is 42 Pa over 6 m of the paper's gas). The sink
is the caller's (the drag on the gas): K (kg/m³/s) goes on the momentum
diagonal, u_p (m/s) and S_e (N/m³) to the right-hand side, as OpenFOAM's
Sp/Su split. This is the "model A" form (-e∇p) of the paper's eq. 5 whose
steady uniform limit with K = β_Ergun gives Ergun's pressure drop. With
``coupling.formulation`` "B" or "paper" the pressure term is -(1/ρ)∇P instead
(model B of Zhou et al., J. Fluid Mech. 661 (2010); the paper's eq. 5 as
printed); there -∇p + eρg = -∇P - (1-e)ρg, and the (1-e)ρg left over is the
reaction of the particles' buoyancy, which model B gives them and the paper's
form drops (≤ 0.2 % of a packed bed's pressure gradient).

Turbulence: standard k–ε (Launder–Spalding) in the phase-weighted form::

    ∂(e k)/∂t + ∇·(e u k) = ∇·(e (ν + ν_t/σ_k) ∇k) + e (G - ε_t)
    ∂(e ε_t)/∂t + ∇·(e u ε_t) = ∇·(e (ν + ν_t/σ_ε) ∇ε_t) + e (ε_t/k)(C1 G - C2 ε_t)

with G = ν_t 2 S:S and ν_t = Cμ k²/ε_t: every term weighted by e as the
momentum equation is, so that it reduces to the single-phase model where e = 1
and conserves e k like e u; no particle-induced source terms (their models
disagree in sign and size, and the paper's FLUENT runs use none). Wall
functions (log law with κ = 0.41, B = 5.2) set ε_t and G in the wall cells and
the wall shear of the momentum.

Scheme: MAC staggered finite volumes; each step backward Euler with implicit
first-order upwind advection (fluxes of the last step, Picard), implicit
diffusion and implicit sink, then PISO with two pressure correctors whose
pressure equation carries the full momentum diagonal (drag included), so that
the stiff drag of a packed bed is as implicit in the correction as in the
predictor; then the k and ε_t equations, implicit. The continuity of e u holds
to the pressure solver's tolerance at every step. The PISO correction uses
the consistent (SIMPLEC-like) diagonal d = a_P - Σ a_nb, so that terms the
neighbours balance (e.g. diffusion along a z-invariant direction) do not
enter the splitting: a z-invariant 3D run equals the 2D run to round-off.
Linear systems: compiled Jacobi-preconditioned BiCGSTAB (`tuyere.gas.linear`,
SciPy's GMRES as the fallback) for the momentum and the turbulence (k and ε_t
converge cell by cell: docs/gas.md), and for the pressure a compiled CG
preconditioned by one V-cycle of a Ruge–Stüben AMG hierarchy that PyAMG builds
(`tuyere.gas.multigrid`; reused across steps and rebuilt when the iterations
double). Matrices are assembled once; each step refills their coefficient
arrays in place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyamg
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import LinearOperator, gmres

from tuyere.errors import CaseError, SimulationError
from tuyere.gas import _kernels as K
from tuyere.gas import linear
from tuyere.gas.multigrid import AMGConjugateGradient
from tuyere.gas.operators import divergence, face_average_axis
from tuyere.gas.state import GasState
from tuyere.models import FORMULATIONS
from tuyere.schedule import inlet_velocity

C_MU, C1, C2, SIGMA_K, SIGMA_EPS = 0.09, 1.44, 1.92, 1.0, 1.3
K_MIN, EPS_MIN = 1e-10, 1e-10
#: production limiter G <= 10 ε_t (Menter 1994; Fluent's "production limiter" for k–ε): idle in
#: equilibrium shear flow (G/ε_t ~ 1), it stops the stagnation-point runaway of the jet hitting the bed
PRODUCTION_LIMIT = 10.0

_SOLVED, _FIXED, _OUTFLOW = K.SOLVED, K.FIXED, K.OUTFLOW


def _frame(a, arr):
    return np.ascontiguousarray(np.moveaxis(arr, a, 0))


def _structure(shape, periodic):
    """CSR pattern of the seven-point stencil and each slot's position in the data array."""
    n = int(np.prod(shape))
    cols = np.empty((n, 7), np.int64)
    K.stencil_columns(np.array(shape, np.int64), np.array(periodic), cols)
    valid = cols >= 0
    rows = np.broadcast_to(np.arange(n)[:, None], cols.shape)
    key = rows[valid] * n + cols[valid]
    uniq, inv = np.unique(key, return_inverse=True)
    indptr = np.searchsorted(uniq // n, np.arange(n + 1)).astype(np.int32)
    indices = (uniq % n).astype(np.int32)
    pos = np.full((n, 7), -1, np.int64)
    pos[valid] = inv
    mat = sp.csr_matrix((np.zeros(len(uniq)), indices, indptr), shape=(n, n))
    return mat, pos


@dataclass(frozen=True)
class StepReport:
    """What one step did: iterations of each solve and the continuity residual."""

    dt: float
    momentum_iterations: tuple
    pressure_iterations: tuple
    continuity_residual: float  # max |V ∂e/∂t + Σ A e_f u_f| over the cells / (Σ inlet or total |flux|)


def pore_limited_eddy_viscosity(nu_t, k, void_fraction, diameter):
    """ν_t capped by the pores' length scale: min(ν_t, C_μ^¼ √k ℓ_p), m²/s.

    In k–ε, ν_t = C_μ k²/ε_t = C_μ^¼ √k ℓ with the turbulence length
    ℓ = C_μ^¾ k^{3/2}/ε_t. Inside a packed bed the eddies cannot outgrow the
    pores, so ℓ is capped at the pores' hydraulic diameter
    ℓ_p = (2/3) ε/(1 − ε) d (Kozeny–Carman; Carman, Trans. IChemE 15 (1937)
    150), a cap that vanishes in free gas (ε → 1). This is the "ν_t limited by
    the pore scale" practice for volume-averaged turbulence in packed beds (cf.
    Nakayama & Kuwahara, J. Fluids Eng. 121 (1999) 427, whose macroscopic k–ε
    has pore-scale k and ε in the bed).

    >>> round(float(pore_limited_eddy_viscosity(0.38, 36.0, 0.4, 0.04)), 4)
    0.0584
    >>> float(pore_limited_eddy_viscosity(0.38, 36.0, 1.0, 0.04))
    0.38
    """
    e = np.asarray(void_fraction, dtype=float)
    with np.errstate(divide="ignore"):
        pore = np.where(e < 1.0, (2.0 / 3.0) * e / (1.0 - e) * diameter, np.inf)
    return np.minimum(nu_t, C_MU**0.25 * np.sqrt(k) * pore)


class GasSolver:
    """Steps a `GasState` on a `GasGrid` with the parameters of a case.

    Parameters
    ----------
    grid : GasGrid
    case : tuyere.case.Case
        Reads ``gas`` (density, viscosity, turbulence, outlet_pressure,
        step), ``blast`` (velocity or schedule, ramp_time, ramp_s, turbulence_intensity),
        ``tuyere.side`` (inlet turbulence length 0.07 side) and
        ``coupling.void_fraction_min`` (the floor on e) and
        ``coupling.void_fraction_rate`` (keep ∂e/∂t in continuity).
    on_diverge : callable(GasState), optional
        Called with the last good state before a diverging step raises
        `SimulationError` (e.g. to write it to disk).

    Raises `CaseError` naming the key when the inlet reaches no outlet, the
    inlet is blocked, or ``gas.step`` exceeds what the scheme can take.
    """

    N_CORRECTORS = 2
    #: relative residual of the momentum and turbulence solves, and of the pressure solve
    MOMENTUM_RTOL = 1e-6
    PRESSURE_RTOL = 1e-8
    #: of the pressure solves before the last corrector (OpenFOAM's relTol of the non-final
    #: correctors): the last corrector's solve alone sets continuity
    PRESSURE_RTOL_NONFINAL = 1e-6
    #: k and ε_t span many decades (inlet vs quiescent freeboard), so their solves converge cell by
    #: cell: each cell's Jacobi correction |r_i|/a_ii at most this fraction of the cell's own value
    #: (`tuyere.gas.linear`; a test in norm leaves the small values wrong, even negative). Why 1e-6
    #: is enough: docs/gas.md
    TURBULENCE_RTOL = 1e-6
    #: the test in norm of the GMRES fallback for k and ε_t (SciPy's GMRES has no cell-by-cell one)
    TURBULENCE_FALLBACK_RTOL = 1e-11

    def __init__(self, grid, case, *, on_diverge=None):
        g = case.gas
        self.grid = grid
        self.rho = g.density
        self.nu = g.viscosity / g.density
        self.turbulent = g.turbulence == "k-epsilon"
        #: the pore-scale cap on the eddy viscosity (``gas.eddy_viscosity_limit = "pore"``):
        #: the mean particle diameter, m; None without it
        self.pore_diameter = case.particles.diameter if g.eddy_viscosity_limit == "pore" else None
        self.p_out = g.outlet_pressure
        self.plateaus = case.plateaus()
        #: the top velocity of the blast, m/s (the step limit and the divergence check)
        self.blast = max(p.velocity for p in self.plateaus)
        self.intensity = case.blast.turbulence_intensity
        self.ramp, self.ramp_s = case.blast.ramp_time, case.blast.ramp_s
        self.inlet_length = 0.07 * case.tuyere.hydraulic_diameter
        self.eps_min = case.coupling.void_fraction_min
        self.void_rate = case.coupling.void_fraction_rate
        #: the pressure term -w ∂P/∂x_a: w = e_f in model A (the default), 1 in model B and the
        #: paper's eq. 5 as printed (`coupling.formulation`)
        self.pressure_weighted = FORMULATIONS[case.coupling.formulation].gas_pressure_weighted
        self.case_step = g.step
        #: Courant number (interstitial velocity, Σ_a |u_a| dt/h_a per cell) of the
        #: largest step; its time error (first order, ~Courant/20 x 5 % on a void breathing
        #: with a 0.1 s period) is measured in tests/test_gas_transient.py
        self.courant = g.courant
        #: the correctors' neighbour correction over a_P (``gas.corrector = "diagonal"``) or over the row sum d
        self.diagonal_corrector = g.corrector == "diagonal"
        self.on_diverge = on_diverge
        self._periodic = np.array([grid.periodic(a) for a in range(3)])
        self._status = [grid.face_status(a) for a in range(3)]
        self._has_outlet = any((s == _OUTFLOW).any() for s in self._status)
        self._walls = grid.wall_directions()
        self._bc = np.array(grid.bc, np.int64)
        self._h = np.array(grid.spacing, float)
        self._mom = []
        for a in range(3):
            mat, pos = _structure(grid.face_shape(a), self._periodic)
            perm = [a] + [b for b in range(3) if b != a]
            slot = np.array([[1 + 2 * b, 2 + 2 * b] for b in perm], np.int64)
            rid = np.arange(mat.shape[0]).reshape(grid.face_shape(a))
            self._mom.append(dict(
                A=mat, pos=pos, perm=perm, slot=slot, rid=_frame(a, rid),
                status=_frame(a, self._status[a]), blocked=_frame(a, grid.blocked),
                h=self._h[perm].copy(), bc=self._bc[perm].copy(),
                coef=np.empty((mat.shape[0], 7)), b0=np.empty(mat.shape[0])))
        self._P, self._Ppos = _structure(grid.shape, self._periodic)
        self._S, self._Spos = _structure(grid.shape, self._periodic)
        self._ones = [np.ones(grid.face_shape(a)) for a in range(3)]  # w = 1 of model B's pressure term
        self._ccoef = np.empty((grid.cells, 7))
        self._cb = np.empty(grid.cells)
        fluid = np.flatnonzero(~grid.blocked.ravel())
        self._pin = -1 if self._has_outlet else int(fluid[0])
        self._amg = None
        self._amg_matrix = None  # the pressure matrix's values the hierarchy was built from
        self._amg_iters = {}
        self._last_scalar_iters = {}
        self._check(case)

    # ------------------------------------------------------------ state across steps
    def solver_state(self) -> dict:
        """What the next step depends on beyond the `GasState`: the pressure matrix values
        (``amg_matrix``, or None) the reused AMG hierarchy was built from, and the iteration
        counts that decide its rebuild (``amg_iters``, pairs of rtol and count)."""
        return {"amg_matrix": None if self._amg is None else self._amg_matrix.copy(),
                "amg_iters": sorted(self._amg_iters.items())}

    def restore_solver_state(self, amg_matrix, amg_iters) -> None:
        """Rebuild the hierarchy of `solver_state` bit for bit: from the saved values, with the
        current matrix on its finest level, as the hierarchy of the run that was not stopped holds.

        Raises ValueError for values that are not a finite matrix of this grid.
        """
        self._amg, self._amg_matrix = None, None
        if amg_matrix is not None:
            amg_matrix = np.asarray(amg_matrix)
            if amg_matrix.shape != self._P.data.shape or not np.all(np.isfinite(amg_matrix)):
                raise ValueError(f"amg_matrix of shape {amg_matrix.shape}, {self._P.data.shape} finite values "
                                 "expected for this grid")
            saved = self._P.copy()
            saved.data[:] = amg_matrix
            self._amg = self._hierarchy(saved)
        self._amg_iters = {float(rtol): int(n) for rtol, n in amg_iters}

    # ------------------------------------------------------------ checks
    def _check(self, case):
        grid = self.grid
        if not grid.inlet.any():
            return
        down = grid.inlet_cells()
        if down is None:
            raise CaseError("tuyere.protrusion: the inlet lies on the far wall; it is blocked")
        if grid.blocked[down].any():
            raise CaseError("tuyere: a solid cell lies in front of the inlet; the inlet is blocked")
        if not self._has_outlet:
            raise CaseError("domain: the inlet has no outlet (no boundary is a pressure outlet)")
        cols = np.empty((grid.cells, 7), np.int64)
        K.stencil_columns(np.array(grid.shape, np.int64), self._periodic, cols)
        fl = ~grid.blocked.ravel()
        r = np.repeat(np.arange(grid.cells), 6)
        c = cols[:, 1:].ravel()
        ok = (c >= 0) & fl[r] & fl[np.maximum(c, 0)]
        adj = sp.csr_matrix((np.ones(ok.sum()), (r[ok], c[ok])), shape=(grid.cells,) * 2)
        _, label = connected_components(adj, directed=False)
        label = label.reshape(grid.shape)
        top = self._status[1][:, -1, :] == _OUTFLOW  # outlet faces of the case grid
        outlet_labels = set(np.unique(label[:, -1, :][top]).tolist()) if grid.bc[1][1] == K.OUTLET else set()
        for a in range(3):
            if grid.bc[a][1] == K.OUTLET and a != 1:
                sl = [slice(None)] * 3
                sl[a] = -1
                outlet_labels |= set(np.unique(label[tuple(sl)][self._status[a][tuple(sl)] == _OUTFLOW]).tolist())
        if not set(np.unique(label[down]).tolist()) <= outlet_labels:
            raise CaseError("tuyere: the gas leaving the inlet has no path to the outlet at the top "
                            "(solid cells seal it off); check tuyere.* and gas.cells")
        if self.case_step > 0:
            limit = self.courant * min(self._h) / max(self.blast, 1e-30)
            if self.case_step > limit:
                raise CaseError(f"gas.step: {self.case_step:g} s is above the largest step the scheme takes at "
                                f"the blast velocity ({limit:.3g} s: Courant {self.courant:g} at "
                                f"{self.blast:g} m/s in {min(self._h):.3g} m cells); 0 picks it automatically")

    # ------------------------------------------------------------ state
    def inlet_velocity(self, time: float) -> float:
        """Superficial gas velocity at the inlet faces at ``time``, m/s: u_in(t) of the case's plateaus
        and ramps (`tuyere.schedule.inlet_velocity`)."""
        return inlet_velocity(time, self.plateaus, ramp_time=self.ramp, ramp_s=self.ramp_s)

    def inlet_turbulence(self, time: float) -> tuple[float, float]:
        """Inlet k = 1.5 (I U)² and ε_t = Cμ^¾ k^{3/2}/ℓ with ℓ = 0.07 × the tuyere's hydraulic diameter."""
        k = 1.5 * (self.intensity * self.inlet_velocity(time)) ** 2
        return max(k, K_MIN), max(C_MU**0.75 * k**1.5 / self.inlet_length, EPS_MIN)

    def initial_state(self, void_fraction=None, *, k=None, nu_t_ratio=1.0) -> GasState:
        """Gas at rest (inlet faces at the inlet velocity), pressure at the outlet's.

        When turbulent: ``k`` (m²/s²) and ε_t such that ν_t = ``nu_t_ratio`` ν;
        by default, with an inlet, the inlet's k and ε_t at the first plateau's full
        blast (the usual start, which keeps the wall-function ε_t of the first steps
        sane), else k = 1e-4 m²/s².
        """
        grid = self.grid
        e = self._void(void_fraction)
        u = [np.zeros(grid.face_shape(a)) for a in range(3)]
        u[grid.inlet_axis] = self._fixed_values(grid.inlet_axis, face_average_axis(grid, e, grid.inlet_axis), 0.0)
        shape = grid.shape
        if self.turbulent and k is None and grid.inlet.any() and self.inlet_velocity(self.ramp) > 0:
            k0, e0 = self.inlet_turbulence(self.ramp)
            kk, ee = np.full(shape, k0), np.full(shape, e0)
            nut = C_MU * kk**2 / ee
        elif self.turbulent:
            k = 1e-4 if k is None else k
            kk = np.full(shape, k)
            ee = np.full(shape, C_MU * k * k / (nu_t_ratio * self.nu))
            nut = C_MU * kk**2 / ee
        else:
            kk, ee, nut = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        return GasState(tuple(u), np.full(shape, float(self.p_out)), kk, ee, nut, e, 0.0, 0)

    def _void(self, void_fraction):
        if void_fraction is None:
            return np.ones(self.grid.shape)
        e = np.array(np.broadcast_to(void_fraction, self.grid.shape), float)
        bad = ~np.isfinite(e) | (e > 1.0 + 1e-12) | (e <= 0.0)
        bad &= ~self.grid.blocked
        if bad.any():
            i = tuple(int(v) for v in np.argwhere(bad)[0])
            raise ValueError(f"void fraction must lie in (0, 1]; cell {i} has {e[i]}")
        e = np.clip(e, self.eps_min, 1.0)
        e[self.grid.blocked] = 1.0
        return e

    def _fixed_values(self, a, ef, time):
        v = np.zeros(self.grid.face_shape(a))
        if a == self.grid.inlet_axis:
            v[self.grid.inlet] = self.grid.inlet_direction * self.inlet_velocity(time) / ef[self.grid.inlet]
        return v

    # ------------------------------------------------------------ step
    def max_stable_dt(self, state: GasState) -> float:
        """Largest step the scheme takes from ``state``: Courant ``gas.courant``, s.

        The Courant number of a cell is Σ_a max(|u_a,low|, |u_a,high|) dt/h_a
        (interstitial face velocities, the inlet's included). Advection,
        diffusion, drag and turbulence are implicit, so no other limit
        applies; a flow at rest returns inf.
        """
        rate = np.zeros(self.grid.shape)
        for a, c in enumerate(state.u):
            m = np.abs(c)
            if self.grid.periodic(a):
                r = np.maximum(m, np.roll(m, -1, axis=a))
            else:
                lo = [slice(None)] * 3
                hi = [slice(None)] * 3
                lo[a], hi[a] = slice(0, -1), slice(1, None)
                r = np.maximum(m[tuple(lo)], m[tuple(hi)])
            rate += r / self.grid.spacing[a]
        top = rate.max()
        return self.courant / top if top > 0 else math.inf

    def time_step(self, state: GasState) -> float:
        """``gas.step`` of the case, or the largest stable step when it is 0.

        Raises `CaseError` naming ``gas.step`` if the case's step exceeds
        `max_stable_dt` by more than 1 %.
        """
        dt_max = self.max_stable_dt(state)
        if self.case_step == 0:
            return dt_max
        if self.case_step > 1.01 * dt_max:
            raise CaseError(f"gas.step: {self.case_step:g} s exceeds the largest stable step {dt_max:.3g} s "
                            f"(Courant {self.courant:g}) at t = {state.time:g} s; 0 picks it automatically")
        return self.case_step

    def step(self, state: GasState, dt: float, *, void_fraction=None, sink_coefficient=None,
             sink_velocity=None, sink_explicit=None, face_sink=None, report: bool = False):
        """Advance ``state`` by ``dt``; returns the new state (and a `StepReport` if ``report``).

        Parameters
        ----------
        state : GasState
            Not modified; it stays the last good state if the step fails.
        dt : float
            s; at most `max_stable_dt` (not checked here; see `time_step`).
        void_fraction : ndarray (nx, ny, nz), optional
            e at the end of the step (default: the state's); floored at
            ``coupling.void_fraction_min``; its change drives ∂e/∂t.
        sink_coefficient : ndarray (nx, ny, nz), optional
            K ≥ 0 of the sink S = K (u_p - u) + S_e, kg/m³/s (implicit part).
        sink_velocity : ndarray (nx, ny, nz, 3), optional
            u_p, m/s (the particles' mean velocity; default 0).
        sink_explicit : ndarray (nx, ny, nz, 3), optional
            S_e, N/m³ (explicit part).
        face_sink : object with ``coefficient`` and ``source`` (tuples of 3 face arrays), optional
            A sink given on the faces directly, S_f = source_f - coefficient_f u_f
            (kg/m³/s and N/m³), added to the cell sinks above; the coupling
            uses it so that the exchange balances face by face
            (`tuyere.coupling.exchange`).
        """
        grid, rho = self.grid, self.rho
        V = grid.cell_volume
        t_new = state.time + dt
        e_old = state.eps
        e_new = e_old if void_fraction is None else self._void(void_fraction)
        ef_new = [face_average_axis(grid, e_new, a) for a in range(3)]
        ef_old = [face_average_axis(grid, e_old, a) for a in range(3)]
        flux = [ef_old[a] * state.u[a] for a in range(3)]
        kc = np.zeros(grid.shape) if sink_coefficient is None else np.asarray(sink_coefficient, float) / rho
        su_cell = np.zeros(grid.shape + (3,))
        if sink_coefficient is not None and sink_velocity is not None:
            su_cell += kc[..., None] * np.asarray(sink_velocity, float)
        if sink_explicit is not None:
            su_cell += np.asarray(sink_explicit, float) / rho
        nu_eff = self.nu + state.nu_t
        p_kin = state.p / rho
        p_out = self.p_out / rho

        # ---- momentum predictor
        diag, adiag, pts, b0s, u_star, mom_it = [], [], [], [], [], []
        for a in range(3):
            m = self._mom[a]
            perm = m["perm"]
            fv = self._fixed_values(a, ef_new[a], t_new)
            spf = face_average_axis(grid, kc, a)
            suf = face_average_axis(grid, su_cell[..., a], a)
            if face_sink is not None:
                spf = spf + face_sink.coefficient[a] / rho
                suf = suf + face_sink.source[a] / rho
            u_old = _frame(a, state.u[a])
            K.momentum_coefficients(
                u_old, _frame(a, flux[a]), _frame(a, flux[perm[1]]), _frame(a, flux[perm[2]]),
                _frame(a, ef_new[a]), _frame(a, ef_old[a]), u_old, m["status"], _frame(a, fv),
                _frame(a, e_new), _frame(a, nu_eff), _frame(a, state.k), m["blocked"], _frame(a, spf),
                _frame(a, suf), m["h"], m["bc"], m["slot"], m["rid"], dt, self.nu, self.turbulent,
                m["coef"], m["b0"])
            K.fill_csr(m["A"].data, m["pos"], m["coef"])
            # consistent (SIMPLEC-like) diagonal d = a_P - Σ a_nb, the row sum: the time, sink and
            # wall terms and the net outflow, which the neighbours cannot balance
            aP = linear.row_sums(m["A"])
            floor = 0.5 * V / dt * ef_new[a].ravel()
            aP = np.where(self._status[a].ravel() == _FIXED, 1.0, np.maximum(aP, floor))
            pt = V * self._pressure_term(p_kin, p_out, ef_new[a], a).ravel()
            pts.append(pt)
            x, it = self._solve_momentum(m["A"], m["b0"] + pt, state.u[a].ravel(), f"momentum {'xyz'[a]}", state)
            diag.append(aP)
            if self.diagonal_corrector:
                adiag.append(m["A"].diagonal())
            b0s.append(m["b0"].copy())
            u_star.append(x)
            mom_it.append(it)

        # ---- PISO correctors: the pressure equation Σ_f c_f (p_c - p_nb) = -V ∂e/∂t - V ∇·(e û) + outlet terms
        # has the same matrix in every corrector (c_f from the momentum diagonal); only û changes
        coefs = []
        for a in range(3):
            st = self._status[a]
            c = grid.face_area(a) * V * (ef_new[a] * self._pressure_weight(ef_new[a])) / (
                diag[a].reshape(st.shape) * grid.spacing[a])
            coefs.append(np.where(st == _SOLVED, c, np.where(st == _OUTFLOW, 2.0 * c, 0.0)))
        outlet_terms = []
        for a in range(3):
            if grid.bc[a][1] == K.OUTLET:
                sl = [slice(None)] * 3
                sl[a] = -1
                outlet_terms.append((tuple(sl), coefs[a][tuple(sl)] * p_out))
        K.pressure_coefficients(coefs[0], coefs[1], coefs[2], grid.blocked, np.array(grid.shape, np.int64),
                                self._periodic, self._pin, self._ccoef)
        K.fill_csr(self._P.data, self._Ppos, self._ccoef)
        u = u_star
        p_it = []
        dedt = (e_new - e_old) / dt if self.void_rate else 0.0
        for corrector in range(self.N_CORRECTORS):
            uhat = []
            for a in range(3):
                A = self._mom[a]["A"]
                if self.diagonal_corrector:
                    # û = u + r / a_P - G(p) / d: the residual r = b + G(p) - A u of the pressure p that u
                    # was corrected with (the predictor's, then the last corrector's) over the diagonal,
                    # that pressure's part over d (OpenFOAM's HbyA - (rAU - rAtU) grad p)
                    r = linear.residual(A, u[a], b0s[a] + pts[a])
                    uhat.append((u[a] + r / adiag[a] - pts[a] / diag[a]).reshape(grid.face_shape(a)))
                else:
                    # d û = b - Σ_nb a_nb (u_P - u_nb) = b + d u - A u
                    uhat.append((u[a] + linear.residual(A, u[a], b0s[a]) / diag[a]).reshape(grid.face_shape(a)))
            rhs = -V * dedt - V * divergence(grid, [ef_new[a] * uhat[a] for a in range(3)])
            for sl, term in outlet_terms:
                rhs[sl] += term
            rhs[grid.blocked] = 0.0
            final = corrector == self.N_CORRECTORS - 1
            p_flat, it = self._solve_pressure(rhs.ravel(), p_kin.ravel(), state,
                                              self.PRESSURE_RTOL if final else self.PRESSURE_RTOL_NONFINAL)
            p_kin = p_flat.reshape(grid.shape)
            p_it.append(it)
            pts = [V * self._pressure_term(p_kin, p_out, ef_new[a], a).ravel() for a in range(3)]
            u = [(uhat[a] + pts[a].reshape(uhat[a].shape) / diag[a].reshape(uhat[a].shape)).ravel()
                 for a in range(3)]
        u = tuple(u[a].reshape(grid.face_shape(a)) for a in range(3))
        flux = [ef_new[a] * u[a] for a in range(3)]
        res = V * (divergence(grid, flux) + dedt)
        res[grid.blocked] = 0.0
        scale = max(self._flux_scale(flux), 1e-300)

        # ---- turbulence
        if self.turbulent:
            k, eps_t, nu_t = self._turbulence(state, u, flux, e_new, e_old, dt, t_new)
        else:
            k, eps_t, nu_t = state.k, state.epsilon_turb, state.nu_t
        new = GasState(u, p_kin * rho, k, eps_t, nu_t, e_new, t_new, state.step + 1)
        self._check_finite(state, new)
        if report:
            return new, StepReport(dt, tuple(mom_it), tuple(p_it), float(np.abs(res).max() / scale))
        return new

    def _flux_scale(self, flux):
        """Volume flow through the inlet, or the largest face flow when there is none, m³/s."""
        grid = self.grid
        ia = grid.inlet_axis
        q = float(np.abs(flux[ia][grid.inlet]).sum()) * grid.face_area(ia)
        if q > 0:
            return q
        return max(float(np.abs(f).max()) * grid.face_area(a) for a, f in enumerate(flux))

    def _pressure_weight(self, ef):
        """w of the pressure term -w ∂P/∂x_a: e_f (model A) or 1 (model B, the paper's eq. 5)."""
        return ef if self.pressure_weighted else 1.0

    def _pressure_term(self, p, p_out, ef, a):
        """-w ∂P/∂x_a at the faces (kinematic), 0 on fixed faces; outlet faces see p_out half a cell up."""
        w = ef if self.pressure_weighted else self._ones[a]
        t = np.empty(self.grid.face_shape(a))
        K.pressure_term(p, w, self._status[a], a, self.grid.periodic(a), self.grid.bc[a][1] == K.OUTLET,
                        self.grid.spacing[a], p_out, t)
        return t

    def _solve_momentum(self, A, b, x0, what, state, rtol=None, floor=None):
        """BiCGSTAB (compiled, Jacobi-preconditioned) from the last step's field; GMRES (SciPy) if it
        breaks down or stalls. Returns (x, iterations).

        Given ``floor``, the field is a positive one (k, ε_t) and converges cell by cell
        (`tuyere.gas.linear.solve`); its GMRES fallback in norm to ``TURBULENCE_FALLBACK_RTOL``.
        """
        rtol = rtol or self.MOMENTUM_RTOL
        x, it, ok = linear.solve(A, b, x0, rtol, floor=floor)
        if ok:
            return x, it
        if floor is not None:
            rtol = self.TURBULENCE_FALLBACK_RTOL
        dinv = 1.0 / A.diagonal()
        count = [it]

        def cb(_):
            count[0] += 1

        x, info = gmres(A, b, x0=x0, rtol=rtol, atol=0.0, restart=30, maxiter=20,
                        M=LinearOperator(A.shape, matvec=lambda r: dinv * r, dtype=float),
                        callback=cb, callback_type="pr_norm")
        self._check_solution(x, info, A.shape[0], what, state, b)
        return x, count[0]

    def _check_solution(self, x, info, n, what, state, b=None):
        """Fail on a non-finite solution (naming the first bad entry of the right-hand side, where
        the fault entered, else of the solution) or on a solver that did not converge."""
        bad = ~np.isfinite(x)
        if bad.any():
            if b is not None and not np.all(np.isfinite(b)):
                bad = ~np.isfinite(b)
            shape = self.grid.shape if n == self.grid.cells else next(
                self.grid.face_shape(a) for a in range(3) if int(np.prod(self.grid.face_shape(a))) == n)
            idx = np.unravel_index(int(np.flatnonzero(bad)[0]), shape)
            cell = tuple(int(min(i, m - 1)) for i, m in zip(idx, self.grid.shape))
            self._fail(state, f"{what} is not finite at cell {cell} "
                              f"(x, y, z = {', '.join(f'{c:.3g}' for c in self._centre(cell))} m)")
        if info != 0:
            self._fail(state, f"{what}: the linear solver did not converge (info {info})")

    def _hierarchy(self, matrix=None):
        """Ruge–Stüben AMG (PyAMG) of the pressure matrix (or of ``matrix``, its values at an earlier
        step) for the compiled CG (`tuyere.gas.multigrid`): a V-cycle of one forward Gauss–Seidel
        sweep down and one backward sweep up (half the sweeps of PyAMG's default).

        The finest level is the pressure matrix itself, so that level follows the later steps'
        values while the coarse levels stay those of the build.
        """
        matrix = self._P if matrix is None else matrix
        self._amg_matrix = matrix.data.copy()
        ml = pyamg.ruge_stuben_solver(matrix, max_coarse=100,
                                      presmoother=("gauss_seidel", {"sweep": "forward"}),
                                      postsmoother=("gauss_seidel", {"sweep": "backward"}))
        return AMGConjugateGradient(ml, self._P)

    def _solve_pressure(self, b, x0, state, rtol):
        """CG preconditioned by a V-cycle of a Ruge–Stüben AMG hierarchy of an earlier matrix.

        The hierarchy is rebuilt when the iterations double over those of the first solve
        to the same ``rtol`` after its build (the PISO correctors solve to two tolerances).
        """
        if self._amg is None:
            self._amg = self._hierarchy()
            self._amg_iters = {}
        x, count, ok = self._amg.solve(b, x0, rtol, 100)
        if not ok:  # the old hierarchy no longer fits the matrix: rebuild and retry once
            self._amg = self._hierarchy()
            self._amg_iters = {}
            x, more, ok = self._amg.solve(b, x0, rtol, 300)
            count += more
        if count > 2 * self._amg_iters.setdefault(rtol, max(count, 4)):
            self._amg, self._amg_matrix = None, None
        self._check_solution(x, 0 if ok else count, self.grid.cells, "pressure", state, b)
        return x, count

    def _turbulence(self, state, u, flux, e_new, e_old, dt, t_new):
        grid = self.grid
        U = GasState(u, state.p, state.k, state.epsilon_turb, state.nu_t, e_new).cell_velocity()
        s2 = np.empty(grid.shape)
        K.strain_rate_squared(u[0], u[1], u[2], U, grid.blocked, self._h, self._bc, s2)
        G = state.nu_t * s2
        Gw, epsw, wall = np.empty(grid.shape), np.empty(grid.shape), np.empty(grid.shape, bool)
        K.wall_functions(U, state.k, self._walls, self._h, self.nu, Gw, epsw, wall)
        G = np.where(wall, Gw, G)
        k_old = np.maximum(state.k, K_MIN)
        e_t = np.maximum(state.epsilon_turb, EPS_MIN)
        G = np.minimum(G, PRODUCTION_LIMIT * e_t)
        k_in, eps_in = self.inlet_turbulence(t_new)
        eps_t = self._scalar(flux, e_new * (self.nu + state.nu_t / SIGMA_EPS), e_new, e_old, e_t, eps_in,
                             e_new * C2 * e_t / k_old, e_new * C1 * e_t / k_old * G, wall, epsw, dt, "epsilon", state,
                             EPS_MIN)
        eps_t = np.maximum(eps_t, EPS_MIN)
        k = self._scalar(flux, e_new * (self.nu + state.nu_t / SIGMA_K), e_new, e_old, k_old, k_in,
                         e_new * eps_t / k_old, e_new * G, np.zeros(grid.shape, bool), epsw, dt, "k", state,
                         K_MIN)
        k = np.maximum(k, K_MIN)
        nu_t = C_MU * k * k / eps_t
        if self.pore_diameter is not None:
            nu_t = pore_limited_eddy_viscosity(nu_t, k, e_new, self.pore_diameter)
        nu_t[grid.blocked] = 0.0
        return k, eps_t, nu_t

    def _scalar(self, flux, gamma, e_new, e_old, phi, phi_in, spv, suv, fixed, fixval, dt, what, state, floor):
        """Solve the implicit step of the positive scalar ``phi`` (k or ε_t, floored at ``floor`` after)."""
        grid = self.grid
        K.scalar_coefficients(flux[0], flux[1], flux[2], self._status[0], self._status[1], self._status[2],
                              gamma, e_new, e_old, phi, phi_in, spv, suv, fixed, fixval, grid.blocked,
                              self._h, self._periodic, dt, self._ccoef, self._cb)
        K.fill_csr(self._S.data, self._Spos, self._ccoef)
        x, it = self._solve_momentum(self._S, self._cb, phi.ravel(), what, state, self.TURBULENCE_RTOL, floor)
        self._last_scalar_iters[what] = it
        return x.reshape(grid.shape)

    # ------------------------------------------------------------ faults
    def _fail(self, state, message):
        if self.on_diverge is not None:
            self.on_diverge(state)
        raise SimulationError(f"gas step {state.step + 1} (t = {state.time:.6g} s): {message}")

    def _check_finite(self, old, new):
        limit = 20.0 * max(self.blast / self.eps_min, 10.0)
        for name, arr in (("u", new.u[0]), ("v", new.u[1]), ("w", new.u[2]), ("p", new.p), ("k", new.k),
                          ("epsilon_turb", new.epsilon_turb)):
            bad = ~np.isfinite(arr)
            if name in "uvw":
                bad |= np.abs(arr) > limit
            if bad.any():
                idx = tuple(int(v) for v in np.argwhere(bad)[0])
                a = "uvw".find(name)
                cell = tuple(min(i, n - 1) for i, n in zip(idx, self.grid.shape))
                where = f"face {idx} next to cell {cell}" if a >= 0 else f"cell {idx}"
                self._fail(old, f"{name} = {arr[idx]:.4g} at {where} "
                                f"(x, y, z = {', '.join(f'{c:.3g}' for c in self._centre(cell))} m)")

    def _centre(self, cell):
        return [(i + 0.5) * h for i, h in zip(cell, self.grid.spacing)]

    # ------------------------------------------------------------ diagnostics
    def mass_flow(self, state: GasState) -> dict:
        """Mass flow in through the inlet and out through the outlet, kg/s."""
        grid = self.grid
        ia = grid.inlet_axis
        ef = [face_average_axis(grid, state.eps, a) for a in range(3)]
        q_in = grid.inlet_direction * float((ef[ia] * state.u[ia])[grid.inlet].sum()) * grid.face_area(ia)
        q_out = sum(float((ef[a] * state.u[a])[self._status[a] == _OUTFLOW].sum()) * grid.face_area(a)
                    for a in range(3))
        return {"inlet_kg_s": self.rho * q_in, "outlet_kg_s": self.rho * q_out}

    def pressure_drop(self, state: GasState) -> float:
        """Mean pressure of the cells in front of the inlet minus the outlet pressure, Pa."""
        if not self.grid.inlet.any():
            return 0.0
        return float(state.p[self.grid.inlet_cells()].mean() - self.p_out)

    def run_until_steady(self, state: GasState, *, tol: float = 1e-3, max_steps: int = 20000,
                         check_every: int = 20, dt: float | None = None, **sinks):
        """Step (frozen e and sink) until the velocity's relative rate of change is below ``tol`` (1/s).

        The rate is max|u_new - u_old| / (dt max|u_new|) over a step, checked
        every ``check_every`` steps. ``dt`` default: `time_step` each step.
        ``sinks``: the keyword arguments of `step`. Returns ``(state, info)``
        with info ``steps``, ``time``, ``converged``, ``rate``.
        """
        rate = math.inf
        for n in range(1, max_steps + 1):
            h = self.time_step(state) if dt is None else dt
            new = self.step(state, h, **sinks)
            if n % check_every == 0:
                du = max(float(np.abs(a - b).max()) for a, b in zip(new.u, state.u))
                umax = max(float(np.abs(a).max()) for a in new.u)
                rate = du / (h * max(umax, 1e-300))
                if rate < tol:
                    return new, {"steps": n, "time": new.time, "converged": True, "rate": rate}
            state = new
        return state, {"steps": max_steps, "time": state.time, "converged": False, "rate": rate}
