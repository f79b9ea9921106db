"""A float32 tanh that vectorizes, for the learned actuator's hot loop (numba-compiled).

Why: per physics step the training env evaluates the actuator net for 256 robots x 12 joints,
two tanh layers of 3072 x 16. numpy and torch evaluate float32 tanh with scalar code on CPUs
without AVX-512 (the 2-core AVX2 machine: ~110-145 µs a layer, over half of the whole net);
this rational form compiles to AVX2 code: ~17 µs a layer. (A whole forward pass in numba was
tried too: 180 µs, slower than BLAS's matrix products plus this tanh.)

`rational_tanh` is tanh(x) ≈ x P(x²) / Q(x²) on |x| ≤ TANH_CLAMP (float32 tanh(±9) is ±1), with
P of degree 5 and Q of degree 4 in x²: a linearized least-squares fit with Loeb reweighting
(`fit_rational_tanh`, which made the constants below). Max error against float64 tanh when
evaluated in float32: 4e-7 (tests/actuator_net/test_net_kernel.py).

Numba options: `error_model="numpy"` (a division by zero gives inf instead of raising, which is
what lets the division vectorize) and full fast-math, which assumes no NaN/Inf. That holds:
`LearnedActuator` refuses non-finite inputs and clips its history to finite bounds.
"""

from __future__ import annotations

import numba
import numpy as np

from anymal_sim.compiled import njit_cached

TANH_CLAMP = 9.0
# tanh(x) ≈ x P(t) / Q(t), t = x², coefficients in increasing powers (fit_rational_tanh(5, 4))
TANH_P = (1.0, 0.1368367, 0.0038730956, 2.8107414e-05, 3.0839935e-08, -1.2405153e-11)
TANH_Q = (1.0, 0.47017, 0.027263125, 0.0003947172, 1.2945463e-06)

_P = tuple(np.float32(c) for c in TANH_P)
_Q = tuple(np.float32(c) for c in TANH_Q)
_CLAMP = np.float32(TANH_CLAMP)
_ONE = np.float32(1.0)


def fit_rational_tanh(p_degree: int, q_degree: int, points: int = 200_001) -> tuple[list, list]:
    """(P, Q) coefficients (increasing powers of x², Q[0] = 1) of tanh on [0, TANH_CLAMP].

    Linearized least squares x P(t) - tanh(x) Q(t) ≈ 0, reweighted by 1/Q (Loeb) so that the
    fit approaches the error of the rational function itself.
    """
    x = np.linspace(1e-6, TANH_CLAMP, points)
    t, f = x * x, np.tanh(x)
    weight = np.ones_like(x)
    for _ in range(30):
        a = np.concatenate(
            [x[:, None] * t[:, None] ** np.arange(p_degree + 1),
             -f[:, None] * t[:, None] ** np.arange(1, q_degree + 1)], axis=1,
        )  # fmt: skip
        scale = np.abs(a).max(axis=0)
        sol = np.linalg.lstsq(a / scale * weight[:, None], f * weight, rcond=None)[0] / scale
        p, q = sol[: p_degree + 1], np.concatenate([[1.0], sol[p_degree + 1 :]])
        weight = 1.0 / np.polyval(q[::-1], t)
    return p.tolist(), q.tolist()


@numba.njit(fastmath=True, error_model="numpy", inline="always")
def rational_tanh(v):  # noqa: ANN001, ANN201 - numba kernel, float32 in and out
    """Tanh of a float32 to 4e-7, within [-1, 1], in vectorizable arithmetic."""
    v = min(max(v, -_CLAMP), _CLAMP)
    t = v * v
    num = ((((_P[5] * t + _P[4]) * t + _P[3]) * t + _P[2]) * t + _P[1]) * t + _P[0]
    den = (((_Q[4] * t + _Q[3]) * t + _Q[2]) * t + _Q[1]) * t + _Q[0]
    return min(max(v * num / den, -_ONE), _ONE)  # rounding may step 1 ulp past ±1


@njit_cached(fastmath=True, error_model="numpy")
def tanh_inplace(x):  # noqa: ANN001, ANN201 - numba kernel
    """x[:] = tanh(x) for a contiguous 1-D float32 array."""
    for i in range(x.size):
        x[i] = rational_tanh(x[i])
