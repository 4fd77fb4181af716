"""Compiled inner loops of the online learners (Numba).

At the sizes of an online robot model (a few hundred features), one sample's update is
a few dozen small array operations, and in NumPy each costs a microsecond or more of
interpreter overhead, more than its arithmetic. These kernels run a whole update in one
call. The readout's Sherman-Morrison step calls the same BLAS routines (dsymv, dger,
dsyr, from SciPy's BLAS) as the NumPy form did, so its results are bit for bit the same.
"""

from __future__ import annotations

import ctypes

import numpy as np
from numba import njit
from numba.extending import get_cython_function_address

__all__ = ["INPUT_LIMIT", "nig_absorb", "pcesn_run", "sanger_pass"]

# Standardised inputs beyond this many standard deviations cannot be learned from:
# Sanger's rule and the readout square them, which overflows near 1e154.
INPUT_LIMIT = 1e100


def _blas(name: str, n_args: int):
    """A SciPy BLAS routine as a ctypes function of ``n_args`` pointers (Fortran calling)."""
    address = get_cython_function_address("scipy.linalg.cython_blas", name)
    return ctypes.CFUNCTYPE(None, *([ctypes.c_void_p] * n_args))(address)


_dsymv = _blas("dsymv", 10)
_dsyr = _blas("dsyr", 7)
_dger = _blas("dger", 9)

_UPPER = 85  # ord("U"): BLAS reads and updates the upper triangle only


@njit(nogil=True)  # not cached: Numba cannot cache the BLAS function pointers
def nig_absorb(cov: np.ndarray, mean: np.ndarray, b: np.ndarray, C: np.ndarray, Y: np.ndarray):
    """Absorb the rows of C (T, p), Y (T, k) one by one into a Normal-Inverse-Gamma posterior.

    Per row (c, y):  k = Lambda^-1 c,  s = 1 + c^T k,  e = y - M^T c;
    M += k e^T / s,  Lambda^-1 -= k k^T / s (upper triangle),  b += e^2 / (2 s).

    ``cov`` (p, p) and ``mean`` (p, k) Fortran-ordered (as BLAS reads them), ``C``
    C-ordered. Returns the rows absorbed: T, or the first row whose s or e is not
    finite (that row and those after it are left out).
    """
    T, p = C.shape
    n_out = mean.shape[1]
    # BLAS takes its scalars by address: n, k, the unit stride and "U"; alpha, beta.
    ints = np.array([p, n_out, 1, _UPPER], dtype=np.int32)
    scalars = np.array([1.0, 0.0])
    base = ints.ctypes.data
    n_p, n_k, one, upper = base, base + 4, base + 8, base + 12
    alpha, beta = scalars.ctypes.data, scalars.ctypes.data + 8
    k = np.empty(p)
    done = T
    for t in range(T):
        c = C[t]
        scalars[0] = 1.0
        cov_p, c_p, k_p = cov.ctypes.data, c.ctypes.data, k.ctypes.data
        _dsymv(upper, n_p, alpha, cov_p, n_p, c_p, one, beta, k_p, one)
        s = 1.0 + np.dot(c, k)
        err = Y[t] - np.dot(c, mean)
        if not (np.isfinite(s) and np.all(np.isfinite(err))):
            done = t
            break
        scalars[0] = 1.0 / s
        _dger(n_p, n_k, alpha, k_p, one, err.ctypes.data, one, mean.ctypes.data, n_p)
        scalars[0] = -1.0 / s
        _dsyr(upper, n_p, alpha, k_p, one, cov_p, n_p)
        for o in range(n_out):
            b[o] += 0.5 * err[o] * err[o] / s
    # Keep the scalar buffers alive past the BLAS calls that read them by address.
    return done + int(0 * (ints[0] + scalars[0]))


@njit(cache=True, nogil=True)
def _sanger_step(W: np.ndarray, v: np.ndarray, eta: float) -> np.ndarray:
    """h = W v, then Sanger's rule W += eta (h v^T - LT[h h^T] W) in place (eq. 2).

    Row j of LT[h h^T] W is h_j sum_{k<=j} h_k W_k, a running sum over the rows, so
    the update costs O(m d). The step is capped at eta |v|^2 <= 1: beyond about 2
    the rule diverges.
    """
    m, d = W.shape
    h = np.zeros(m)
    for j in range(m):
        for i in range(d):
            h[j] += W[j, i] * v[i]
    if eta <= 0.0:
        return h
    eta = min(eta, 1.0 / max(np.dot(v, v), 1e-12))
    back = np.zeros(d)
    for j in range(m):
        for i in range(d):
            back[i] += h[j] * W[j, i]  # row j's old weights, before its update below
            W[j, i] += eta * h[j] * (v[i] - back[i])
    return h


@njit(cache=True, nogil=True)
def _rate(rate: float, decay: float, t: int) -> float:
    """eta_t = eta_0 / (1 + t / t_eta): the rule's learning rate after t samples."""
    return rate / (1.0 + t / decay)


@njit(cache=True, nogil=True)
def sanger_pass(W: np.ndarray, V: np.ndarray, rate: float, decay: float, t0: int) -> None:
    """Sanger's rule over the rows of V (T, d) in order, the clock starting at t0."""
    for t in range(V.shape[0]):
        _sanger_step(W, V[t], _rate(rate, decay, t0 + t))


@njit(cache=True, nogil=True)
def pcesn_run(
    X, learn, rate, decay, t0, clip, low, high, mean, scale, cols, W_in, W_res, W_self, bias, leak,
    r, history, fresh, C,
):  # fmt: skip
    """PC-ESN++'s network over the rows of raw inputs X (T, d), in place.

    Per row:  u = (x - mean) / scale;  h = W_in u[cols];
    r = (1 - a) r + a tanh(W_res r + W_self h + b);  C[t] = [1, u, u_{t-1} .. u_{t-L}, r],

    the lagged inputs from ``history`` (L, d), the last L inputs, newest first; ``fresh``
    (a sequence's start) fills it with the first row's u.

    With ``learn`` W_in takes Sanger's step (its clock starting at t0) and the learned
    range [low, high] widens to each x, so no x is clipped; otherwise x is clipped to
    that range if ``clip``. Returns -1, or with ``learn`` the first row whose
    standardised input passes INPUT_LIMIT, in which case nothing ran.
    """
    T, d = X.shape
    lags = history.shape[0]
    if learn:
        for t in range(T):
            for i in range(d):
                if not abs(X[t, i] - mean[i]) <= INPUT_LIMIT * scale[i]:
                    return t
    u = np.empty(d)
    for t in range(T):
        for i in range(d):
            x = X[t, i]
            if learn:
                low[i] = min(low[i], x)
                high[i] = max(high[i], x)
            elif clip:
                x = min(max(x, low[i]), high[i])
            u[i] = (x - mean[i]) / scale[i]
        h = _sanger_step(W_in, u[cols], _rate(rate, decay, t0 + t) if learn else 0.0)
        pre = np.dot(W_res, r) + np.dot(W_self, h) + bias
        for i in range(r.shape[0]):
            r[i] = (1.0 - leak) * r[i] + leak * np.tanh(pre[i])
        C[t, 0] = 1.0
        C[t, 1 : 1 + d] = u
        if lags > 0:
            if fresh and t == 0:
                history[:] = u
            for k in range(lags):
                C[t, 1 + d * (k + 1) : 1 + d * (k + 2)] = history[k]
            for k in range(lags - 1, 0, -1):
                history[k] = history[k - 1]
            history[0] = u
        C[t, 1 + d * (lags + 1) :] = r
    return -1
