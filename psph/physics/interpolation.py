"""First-order consistent SPH interpolation at a point from the fluid around it (Liu & Liu 2006).

At a point x_0, over the fluid particles j within the support 2h, with d_j = x_j - x_0, V_j = m_j / rho_j
and grad_0 W_0j = f_j d_j:
    [phi_0, grad phi_0] = A^-1 [sum_j V_j phi_j W_0j, sum_j V_j phi_j grad_0 W_0j],
    A = [[sum V_j W, sum V_j d_j^T W], [sum V_j grad W, sum V_j grad W d_j^T]].
It reproduces a field linear in space exactly, also where the support is cut by a wall or the free
surface, which a plain kernel sum does not. A is dimensionless, about the identity for a full support;
where its determinant is below DET_MIN (few fluid neighbours, e.g. a corner) the Shepard average
sum V phi W / sum V W is used instead. The density comes from the masses (phi_j V_j = m_j).

The mDBC walls use it at their ghost nodes (psph.physics.walls), the probes at their points
(`point_sampler`). Sums run over the merged canonical order of the neighbourhood (psph.assemble), so a
point evaluated on any rank gives the same bits.
"""

from __future__ import annotations

import functools

import numpy as np
from llvmlite import ir as llir
from numba import carray, njit, prange, types
from numba.extending import intrinsic

from psph.kernels import kernel_f, kernel_w
from psph.neighbours import MAX_ROWS, neighbour_rows
from psph.physics.fluid import (LANES, N_LANES, P_AD, P_H, U, fluid_like, lane_start, lane_window, same_side,
                                stack_values)

DET_MIN = 1e-3  # relative determinant below which the corrected interpolation is not trusted
# the columns a point_sampler writes per point, in this order, before the interpolated rows of its `fields`
COLOUR, DENSITY = 0, 1


@njit(cache=True, error_model="numpy")
def solve_small(a, b):
    """Gaussian elimination with partial pivoting, a (n, n) and right-hand sides b (n, k), both overwritten
    (a by its triangular factor, b by the solutions); returns False if a is singular."""
    n = b.shape[0]
    nrhs = b.shape[1]
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(a[r, col]) > abs(a[piv, col]):
                piv = r
        if abs(a[piv, col]) < 1e-300:
            return False
        if piv != col:
            for k in range(n):
                a[col, k], a[piv, k] = a[piv, k], a[col, k]
            for k in range(nrhs):
                b[col, k], b[piv, k] = b[piv, k], b[col, k]
        for r in range(col + 1, n):
            f = a[r, col] / a[col, col]
            for k in range(col, n):
                a[r, k] -= f * a[col, k]
            for k in range(nrhs):
                b[r, k] -= f * b[col, k]
    for r in range(n - 1, -1, -1):
        for c in range(nrhs):
            s = b[r, c]
            for k in range(r + 1, n):
                s -= a[r, k] * b[k, c]
            b[r, c] = s / a[r, r]
    return True


def quadratic_terms(dim: int) -> int:
    """Coefficients of a quadratic in dim variables: value, gradient, the upper triangle of the Hessian."""
    return 1 + dim + dim * (dim + 1) // 2


@njit(inline="always", cache=True, error_model="numpy")
def quadratic_basis(d, inv_h, basis):
    """[1, d/h, (d_a d_c / h^2) for a <= c]: scaled by h so the fit's matrix is of order one."""
    dim = d.shape[0]
    basis[0] = 1.0
    for a in range(dim):
        basis[1 + a] = d[a] * inv_h
    m = 1 + dim
    for a in range(dim):
        for c in range(a, dim):
            basis[m] = d[a] * d[c] * inv_h * inv_h
            m += 1


@njit(inline="always", cache=True, error_model="numpy")
def add_to_fit(matq, basis, weight):
    """matq += weight basis basis^T, upper triangle (the fit's normal matrix)."""
    for p in range(basis.shape[0]):
        for q in range(p, basis.shape[0]):
            matq[p, q] += weight * basis[p] * basis[q]


