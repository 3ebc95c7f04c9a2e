"""The integrator's parallel element-wise kernels equal the numpy expressions they replace, bit for bit,
and let a NaN through to the time step and the guard as numpy's max does."""

import numpy as np
import pytest

from psph.integrate import _axpy, _corrector, _density_corrector, _density_into, _density_predictor, _fluid_maxima
from psph.particles import copy_of

RNG = np.random.default_rng(7)
N = 5003  # not a multiple of any chunk


@pytest.mark.parametrize("dim", [2, 3])
def test_axpy_and_corrector_equal_numpy(dim):
    vn, xn, acc = (RNG.normal(size=(N, dim)) for _ in range(3))
    dt = 1.3e-3
    vel, pos = np.zeros((N, dim)), np.zeros((N, dim))
    _corrector(vel, pos, vn, xn, acc, dt)
    assert np.array_equal(vel, vn + dt * acc) and np.array_equal(pos, xn + 0.5 * dt * (vn + (vn + dt * acc)))
    y = xn.copy()
    _axpy(y, 0.25, acc)
    assert np.array_equal(y, xn + 0.25 * acc)


def test_density_update_equals_numpy():
    kind = (RNG.uniform(size=N) < 0.3).astype(np.int8)
    fluid = kind == 0
    rho, new = RNG.uniform(990, 1010, N), RNG.uniform(990, 1010, N)
    for dbc in (True, False):
        expected = rho.copy()
        expected[fluid] = new[fluid]
        if dbc:
            expected[~fluid] = np.maximum(new[~fluid], 1000.0)
        got = rho.copy()
        _density_into(got, new, kind, dbc, 1000.0)
        assert np.array_equal(got, expected)


def test_fluid_maxima_equal_numpy_and_keep_nan():
    acc, signal = RNG.normal(size=(N, 3)), RNG.uniform(size=N)
    kind = (RNG.uniform(size=N) < 0.3).astype(np.int8)
    fluid = kind == 0
    a, s, count = _fluid_maxima(acc, signal, kind)
    assert a == np.sqrt((acc[fluid] ** 2).sum(axis=1)).max() and s == signal[fluid].max() and count == fluid.sum()
    acc[np.flatnonzero(fluid)[10], 1] = np.nan
    assert np.isnan(_fluid_maxima(acc, signal, kind)[0])
    assert _fluid_maxima(np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int8))[2] == 0


def test_density_predictor_and_corrector_equal_numpy():
    kind = (RNG.uniform(size=N) < 0.3).astype(np.int8)
    rho, rho_n, drho = RNG.uniform(990, 1010, N), RNG.uniform(990, 1010, N), RNG.normal(size=N) * 50
    dt = 1.7e-3
    for dbc in (True, False):
        for got_kernel, new in (
                (lambda r: _density_predictor(r, drho, dt, kind, dbc, 1000.0), rho + dt * drho),
                (lambda r: _density_corrector(r, rho_n, drho, dt, kind, dbc, 1000.0),
                 rho_n * (2.0 + dt * drho / rho) / (2.0 - dt * drho / rho))):
            expected = rho.copy()
            _density_into(expected, new, kind, dbc, 1000.0)
            got = rho.copy()
            got_kernel(got)
            assert np.array_equal(got, expected)


def test_copy_of_equals_numpy_copy():
    for a in (RNG.normal(size=(N, 3)), RNG.normal(size=N), np.zeros((0, 2))):
        b = copy_of(a)
        assert np.array_equal(a, b) and b is not a and b.dtype == a.dtype


def test_gather_equals_numpy_take_for_every_field_shape():
    from psph.particles import gather

    own, ghost = RNG.normal(size=(N, 3)), RNG.normal(size=(700, 3))
    index = RNG.permutation(N + 700)
    for o, g in ((own, ghost), (own[:, 0].copy(), ghost[:, 0].copy()), (own.astype(np.int8), ghost.astype(np.int8))):
        assert np.array_equal(gather(o, index, g), np.concatenate([o, g])[index])
    assert np.array_equal(gather(own, index[index < N]), own[index[index < N]])
    assert np.array_equal(copy_of(own.T), own.T)  # a non-contiguous field is copied, not lost
    rows = gather(own, index, ghost, transposed=True)  # the pair kernels' (d, n) layout
    assert rows.flags.c_contiguous and np.array_equal(rows, np.concatenate([own, ghost])[index].T)
    with pytest.raises(ValueError, match="needs an"):
        gather(own[:, 0].copy(), index[index < N], transposed=True)


def test_is_identity():
    from psph.particles import is_identity

    order = np.arange(N)
    assert is_identity(order) and is_identity(order[:0])
    order[[5, 6]] = order[[6, 5]]
    assert not is_identity(order)


def test_gather_into_checks_its_output():
    from psph.particles import gather

    own = RNG.normal(size=(10, 3))
    with pytest.raises(ValueError, match="needs float64"):
        gather(own, np.arange(5), out=np.empty((3, 3)))  # too short: the kernel would write past it
    with pytest.raises(ValueError):
        gather(own, np.arange(5), out=np.empty((5, 3), np.float32))
