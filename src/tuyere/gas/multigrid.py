"""Compiled CG with an algebraic-multigrid V-cycle, for the gas's pressure equation.

PyAMG builds the hierarchy (Ruge–Stüben coarsening, classical interpolation
P, restriction R = Pᵀ, Galerkin coarse matrices R A P); `AMGConjugateGradient`
holds its levels in numba typed lists and runs the preconditioned CG, V-cycles
included, in one compiled call. It does what SciPy's ``cg`` preconditioned by
PyAMG's ``aspreconditioner()`` does, operation for operation, for the cycle the
gas uses: one forward Gauss–Seidel sweep on the way down, one backward sweep on
the way up, the pseudo-inverse on the coarsest level. The iterates agree to
round-off (the dot products sum in another order; PyAMG's kernels are
otherwise repeated term by term). What it saves is the Python between the
compiled kernels (a V-cycle over the gas's 6 levels was ~35 calls into C++
and as many NumPy temporaries) and SciPy's CG around it: on the paper-slot
pressure matrix one V-cycle takes 2.0 ms instead of 2.8 ms, the whole solve
0.7 of the time (docs/gas.md); the rest is arithmetic.

Every sum runs serially in a fixed order (a matrix-vector product runs its rows
in parallel, each row's sum serial), so the answer is the same at any thread
count.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.linalg
from numba import njit
from numba.typed import List

from tuyere.gas.linear import ADD, RESIDUAL, SET, _dot, _u, product


@njit(cache=True)
def _gauss_seidel(M, x, b, forward):
    """One Gauss–Seidel sweep, x_i = (b_i - Σ_{j≠i} a_ij x_j) / a_ii row after row (rows with a_ii = 0 kept)."""
    indptr, indices, data = M
    n = b.shape[0]
    for k in range(n):
        i = k if forward else n - 1 - k
        s = 0.0
        diag = 0.0
        for p in range(_u(indptr[i]), _u(indptr[i + 1])):
            j = indices[p]
            if j == i:
                diag = data[p]
            else:
                s += data[p] * x[_u(j)]
        if diag != 0.0:
            x[i] = (b[i] - s) / diag


@njit(cache=True)
def vcycle(A, R, P, coarse_inverse, x, b, r):
    """One V-cycle from zero for A[0] x[0] = b[0]: x[0] on return.

    ``A``: typed list of the L levels' CSR triples; ``R``, ``P``: the L - 1
    restrictions and prolongations; ``coarse_inverse``: the dense inverse of
    A[L-1]; ``x``, ``b``, ``r``: one vector per level (b[0] the right-hand
    side; the rest is work space).
    """
    L = len(A)
    for lv in range(L - 1):  # down: pre-smooth, restrict the residual
        x[lv][:] = 0.0
        _gauss_seidel(A[lv], x[lv], b[lv], True)
        product(A[lv], x[lv], b[lv], r[lv], RESIDUAL)
        product(R[lv], r[lv], b[lv + 1], b[lv + 1], SET)
    bc, xc = b[L - 1], x[L - 1]
    for i in range(xc.shape[0]):  # the coarsest level
        s = 0.0
        for j in range(bc.shape[0]):
            s += coarse_inverse[i, j] * bc[j]
        xc[i] = s
    for lv in range(L - 2, -1, -1):  # up: add the coarse correction, post-smooth
        product(P[lv], x[lv + 1], x[lv], x[lv], ADD)
        _gauss_seidel(A[lv], x[lv], b[lv], False)


@njit(cache=True)
def amg_cg(A, R, P, coarse_inverse, x_work, b_work, r_work, b, x, rtol, maxiter):
    """Preconditioned CG on A[0] x = b, in place from the guess ``x``; returns (iterations, converged).

    SciPy's ``cg``, step for step: it stops before iteration k when the
    recursively updated residual has ``||r_k|| < rtol ||b||``; b = 0 gives x = 0.
    The preconditioner is `vcycle`, whose level-0 vectors are ``x_work[0]``
    and ``b_work[0]``.
    """
    n = b.shape[0]
    bnorm = math.sqrt(_dot(b, b))
    if bnorm == 0.0:
        x[:] = 0.0
        return 0, True
    tol = rtol * bnorm
    r, z = b_work[0], x_work[0]  # the cycle's right-hand side is the residual; its answer z = M r
    product(A[0], x, b, r, RESIDUAL)
    p = np.empty(n)
    q = np.empty(n)
    rho_prev = 1.0
    for it in range(maxiter):
        if math.sqrt(_dot(r, r)) < tol:
            return it, True
        vcycle(A, R, P, coarse_inverse, x_work, b_work, r_work)
        rho = _dot(r, z)
        if it > 0:
            beta = rho / rho_prev
            for i in range(n):
                p[i] = beta * p[i] + z[i]
        else:
            p[:] = z
        product(A[0], p, p, q, SET)
        alpha = rho / _dot(p, q)
        for i in range(n):
            x[i] += alpha * p[i]
            r[i] -= alpha * q[i]
        rho_prev = rho
    return maxiter, False


class AMGConjugateGradient:
    """CG preconditioned by one V-cycle of a PyAMG hierarchy, compiled (`amg_cg`).

    Parameters
    ----------
    ml : pyamg.MultilevelSolver
        CSR levels; its smoothers and coarse solver are not read: the cycle
        is one forward Gauss–Seidel sweep before the coarse correction and one
        backward sweep after, and the coarsest level is solved by its
        pseudo-inverse (``scipy.linalg.pinv``, PyAMG's default). A hierarchy
        of one level is the pseudo-inverse alone, as in PyAMG.
    A : scipy.sparse.csr_matrix, optional
        The finest level's matrix (default ``ml.levels[0].A``), the pattern of
        that level. Its values are held, not copied, so that a later in-place
        change of ``A.data`` is what the next `solve` sees (as PyAMG's
        levels[0].A), while the coarse levels stay those of the build.
    """

    def __init__(self, ml, A=None):
        levels = ml.levels
        A = levels[0].A if A is None else A
        if A.data.dtype != np.float64 or not A.data.flags.c_contiguous:
            raise ValueError("the finest matrix must hold contiguous float64 values")
        idx = A.indices.dtype

        def triple(M):  # copies, so that every level has the type of level 0
            M = M.tocsr()
            return np.array(M.indptr, idx), np.array(M.indices, idx), np.array(M.data, np.float64)

        self.A = A
        level0 = (np.ascontiguousarray(A.indptr, idx), A.indices, A.data)  # A.data itself, not a copy
        kind = numba.typeof(level0)
        self._A, self._R, self._P = List.empty_list(kind), List.empty_list(kind), List.empty_list(kind)
        self._A.append(level0)
        for lv in levels[1:]:
            self._A.append(triple(lv.A))
        for lv in levels[:-1]:
            self._R.append(triple(lv.R))
            self._P.append(triple(lv.P))
        self._coarse = np.ascontiguousarray(scipy.linalg.pinv(levels[-1].A.toarray()))
        self._x, self._b, self._r = List(), List(), List()
        for lv in levels:
            for work in (self._x, self._b, self._r):
                work.append(np.zeros(lv.A.shape[0]))

    def precondition(self, r):
        """z = one V-cycle from zero for A z = r (what PyAMG's ``aspreconditioner().matvec(r)`` gives)."""
        self._b[0][:] = r
        vcycle(self._A, self._R, self._P, self._coarse, self._x, self._b, self._r)
        return self._x[0].copy()

    def solve(self, b, x0, rtol, maxiter):
        """CG from ``x0`` until ``||r|| < rtol ||b||`` (`amg_cg`); returns (x, iterations, converged)."""
        x = np.array(x0, dtype=float, copy=True)
        it, ok = amg_cg(self._A, self._R, self._P, self._coarse, self._x, self._b, self._r,
                        np.ascontiguousarray(b, dtype=float), x, rtol, maxiter)
        return x, it, ok