# Candidates go through fluid_moments N_LANES at a time, as through the pair kernel (psph.physics.fluid): a
# vectorised loop computes each lane's offset, mask, kernel values and volume into a stack lane buffer; then the
# lanes kept (fluid, within the support) add their terms to the sums one by one in candidate order, with the
# products and order of a scalar loop over the candidates: the same bits, on any number of ranks. (Out of the
# ~770 candidates of a 3D point, ~250 are kept: summing the masked lanes' zeros too, as the pair kernel does,
# would triple the adds.) A kept lane's terms are (dim + 1)-vectors, each added as one vector operation
# (_add_product) to a row of a stack accumulator that the optimiser keeps in vector registers through the loop
# (A by rows, rhs by columns); the sums are written to mat and rhs at the end. (As scalar sums, ~32 of them in
# 3D, they did not fit in the registers and the kept lanes cost twice as much.)
L_KEEP, L_ID, L_W, L_VW, L_VF, L_MW, L_MF, L_VOL, L_D = range(9)  # rows of the lane buffer; L_D: d_j, dim rows
MAX_TERMS = 16  # values of the largest small per-point array: A in 3D, (dim + 1)^2
MAX_FIT = quadratic_terms(3) * (quadratic_terms(3) + 3)  # the 3D quadratic fit's matrix and 3 right-hand sides
_stack_lanes = stack_values((L_D + 3) * N_LANES)
_stack_rows = stack_values(MAX_ROWS * 2)
_stack_small = stack_values(MAX_TERMS)
MAX_FIELDS = 4  # most fields a fluid_moments interpolates (its accumulators' size)
N_ACC = 4  # the accumulators' row length: 1 + dim, 2D's padded
_stack_acc = stack_values((4 + 1 + MAX_FIELDS) * N_ACC)
_stack_fit = stack_values(MAX_FIT)


@njit(inline="always", cache=True, error_model="numpy")
def small_array(shape):
    """An uninitialised float64 array of `shape` (at most MAX_TERMS values) on the stack, one per call site:
    no heap allocation per point."""
    return carray(_stack_small(0.0), shape)


@njit(inline="always", cache=True, error_model="numpy")
def fit_array(shape):
    """As small_array, for the quadratic fit's arrays (at most MAX_FIT values)."""
    return carray(_stack_fit(0.0), shape)


@njit(inline="always", cache=True, error_model="numpy")
def _lane_terms(lane, l, j, dim, kern, buffers, films, side, side0, x0, X, rho, mass, kind, h, a_d, s2, in_row):
    """Lane l of the lane buffer for candidate j: d_j, whether it is kept (in_row, fluid, within the
    support, with `films` on the side of the film labelled side0), W, V_j W, V_j f, m_j W, m_j f and V_j, with
    grad_0 W_0j = f d_j."""
    r2 = 0.0
    for a in range(dim):
        da = X[a, j] - x0[a]
        lane[L_D + a, l] = da
        r2 += da * da
    keep = in_row & (r2 < s2) & fluid_like(kind[j], buffers)
    if films:
        keep = keep & same_side(side[j], side0, True)   # side0: a wall's ghost node
    q = np.sqrt(r2) / h
    w = kernel_w(kern, q, a_d)
    f = -kernel_f(kern, q, a_d, h)  # grad_0 W(x_0 - x_j) = f * (x_j - x_0)
    vol = mass[j] / rho[j]
    lane[L_KEEP, l] = 1.0 if keep else 0.0
    lane[L_W, l] = w
    lane[L_VW, l] = vol * w
    lane[L_VF, l] = vol * f
    lane[L_MW, l] = mass[j] * w
    lane[L_MF, l] = mass[j] * f
    lane[L_VOL, l] = vol


@intrinsic
def _add_product(typingctx, acc, i, a, b):
    """acc[i:i + len(a)] += a * b, element by element, a and b tuples of floats of one length, acc a pointer (a
    stack_values buffer): one vector multiply and add (no fused multiply-add: the bits of a scalar loop's)."""
    if not (isinstance(a, types.UniTuple) and a == b and a.dtype == types.float64):
        return None
    n = len(a)

    def codegen(context, builder, sig, args):
        ptr, start, x, y = args
        vector = llir.VectorType(llir.DoubleType(), n)
        vx = vy = llir.Constant(vector, None)
        for k in range(n):
            vx = builder.insert_element(vx, builder.extract_value(x, k), llir.Constant(llir.IntType(32), k))
            vy = builder.insert_element(vy, builder.extract_value(y, k), llir.Constant(llir.IntType(32), k))
        where = builder.bitcast(builder.gep(ptr, [start]), vector.as_pointer())
        builder.store(builder.fadd(builder.load(where, align=8), builder.fmul(vx, vy)), where, align=8)
        return context.get_dummy_value()
    return types.void(acc, i, a, b), codegen


