"""Compiled loops of the gas solver (private; the public API is in grid.py and solver.py).

Conventions. Cells ``(i, j, k)`` in C order. A staggered component lives on the
faces normal to its axis. Kernels that treat one velocity component work in a
*permuted frame*: the arrays are transposed (and made contiguous) so that the
component's axis is axis 0; ``bc``, ``h`` and ``slot`` come permuted alike and
``rid`` maps a permuted face to its row (its flat index in the canonical face
array). Matrix rows have seven slots: 0 the diagonal, ``1 + 2 a + s`` the
neighbour along canonical axis ``a`` on the low (s = 0) or high (s = 1) side.
All momentum quantities are kinematic (divided by the gas density).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

WALL, OUTLET, PERIODIC = 0, 1, 2
SOLVED, FIXED, OUTFLOW = 0, 1, 2

KAPPA = 0.41
LOG_B = 5.2
E_WALL = math.exp(KAPPA * LOG_B)  # log law u+ = ln(E y+)/kappa = ln(y+)/kappa + B
C_MU = 0.09
Y_LAM = 11.225  # y* where the linear and the log law meet for E = 8.43 (approximately)


@njit(cache=True)
def face_status(st, blocked, lo, hi):
    """Status of faces along axis 0 (permuted frame): SOLVED, FIXED or OUTFLOW."""
    F0, n1, n2 = st.shape
    n0 = blocked.shape[0]
    per = lo == PERIODIC
    for i in range(F0):
        for j in range(n1):
            for k in range(n2):
                if per:
                    L = (i - 1) % n0
                    s = SOLVED if not (blocked[L, j, k] or blocked[i, j, k]) else FIXED
                elif i == 0:
                    s = FIXED
                elif i == n0:
                    s = OUTFLOW if hi == OUTLET and not blocked[i - 1, j, k] else FIXED
                else:
                    s = SOLVED if not (blocked[i - 1, j, k] or blocked[i, j, k]) else FIXED
                st[i, j, k] = s


@njit(cache=True)
def face_average(cell, blocked, per, out):
    """Mean of the unblocked cells on both sides of each face along axis 0 (1.0 if none)."""
    F0, n1, n2 = out.shape
    n0 = cell.shape[0]
    for i in range(F0):
        for j in range(n1):
            for k in range(n2):
                s = 0.0
                c = 0
                L = (i - 1) % n0 if per else i - 1
                if L >= 0 and not blocked[L, j, k]:
                    s += cell[L, j, k]
                    c += 1
                if i < n0 and not blocked[i, j, k]:
                    s += cell[i, j, k]
                    c += 1
                out[i, j, k] = s / c if c > 0 else 1.0


@njit(cache=True)
def stencil_columns(shape, periodic, cols):
    """Columns of the seven-slot stencil over a grid of ``shape`` (-1: no neighbour)."""
    n0, n1, n2 = shape[0], shape[1], shape[2]
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                r = (i * n1 + j) * n2 + k
                cols[r, 0] = r
                idx = (i, j, k)
                for a in range(3):
                    n = shape[a]
                    for s in range(2):
                        m = idx[a] + (1 if s == 1 else -1)
                        c = -1
                        if 0 <= m < n:
                            c = m
                        elif periodic[a] and n > 1:
                            c = m % n
                        if c >= 0 and periodic[a] and n == 1:
                            c = -1
                        if c >= 0:
                            if a == 0:
                                c = (c * n1 + j) * n2 + k
                            elif a == 1:
                                c = (i * n1 + c) * n2 + k
                            else:
                                c = (i * n1 + j) * n2 + c
                        cols[r, 1 + 2 * a + s] = c


@njit(cache=True, parallel=True)
def fill_csr(data, pos, coef):
    """Scatter-add the seven-slot coefficients into the CSR data array (a row's slots land in its own row)."""
    data[:] = 0.0
    for r in prange(pos.shape[0]):
        for s in range(7):
            p = pos[r, s]
            if p >= 0:
                data[p] += coef[r, s]


@njit(cache=True)
def _wall_nu(k, y, nu, wallfn):
    """Wall viscosity nu_w = tau_w / (rho du/dy) of the log-law wall function, m²/s."""
    if not wallfn:
        return nu
    ys = C_MU**0.25 * math.sqrt(max(k, 0.0)) * y / nu
    if ys <= Y_LAM:
        return nu
    return nu * ys * KAPPA / math.log(E_WALL * ys)


@njit(cache=True, parallel=True)
def momentum_coefficients(u, f0, f1, f2, ef_new, ef_old, u_old, status, fixval,
                          ecell, nucell, kcell, blocked, sp, su,
                          h, bc, slot, rid, dt, nu, wallfn, coef, b0):
    """Implicit (backward Euler, upwind, Picard) coefficients of one velocity component.

    Per face control volume V (kinematic, per unit density)::

        (e u - e° u°) V/dt + Σ_cv F_o u_upwind A - Σ_cv (e ν_eff) A ∂u/∂n = V (su - sp u) [- e V ∂p/∂x]

    Permuted frame, axis 0 the component's axis. ``f0, f1, f2`` are the
    superficial face velocities e·u of the three components (the Picard
    fluxes); ``sp`` (1/s) and ``su`` (m/s²) are the implicit and explicit
    sink per face. The pressure term is added by the caller. Writes the seven
    slots (``coef[r, 0]`` the diagonal a_P, the others -a_nb) and ``b0``.
    """
    F0, n1, n2 = u.shape
    n0 = ecell.shape[0]
    h0, h1, h2 = h[0], h[1], h[2]
    V = h0 * h1 * h2
    per0 = bc[0, 0] == PERIODIC
    for I0 in prange(F0):  # a face writes only its own row
        I = np.int64(I0)  # prange indices are unsigned; keep index arithmetic signed
        for J in range(n1):
            for Kk in range(n2):
                r = rid[I, J, Kk]
                for s in range(7):
                    coef[r, s] = 0.0
                st = status[I, J, Kk]
                if st == FIXED:
                    coef[r, 0] = 1.0
                    b0[r] = fixval[I, J, Kk]
                    continue
                L = (I - 1) % n0 if per0 else I - 1
                R = I if I < n0 else -1
                efc = ef_new[I, J, Kk]
                aP = efc * V / dt + sp[I, J, Kk] * V
                b = ef_old[I, J, Kk] * u_old[I, J, Kk] * V / dt + su[I, J, Kk] * V
                # ---- along the component's own axis
                if not (per0 and n0 == 1):
                    A = h1 * h2
                    if R >= 0:
                        E = (I + 1) % F0 if per0 else I + 1
                        Fo = 0.5 * (f0[I, J, Kk] + f0[E, J, Kk]) * A
                        D = ecell[R, J, Kk] * nucell[R, J, Kk] * A / h0
                        aP += max(Fo, 0.0) + D
                        if status[E, J, Kk] == FIXED:
                            b += (max(-Fo, 0.0) + D) * fixval[E, J, Kk]
                        else:
                            coef[r, slot[0, 1]] -= max(-Fo, 0.0) + D
                    else:  # outlet face: zero-gradient ghost above
                        Fo = f0[I, J, Kk] * A
                        if Fo > 0.0:
                            aP += Fo
                        else:
                            b -= Fo * u_old[I, J, Kk]
                    W = (I - 1) % F0 if per0 else I - 1
                    Fo = -0.5 * (f0[W, J, Kk] + f0[I, J, Kk]) * A
                    D = ecell[L, J, Kk] * nucell[L, J, Kk] * A / h0
                    aP += max(Fo, 0.0) + D
                    if status[W, J, Kk] == FIXED:
                        b += (max(-Fo, 0.0) + D) * fixval[W, J, Kk]
                    else:
                        coef[r, slot[0, 0]] -= max(-Fo, 0.0) + D
                # ---- across the two other axes
                for q in range(1, 3):
                    nq = n1 if q == 1 else n2
                    perq = bc[q, 0] == PERIODIC
                    if perq and nq == 1:
                        continue
                    hq = h1 if q == 1 else h2
                    A = V / hq
                    fq = f1 if q == 1 else f2
                    Fq = fq.shape[q]
                    jq = J if q == 1 else Kk
                    for s in range(2):
                        # flux through the CV face on side s (outward positive)
                        fi = jq + 1 if s == 1 else jq
                        if perq:
                            fi = fi % Fq
                        if q == 1:
                            fl = fq[L, fi, Kk]
                            fr = fq[R, fi, Kk] if R >= 0 else fl
                        else:
                            fl = fq[L, J, fi]
                            fr = fq[R, J, fi] if R >= 0 else fl
                        Fo = 0.5 * (fl + fr) * A
                        if s == 0:
                            Fo = -Fo
                        m = jq + (1 if s == 1 else -1)
                        if perq:
                            m = m % nq
                        kind = 0  # 0 neighbour face, 1 wall at hq/2, 2 zero gradient
                        if m < 0 or m >= nq:
                            kind = 1 if bc[q, s] == WALL else 2
                        else:
                            if q == 1:
                                bl = blocked[L, m, Kk] and (R < 0 or blocked[R, m, Kk])
                            else:
                                bl = blocked[L, J, m] and (R < 0 or blocked[R, J, m])
                            if bl:
                                kind = 1
                        if kind == 1:
                            kw = 0.5 * (kcell[L, J, Kk] + (kcell[R, J, Kk] if R >= 0 else kcell[L, J, Kk]))
                            aP += efc * _wall_nu(kw, 0.5 * hq, nu, wallfn) * A / (0.5 * hq)
                        elif kind == 2:
                            if Fo > 0.0:
                                aP += Fo
                            else:
                                b -= Fo * u_old[I, J, Kk]
                        else:
                            # edge value of e*nu_eff: mean over the unblocked cells around the edge
                            sm = 0.0
                            cnt = 0
                            for c0 in (L, R):
                                if c0 < 0:
                                    continue
                                for c1 in (jq, m):
                                    if q == 1:
                                        ok = not blocked[c0, c1, Kk]
                                        val = ecell[c0, c1, Kk] * nucell[c0, c1, Kk]
                                    else:
                                        ok = not blocked[c0, J, c1]
                                        val = ecell[c0, J, c1] * nucell[c0, J, c1]
                                    if ok:
                                        sm += val
                                        cnt += 1
                            D = sm / max(cnt, 1) * A / hq
                            if q == 1:
                                nst = status[I, m, Kk]
                                nval = fixval[I, m, Kk]
                            else:
                                nst = status[I, J, m]
                                nval = fixval[I, J, m]
                            aP += max(Fo, 0.0) + D
                            if nst == FIXED:
                                b += (max(-Fo, 0.0) + D) * nval
                            else:
                                coef[r, slot[q, s]] -= max(-Fo, 0.0) + D
                coef[r, 0] += aP
                b0[r] = b


@njit(cache=True)
def pressure_coefficients(c0, c1, c2, blocked, shape, periodic, pin, coef):
    """Seven-slot coefficients of Σ_f c_f (p_c - p_nb) (SPD) from face coefficients c_f.

    ``c_a`` of the face shape along axis a; an OUTFLOW face enters the
    diagonal only (its far side is the fixed outlet pressure, set by the
    caller in the right-hand side). Blocked cells get the identity scaled by
    the mean diagonal. ``pin`` >= 0 adds its diagonal once more (fixes the
    free constant when no outlet exists; exact for a consistent system).
    """
    n0, n1, n2 = shape[0], shape[1], shape[2]
    tot = 0.0
    cnt = 0
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                r = (i * n1 + j) * n2 + k
                for s in range(7):
                    coef[r, s] = 0.0
                if blocked[i, j, k]:
                    continue
                idx = (i, j, k)
                for a in range(3):
                    n = shape[a]
                    if periodic[a] and n == 1:
                        continue
                    for s in range(2):
                        fi = idx[a] + s
                        if periodic[a]:
                            fi = fi % n
                        if a == 0:
                            c = c0[fi, j, k]
                        elif a == 1:
                            c = c1[i, fi, k]
                        else:
                            c = c2[i, j, fi]
                        if c == 0.0:
                            continue
                        coef[r, 0] += c
                        m = idx[a] + (1 if s == 1 else -1)
                        if periodic[a] or 0 <= m < n:
                            coef[r, 1 + 2 * a + s] -= c
                tot += coef[r, 0]
                cnt += 1
    mean = tot / max(cnt, 1)
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                if blocked[i, j, k]:
                    coef[(i * n1 + j) * n2 + k, 0] = mean
    if pin >= 0:
        coef[pin, 0] += coef[pin, 0]


@njit(cache=True, parallel=True)
def pressure_term(p, w, status, axis, periodic, outlet, h, p_out, out):
    """-w ∂P/∂x_a on the faces normal to ``axis`` (canonical frame, kinematic): -w (P_R - P_L)/h.

    0 on FIXED faces; on the OUTFLOW faces of an ``outlet`` high end, where the
    outlet pressure ``p_out`` lies half a cell above the last cell,
    -w (p_out - P_L)/(h/2). ``periodic``: the faces wrap (face 0 between the
    last and the first cell).
    """
    F0, F1, F2 = out.shape
    n = p.shape[axis]
    for i0 in prange(F0):
        i = np.int64(i0)  # prange indices are unsigned; keep index arithmetic signed
        for j in range(F1):
            for k in range(F2):
                if status[i, j, k] == FIXED:
                    out[i, j, k] = 0.0
                    continue
                m = i if axis == 0 else (j if axis == 1 else k)
                lo = m - 1 if m > 0 else n - 1  # the cell below the face (wrapping when periodic)
                if axis == 0:
                    pl = p[lo, j, k]
                elif axis == 1:
                    pl = p[i, lo, k]
                else:
                    pl = p[i, j, lo]
                if outlet and not periodic and m == n:
                    out[i, j, k] = -w[i, j, k] * (p_out - pl) / (0.5 * h)
                else:
                    out[i, j, k] = -w[i, j, k] * ((p[i, j, k] - pl) / h)


@njit(cache=True)
def scalar_coefficients(f0, f1, f2, s0, s1, s2, gamma, e_new, e_old, phi_old, phi_in,
                        sp, su, fixed, fixval, blocked, h, periodic, dt, coef, b0):
    """Implicit upwind coefficients of a cell-centred scalar (k or ε_t).

    ``(e φ - e° φ°) V/dt + Σ_f F_o φ_upwind A - Σ_f Γ_f A ∂φ/∂n = V (su - sp φ)``
    with Γ = e (ν + ν_t/σ) per cell. ``s_a`` are the face statuses; a FIXED
    face with inflow is the inlet (value ``phi_in``), a FIXED face without flux
    a wall (zero gradient); an OUTFLOW face is zero-gradient. ``fixed`` cells
    take ``fixval`` (the wall-function ε_t).
    """
    n0, n1, n2 = gamma.shape
    V = h[0] * h[1] * h[2]
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                r = (i * n1 + j) * n2 + k
                for s in range(7):
                    coef[r, s] = 0.0
                if blocked[i, j, k] or fixed[i, j, k]:
                    coef[r, 0] = 1.0
                    b0[r] = fixval[i, j, k] if fixed[i, j, k] else phi_old[i, j, k]
                    continue
                aP = e_new[i, j, k] * V / dt + sp[i, j, k] * V
                b = e_old[i, j, k] * phi_old[i, j, k] * V / dt + su[i, j, k] * V
                idx = (i, j, k)
                for a in range(3):
                    n = gamma.shape[a]
                    if periodic[a] and n == 1:
                        continue
                    A = V / h[a]
                    for s in range(2):
                        fi = idx[a] + s
                        if periodic[a]:
                            fi = fi % n
                        if a == 0:
                            F = f0[fi, j, k]
                            st = s0[fi, j, k]
                        elif a == 1:
                            F = f1[i, fi, k]
                            st = s1[i, fi, k]
                        else:
                            F = f2[i, j, fi]
                            st = s2[i, j, fi]
                        Fo = F * A if s == 1 else -F * A
                        if st == SOLVED:
                            m = (idx[a] + (1 if s == 1 else -1)) % n
                            if a == 0:
                                gn = gamma[m, j, k]
                            elif a == 1:
                                gn = gamma[i, m, k]
                            else:
                                gn = gamma[i, j, m]
                            D = 0.5 * (gamma[i, j, k] + gn) * A / h[a]
                            aP += max(Fo, 0.0) + D
                            coef[r, 1 + 2 * a + s] -= max(-Fo, 0.0) + D
                        elif st == OUTFLOW:
                            if Fo > 0.0:
                                aP += Fo
                            else:
                                b -= Fo * phi_old[i, j, k]
                        else:  # inlet (inflow) or wall (no flux)
                            if Fo < 0.0:
                                b -= Fo * phi_in
                            else:
                                aP += Fo
                coef[r, 0] = aP
                b0[r] = b


@njit(cache=True)
def _beside(blocked, i, j, k, a, s, end):
    """The cell beside (i, j, k) along a on side s: (ii, jj, kk, distance in cells, holds a value).

    A fluid neighbour is 1 cell away; a wall or a solid cell holds 0 at half a
    cell; an outlet end gives no point (distance 0).
    """
    n = blocked.shape[a]
    m = i if a == 0 else (j if a == 1 else k)
    m += 1 if s == 1 else -1
    if m < 0 or m >= n:
        if end != PERIODIC:
            return i, j, k, (0.5 if end == WALL else 0.0), False
        m = m + n if m < 0 else m - n
    if a == 0:
        ii, jj, kk = m, j, k
    elif a == 1:
        ii, jj, kk = i, m, k
    else:
        ii, jj, kk = i, j, m
    if blocked[ii, jj, kk]:
        return ii, jj, kk, 0.5, False
    return ii, jj, kk, 1.0, True


@njit(cache=True, parallel=True)
def strain_rate_squared(u0, u1, u2, U, blocked, h, bc, out):
    """G/ν_t = 2 S_ij S_ij at the cell centres, 1/s².

    Normal rates from the face velocities; shear rates ∂U_c/∂x_a by central
    differences of the cell-centred velocity, one-sided where a side has no
    point (a wall or a solid cell holds 0 half a cell away, the outlet is
    zero-gradient).
    """
    n0, n1, n2 = blocked.shape
    for i0 in prange(n0):
        i = np.int64(i0)  # prange indices are unsigned; keep index arithmetic signed
        g = np.zeros((3, 3))  # g[c, a] = ∂U_c/∂x_a
        for j in range(n1):
            for k in range(n2):
                if blocked[i, j, k]:
                    out[i, j, k] = 0.0
                    continue
                ip = i + 1 if i + 1 < u0.shape[0] else 0  # a periodic axis has as many faces as cells
                jp = j + 1 if j + 1 < u1.shape[1] else 0
                kp = k + 1 if k + 1 < u2.shape[2] else 0
                gxx = (u0[ip, j, k] - u0[i, j, k]) / h[0]
                gyy = (u1[i, jp, k] - u1[i, j, k]) / h[1]
                gzz = (u2[i, j, kp] - u2[i, j, k]) / h[2]
                for a in range(3):
                    if bc[a, 0] == PERIODIC and blocked.shape[a] == 1:
                        for c in range(3):
                            g[c, a] = 0.0
                        continue
                    il, jl, kl, dl, fl = _beside(blocked, i, j, k, a, 0, bc[a, 0])
                    ih, jh, kh, dh, fh = _beside(blocked, i, j, k, a, 1, bc[a, 1])
                    for c in range(3):
                        if c == a:
                            continue
                        vl = U[il, jl, kl, c] if fl else 0.0
                        vh = U[ih, jh, kh, c] if fh else 0.0
                        uc = U[i, j, k, c]
                        if dl > 0.0 and dh > 0.0:
                            d = (vh - vl) / (dl + dh)
                        elif dl > 0.0:
                            d = (uc - vl) / dl
                        elif dh > 0.0:
                            d = (vh - uc) / dh
                        else:
                            d = 0.0
                        g[c, a] = d / h[a]
                out[i, j, k] = (2.0 * (gxx * gxx + gyy * gyy + gzz * gzz)
                                + (g[0, 1] + g[1, 0]) ** 2 + (g[0, 2] + g[2, 0]) ** 2 + (g[1, 2] + g[2, 1]) ** 2)


@njit(cache=True, parallel=True)
def wall_functions(U, k, walls, h, nu, G, eps_w, is_wall):
    """Standard wall functions (as OpenFOAM's epsilonWallFunction, averaged over a cell's walls).

    For each wall of a cell at distance y = h/2 with y* = Cμ^¼ √k y/ν:
    ε_w = Cμ^¾ k^{3/2}/(κ y) (y* > y*_lam) or 2 k ν / y² (viscous), and the
    production G_w = ν_w |U_t|/y · Cμ^¼ √k/(κ y) with ν_w the log-law wall
    viscosity and U_t the velocity tangential to that wall.
    """
    n0, n1, n2 = k.shape
    c25 = C_MU**0.25
    c75 = C_MU**0.75
    for i in prange(n0):
        for j in range(n1):
            for kk in range(n2):
                nw = 0
                for d in range(6):
                    if walls[i, j, kk, d]:
                        nw += 1
                is_wall[i, j, kk] = nw > 0
                G[i, j, kk] = 0.0
                eps_w[i, j, kk] = 0.0
                if nw == 0:
                    continue
                kc = max(k[i, j, kk], 0.0)
                w = 1.0 / nw
                for d in range(6):
                    if not walls[i, j, kk, d]:
                        continue
                    a = d // 2
                    y = 0.5 * h[a]
                    ut2 = 0.0
                    for c in range(3):
                        if c != a:
                            ut2 += U[i, j, kk, c] ** 2
                    ys = c25 * math.sqrt(kc) * y / nu
                    if ys > Y_LAM:
                        eps_w[i, j, kk] += w * c75 * kc**1.5 / (KAPPA * y)
                    else:
                        eps_w[i, j, kk] += w * 2.0 * kc * nu / (y * y)
                    nuw = _wall_nu(kc, y, nu, True)
                    G[i, j, kk] += w * nuw * math.sqrt(ut2) / y * c25 * math.sqrt(kc) / (KAPPA * y)
