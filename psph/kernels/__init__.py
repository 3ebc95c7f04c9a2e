"""Smoothing kernels, as njit functions of q = r / h (the caller takes the square root of r^2 once per pair).

Both kernels have support 2h. `kernel_f` returns F with grad_i W_ij = F(q) * (x_i - x_j), so
a pair term needs no division by r. Kernel ids are plain integers so jitted closures can capture
them as compile-time constants. `kernel_functions` gives the same functions computing in float32.
"""

import functools
import math

import numpy as np
from numba import njit

WENDLAND = 0
CUBIC = 1
KERNELS = {"wendland": WENDLAND, "cubic": CUBIC}


def normalisation(kernel: int, dim: int, h: float) -> float:
    """a_D: Wendland C2 7/(4 pi h^2) (2D), 21/(16 pi h^3) (3D); cubic 10/(7 pi h^2), 1/(pi h^3)."""
    if kernel == WENDLAND:
        return 7.0 / (4.0 * math.pi * h * h) if dim == 2 else 21.0 / (16.0 * math.pi * h ** 3)
    return 10.0 / (7.0 * math.pi * h * h) if dim == 2 else 1.0 / (math.pi * h ** 3)


@functools.lru_cache(maxsize=None)
def kernel_functions(float_type=np.float64):
    """(kernel_w, kernel_f) computing in `float_type`: their constants take that type, since numba would
    promote float32 arguments to float64 at the first float64 literal."""
    F = float_type
    one, half, two, quarter = F(1.0), F(0.5), F(2.0), F(0.25)

    @njit(inline="always", cache=True, error_model="numpy")
    def wendland_w(q, a_d):
        """W = a_D (1 - q/2)^4 (2q + 1), 0 <= q < 2 (Wendland 1995, quintic C2)."""
        t = one - half * q
        t2 = t * t
        return a_d * t2 * t2 * (two * q + one)

    @njit(inline="always", cache=True, error_model="numpy")
    def wendland_f(q, a_d, h):
        """grad W = -5 a_D / h^2 (1 - q/2)^3 x_ij."""
        t = one - half * q
        return F(-5.0) * a_d / (h * h) * t * t * t

    @njit(inline="always", cache=True, error_model="numpy")
    def cubic_w(q, a_d):
        """Monaghan & Lattanzio (1985) cubic B-spline, support 2h."""
        if q < one:
            return a_d * (one - F(1.5) * q * q + F(0.75) * q * q * q)
        t = two - q
        return a_d * quarter * t * t * t

    @njit(inline="always", cache=True, error_model="numpy")
    def cubic_f(q, a_d, h):
        """dW/dq / (h r): a_D (-3 + 2.25 q) / h^2 for q < 1, -0.75 a_D (2 - q)^2 / (h^2 q) beyond."""
        if q < one:
            return a_d * (F(-3.0) + F(2.25) * q) / (h * h)
        t = two - q
        return F(-0.75) * a_d * t * t / (h * h * q)

    @njit(inline="always", cache=True, error_model="numpy")
    def kernel_w(kernel, q, a_d):
        if kernel == WENDLAND:
            return wendland_w(q, a_d)
        return cubic_w(q, a_d)

    @njit(inline="always", cache=True, error_model="numpy")
    def kernel_f(kernel, q, a_d, h):
        if kernel == WENDLAND:
            return wendland_f(q, a_d, h)
        return cubic_f(q, a_d, h)

    return kernel_w, kernel_f


kernel_w, kernel_f = kernel_functions(np.float64)
kernel_w32, kernel_f32 = kernel_functions(np.float32)