@njit(inline="always", cache=True, error_model="numpy")
def _add_lane(lane, l, j, dim, n_fields, quadratic, fields, inv_h, acc, matq, rhsq, basis):
    """Add the candidate j of lane l (a kept one) to the accumulators (acc: A by rows, then rhs by columns, each
    N_ACC wide) and, with `quadratic`, to the fit. With e = [1, d_j], each row or column is one small vector
    operation: A's row 0 += (V_j e) W, row 1 + a += u_a e (u = [V_j W, V_j f d_j]), rhs's column 0 += [m_j W,
    m_j f, ...] e (= [m_j W, m_j f d_j]), column 1 + c += u phi_c."""
    vol, w, vf, mf, vw, mw = lane[L_VOL, l], lane[L_W, l], lane[L_VF, l], lane[L_MF, l], lane[L_VW, l], lane[L_MW, l]
    dx, dy = lane[L_D, l], lane[L_D + 1, l]
    dz = lane[L_D + 2, l] if dim == 3 else 0.0
    e = (1.0, dx, dy, dz)
    u = (vw, vf * dx, vf * dy, vf * dz)
    _add_product(acc, 0, (vol, vol * dx, vol * dy, vol * dz), (w, w, w, w))
    _add_product(acc, N_ACC, (u[1], u[1], u[1], u[1]), e)
    _add_product(acc, 2 * N_ACC, (u[2], u[2], u[2], u[2]), e)
    if dim == 3:
        _add_product(acc, 3 * N_ACC, (u[3], u[3], u[3], u[3]), e)
    _add_product(acc, (dim + 1) * N_ACC, (mw, mf, mf, mf), e)
    for c in range(n_fields):
        phi = fields[c, j]
        _add_product(acc, (dim + 2 + c) * N_ACC, u, (phi, phi, phi, phi))
    if quadratic:
        quadratic_basis(lane[L_D:L_D + dim, l], inv_h, basis)
        add_to_fit(matq, basis, vw)
        for p in range(matq.shape[0]):
            for c in range(rhsq.shape[1]):
                rhsq[p, c] += vw * basis[p] * fields[c, j]


@njit(inline="always", cache=True, error_model="numpy")
def fluid_moments(dim, n_fields, kern, quadratic, buffers, films, side, side0, x0, X, fields, rho, mass, kind, origin,
                  cell, ncell, cell_start, h, a_d, mat, rhs, matq, rhsq):
    """Set A (mat, (dim + 1)^2) and the right-hand sides rhs from the fluid particles within 2h of x0: column 0
    the masses (for the density), column 1 + c the volume-weighted row fields[c] (of n_fields rows (k, n) of the
    merged arrays; X (dim, n)); with `buffers`, inlet and outlet buffer particles count as fluid. With
    `films`, only the fluid on the side side0 of a film (psph.coupling.films; side: the merged particles' labels). With
    `quadratic`, also the weighted least-squares quadratic fit (weights V_j W_0j) of the first rhsq.shape[1] rows
    of `fields`: matq (quadratic_terms(dim) square, its upper triangle) and rhsq.

    dim, n_fields, kern (the kernel), quadratic, buffers and films are meant to be constants of the calling kernel (a
    closure's variables): inlined, this function's branches then fold and its loops unroll. (Returning a closure of them
    instead would keep numba from caching the kernels that call it.)"""
    n = X.shape[1]
    support = 2.0 * h
    s2 = support * support
    inv_h = 1.0 / h
    acc_at = _stack_acc(0.0)
    acc = carray(acc_at, (dim + 2 + n_fields, N_ACC))  # A by rows, then rhs by columns
    acc[:] = 0.0
    if quadratic:
        matq[:] = 0.0
        rhsq[:] = 0.0
    basis = small_array((matq.shape[0],))
    lane = carray(_stack_lanes(0.0), (L_D + 3, N_LANES))
    for l in range(LANES):
        lane[L_ID, l] = float(l)  # lane numbers as floats, for lane_window's bounds
    rows = carray(_stack_rows(0), (MAX_ROWS, 2))
    n_rows = neighbour_rows(x0, origin, cell, ncell, support, cell_start, rows)
    for k in range(n_rows):
        lo, hi = U(rows[k, 0]), U(rows[k, 1])
        if n < N_LANES:  # fewer particles than lanes: one candidate at a time
            for j in range(lo, hi):
                _lane_terms(lane, 0, j, dim, kern, buffers, films, side, side0, x0, X, rho, mass, kind, h, a_d, s2,
                            True)
                if lane[L_KEEP, 0] > 0.0:
                    _add_lane(lane, 0, j, dim, n_fields, quadratic, fields, inv_h, acc_at, matq, rhsq, basis)
            continue
        for b0 in range(lo, hi, LANES):
            j0 = lane_start(b0, U(n))
            first, last = lane_window(b0, hi, j0, np.float64)
            for l in range(LANES):  # vectorised: every lane computes, the mask says which to add
                in_row = (lane[L_ID, l] >= first) & (lane[L_ID, l] < last)
                _lane_terms(lane, l, j0 + l, dim, kern, buffers, films, side, side0, x0, X, rho, mass, kind, h, a_d,
                            s2, in_row)
            # unrolled: a branch per lane was measured faster than adding a masked lane's zeros, or than a
            # list of the kept lanes (whose lane numbers the loads then wait for)
            for l in range(LANES):
                if lane[L_KEEP, l] > 0.0:
                    _add_lane(lane, l, j0 + l, dim, n_fields, quadratic, fields, inv_h, acc_at, matq, rhsq, basis)
    for r in range(dim + 1):
        for c in range(dim + 1):
            mat[r, c] = acc[r, c]
        for c in range(n_fields + 1):
            rhs[r, c] = acc[dim + 1 + c, r]


