"""Compiled Krylov solver for the gas's non-symmetric systems (momentum, k, ε_t).

Jacobi-preconditioned BiCGSTAB (van der Vorst 1992) on a CSR matrix, one
numba function from residual to answer: the systems are diagonally dominant
(backward Euler, implicit upwind, implicit drag) and converge in a few to a
few tens of iterations, so a Python-level solver (SciPy's GMRES) spent most
of its time in call overhead and Arnoldi bookkeeping, not in arithmetic.

Two tests of convergence, on the residual r = b - A x:

- in norm (momentum): ``||r||_2 <= rtol ||b||_2``;
- cell by cell, for a positive field (k, ε_t): ``|r_i| / a_ii <= rtol max(x_i, floor)``
  in every cell, i.e. the Jacobi correction of each cell is at most ``rtol``
  of the cell's own value. For an M-matrix (a_ii > 0, a_ij <= 0) with b >= 0,
  which upwind advection, diffusion, the time term and implicit sinks give,
  the error then obeys |x_i - x*_i| <= rtol κ x_i with κ = max_j a_jj x_j / b_j
  (A⁻¹ D x <= κ x; docs/gas.md), whatever the field's range of values.

The CSR products (`product`, `residual`, `row_sums`) serve the solver's glue
and the pressure's V-cycle (`tuyere.gas.multigrid`) too.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


#: matrices with more rows than this multiply in parallel. Below, a product takes under ~0.5 ms and
#: the threads cost more than they save: on the paper-slot grid (32 000 rows) the bench ran 10-25 %
#: faster with serial products on the project's 2 shared cores (docs/gas.md), where a parallel
#: region waits for a core another job holds; larger grids split their products
PARALLEL_ROWS = 100_000
#: what `product` writes: y = M x, y += M x, y = base - M x. NumPy integers, not Python ones: in
#: compiled code a Python int is a literal type, and each mode compiled the products once more
SET, ADD, RESIDUAL = np.int64(0), np.int64(1), np.int64(2)


@njit(cache=True, inline="always")
def _u(i):
    """An index as unsigned: numba then skips the wrap-around test of negative indices (2x on a product)."""
    return np.uint64(i)


@njit(cache=True, inline="always")
def _row(indptr, indices, data, x, base, y, i, mode):
    s = 0.0
    for p in range(_u(indptr[i]), _u(indptr[i + 1])):
        s += data[p] * x[_u(indices[p])]
    if mode == SET:
        y[i] = s
    elif mode == ADD:
        y[i] += s
    else:
        y[i] = base[i] - s


@njit(cache=True, parallel=True)
def _product_parallel(indptr, indices, data, x, base, y, mode):
    for i in prange(y.shape[0]):
        _row(indptr, indices, data, x, base, y, i, mode)


@njit(cache=True)
def _product_serial(indptr, indices, data, x, base, y, mode):
    for i in range(y.shape[0]):
        _row(indptr, indices, data, x, base, y, i, mode)


@njit(cache=True)
def product(M, x, base, y, mode):
    """y = M x (SET), y += M x (ADD) or y = base - M x (RESIDUAL), for M a CSR triple (indptr, indices, data).

    Each row sums from zero in the order of its entries, as SciPy's ``M @ x``
    (so ``b - M @ x`` is the RESIDUAL to the bit); rows run in parallel above
    `PARALLEL_ROWS`, the same sums at any thread count.
    """
    if y.shape[0] > PARALLEL_ROWS:
        _product_parallel(M[0], M[1], M[2], x, base, y, mode)
    else:
        _product_serial(M[0], M[1], M[2], x, base, y, mode)


@njit(cache=True, parallel=True)
def _row_sums(indptr, data, out):
    for i in prange(out.shape[0]):
        s = 0.0
        for p in range(_u(indptr[i]), _u(indptr[i + 1])):
            s += data[p]
        out[i] = s


@njit(cache=True, parallel=True)
def _inverse_diagonal(indptr, indices, data, dinv):
    """dinv_i = 1 / a_ii (inf where the row has no diagonal entry)."""
    for i in prange(dinv.shape[0]):
        d = 0.0
        for p in range(_u(indptr[i]), _u(indptr[i + 1])):
            if indices[p] == i:
                d += data[p]
        dinv[i] = 1.0 / d if d != 0.0 else math.inf


@njit(cache=True)
def _dot(a, b):  # serial: the same sum at any thread count
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


@njit(cache=True)
def _converged(r, x, dinv, tol, pointwise, floor):
    """``||r|| <= tol``, or with ``pointwise`` ``|r_i dinv_i| <= tol max(x_i, floor)`` for all i (NaN fails)."""
    if not pointwise:
        return math.sqrt(_dot(r, r)) <= tol
    for i in range(r.shape[0]):
        if not abs(r[i] * dinv[i]) <= tol * max(x[i], floor):
            return False
    return True


@njit(cache=True)
def bicgstab(indptr, indices, data, b, x, rtol, maxiter, pointwise=False, floor=0.0):
    """Solve A x = b in place from the guess ``x``; returns (iterations, converged).

    Preconditioned by 1 / diag(A) (Jacobi). Stops when
    ``||b - A x|| <= rtol ||b||`` (with ``pointwise``: when
    ``|b - A x|_i / a_ii <= rtol max(x_i, floor)`` in every cell), or after
    ``maxiter`` iterations, or on a breakdown (ρ = 0 or ω = 0), the last two
    reported as not converged.
    """
    n = b.shape[0]
    bnorm = math.sqrt(_dot(b, b))
    if bnorm == 0.0:
        x[:] = 0.0
        return 0, True
    tol = rtol if pointwise else rtol * bnorm
    M = (indptr, indices, data)
    r = np.empty(n)
    product(M, x, b, r, RESIDUAL)
    dinv = np.empty(n)
    if pointwise:
        _inverse_diagonal(indptr, indices, data, dinv)
    if _converged(r, x, dinv, tol, pointwise, floor):
        return 0, True  # the guess (the last step's field) is often good enough already
    if not pointwise:
        _inverse_diagonal(indptr, indices, data, dinv)
    r0 = r.copy()
    p = np.zeros(n)
    v = np.zeros(n)
    y = np.empty(n)
    z = np.empty(n)
    s = np.empty(n)
    t = np.empty(n)
    rho, alpha, omega = 1.0, 1.0, 1.0
    for it in range(1, maxiter + 1):
        rho_new = _dot(r0, r)
        if rho_new == 0.0 or omega == 0.0:
            return it - 1, False
        beta = (rho_new / rho) * (alpha / omega)
        for i in range(n):
            p[i] = r[i] + beta * (p[i] - omega * v[i])
            y[i] = dinv[i] * p[i]
        product(M, y, v, v, SET)
        rv = _dot(r0, v)
        if rv == 0.0:
            return it - 1, False
        alpha = rho_new / rv
        for i in range(n):
            x[i] += alpha * y[i]
            s[i] = r[i] - alpha * v[i]
        if _converged(s, x, dinv, tol, pointwise, floor):
            return it, True
        for i in range(n):
            z[i] = dinv[i] * s[i]
        product(M, z, t, t, SET)
        tt = _dot(t, t)
        omega = _dot(t, s) / tt if tt > 0.0 else 0.0
        for i in range(n):
            x[i] += omega * z[i]
            r[i] = s[i] - omega * t[i]
        if _converged(r, x, dinv, tol, pointwise, floor):
            return it, True
        rho = rho_new
    return maxiter, False


def solve(A, b, x0, rtol, maxiter=500, *, floor=None):
    """BiCGSTAB of the CSR matrix ``A`` from ``x0``; returns (x, iterations, converged).

    Converged in norm, or, given ``floor``, cell by cell for a positive field
    (values below ``floor`` judged as ``floor``): see the module docstring.
    """
    x = np.array(x0, dtype=float, copy=True)
    pointwise = floor is not None
    it, ok = bicgstab(A.indptr, A.indices, A.data, np.ascontiguousarray(b, dtype=float), x, rtol, maxiter,
                      pointwise, float(floor) if pointwise else 0.0)
    return x, it, ok


def residual(A, x, b):
    """b - A x for the CSR matrix ``A`` (SciPy's ``b - A @ x`` to the bit, without the temporary)."""
    r = np.empty(A.shape[0])
    product((A.indptr, A.indices, A.data), np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(b, dtype=float),
            r, RESIDUAL)
    return r


def row_sums(A):
    """Σ_j a_ij of each row of the CSR matrix ``A`` (SciPy's ``A @ ones`` to the bit)."""
    out = np.empty(A.shape[0])
    _row_sums(A.indptr, A.data, out)
    return out