@njit(inline="always", cache=True, error_model="numpy")
def solve_first_order(mat, rhs):
    """Solve A [phi, grad phi] = rhs in place; False (rhs then unusable) where A's determinant is below
    DET_MIN: the fluid around the point does not pin down a gradient, and the Shepard average is to be used."""
    ok = solve_small(mat, rhs)
    if ok:
        det = 1.0
        for a in range(mat.shape[0]):
            det *= mat[a, a]
        ok = abs(det) > DET_MIN
    return ok


@functools.lru_cache(maxsize=None)
def point_sampler(dim: int, n_fields: int, kern: int):
    """sample(points, X, fields, rho, mass, kind, origin, cell, ncell, cell_start, prm, out), for kernel `kern`:
    at each point (rows of points, (m, dim)) out[i] = [colour, density, the n_fields rows of `fields`], the
    colour sum_j V_j W (the Shepard sum: about 1 inside the fluid, 1/2 on a flat free surface or wall face)
    and the rest interpolated to first order (the module docstring), all over fluid particles only; NaN but
    the colour (0) where no fluid is in reach."""
    if n_fields > MAX_FIELDS:
        raise ValueError(f"point_sampler: at most {MAX_FIELDS} fields, not {n_fields}")

    @njit(parallel=True, cache=True, error_model="numpy")
    def sample(points, X, fields, rho, mass, kind, origin, cell, ncell, cell_start, prm, out):
        h = prm[P_H]
        a_d = prm[P_AD]
        for i in prange(points.shape[0]):
            x0 = small_array((dim,))
            for a in range(dim):
                x0[a] = points[i, a]
            mat = small_array((dim + 1, dim + 1))
            rhs = np.empty((dim + 1, n_fields + 1))  # (any number of fields: not a small array)
            no_fit = small_array((1, 1))
            fluid_moments(dim, n_fields, kern, False, False, False, rho, 0.0, x0, X, fields, rho, mass, kind, origin,
                          cell, ncell, cell_start, h, a_d, mat, rhs, no_fit, no_fit)
            shepard = mat[0, 0]
            out[i, COLOUR] = shepard
            if shepard <= 0.0:
                for c in range(n_fields + 1):
                    out[i, DENSITY + c] = np.nan
                continue
            for c in range(n_fields + 1):
                out[i, DENSITY + c] = rhs[0, c] / shepard
            if solve_first_order(mat, rhs):
                for c in range(n_fields + 1):
                    out[i, DENSITY + c] = rhs[0, c]

    return sample
