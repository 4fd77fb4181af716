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


# ---------------------------------------------------------------------------------- LWPR
# The fields of an LWPR receptive field's packed state row (robomodel.learners.lwpr._Layout),
# in the order of the offsets that lwpr_learn takes (-1: a field the layout does not have).
LWPR_FIELDS = (
    "beta0", "sum_e2", "SSp", "trust", "nreg", "mean_x", "var_x", "alpha", "b", "hM",
    "beta", "SSs2", "SSYres", "H", "r", "sum_w", "sum_e_cv2", "n_data", "lam", "s",
    "SXY", "SSX", "U", "P",
)  # fmt: skip
# lwpr_learn stops before a sample that needs more RF rows, or after one that needs one more
# projection slot; the caller grows or re-packs the state and calls again.
LWPR_DONE, LWPR_GROW, LWPR_RELAYOUT = 0, 1, 2
# The fields' positions in the offsets (compile-time constants).
(
    _BETA0, _SUM_E2, _SSP, _TRUST, _NREG, _MEAN_X, _VAR_X, _ALPHA, _B, _HM, _BETA, _SSS2,
    _SSYRES, _H, _R, _SUM_W, _SUM_E_CV2, _N_DATA, _LAM, _S, _SXY, _SSX, _U, _P,
) = range(len(LWPR_FIELDS))  # fmt: skip


@njit(cache=True, nogil=True)
def _dot(a, b):
    """sum_i a_i b_i, added in the order of NumPy's einsum (x86-64, two-lane SIMD).

    Two lanes (even and odd terms) in blocks of eight, then the lanes' sum: the compiled LWPR
    update rounds as its NumPy form (robomodel.learners.lwpr) does, to the last bit.
    """
    n = a.shape[0]
    acc0, acc1 = 0.0, 0.0
    i = 0
    while n - i >= 8:
        t0 = a[i + 6] * b[i + 6] + acc0
        t1 = a[i + 7] * b[i + 7] + acc1
        t0 = a[i + 4] * b[i + 4] + t0
        t1 = a[i + 5] * b[i + 5] + t1
        t0 = a[i + 2] * b[i + 2] + t0
        t1 = a[i + 3] * b[i + 3] + t1
        acc0 = a[i] * b[i] + t0
        acc1 = a[i + 1] * b[i + 1] + t1
        i += 8
    while n - i >= 2:
        acc0 = a[i] * b[i] + acc0
        acc1 = a[i + 1] * b[i + 1] + acc1
        i += 2
    if i < n:
        acc0 = a[i] * b[i] + acc0
        acc1 = acc1 + 0.0
    return 0.0 + (acc0 + acc1)


@njit(cache=True, nogil=True)
def _lwpr_activation(C, M, o, k, x, diag, q_cut, dx, Mdx):
    """w = exp(-q / 2), q = |M (x - c)|^2, of RF k of output o; fills dx = x - c and M dx.

    0 as soon as the terms of q pass q_cut: an RF that far away is too weakly activated to
    count (see lwpr_learn), and most RFs are.
    """
    d = x.shape[0]
    c, mk = C[o, k], M[o, k]
    if not diag:
        for i in range(d):
            dx[i] = x[i] - c[i]
    part = 0.0
    for i in range(d):
        if diag:
            dx[i] = x[i] - c[i]
            v = mk[i] * dx[i]
        else:
            v = 0.0
            for j in range(d):
                v += mk[i * d + j] * dx[j]
        Mdx[i] = v
        part += v * v
        if part > q_cut:
            return 0.0
    return np.exp(-0.5 * _dot(Mdx, Mdx))


@njit(cache=True, nogil=True)
def _lwpr_empty_row(row, off, R):
    """An unused RF row: zeros, every projection slot padded (SSs2 = 1, lambda = 1)."""
    row[:] = 0.0
    for r in range(R):
        row[off[_SSS2] + r] = 1.0
        row[off[_LAM] + r] = 1.0


@njit(cache=True, nogil=True)
def _lwpr_add_rf(S, C, M, n_rf, o, x, y, t, off, R, init_M, init_alpha, max_reg, init_lambda,
                 init_S2):  # fmt: skip
    """A new RF of output o at x: the initial metric, or the metric of RF t when t >= 0."""
    d = x.shape[0]
    ne = M.shape[2]
    k = n_rf[o]
    row = S[o, k]
    _lwpr_empty_row(row, off, R)
    oa = off[_ALPHA]
    if t < 0:
        for i in range(ne):
            M[o, k, i] = init_M[i]
            row[oa + i] = init_alpha[i]
        nreg = min(2, max_reg)
        row[off[_BETA0]] = y
    else:
        src = S[o, t]
        for i in range(ne):
            M[o, k, i] = M[o, t, i]
            row[oa + i] = src[oa + i]
        nreg = int(src[off[_NREG]])
        row[off[_BETA0]] = src[off[_BETA0]]
    row[off[_NREG]] = nreg
    for j in range(nreg):
        row[off[_SSS2] + j] = init_S2
        row[off[_U] + j * d + j] = 1.0
        row[off[_P] + j * d + j] = 1.0
        row[off[_SUM_W] + j] = 1e-10
        row[off[_N_DATA] + j] = 1e-10
        row[off[_LAM] + j] = init_lambda
    if off[_B] >= 0:  # meta-learning: b = log(alpha), h = 0
        for i in range(ne):
            row[off[_B] + i] = np.log(row[oa + i] + 1e-10)
    for i in range(d):
        C[o, k, i] = x[i]
    n_rf[o] = k + 1


@njit(cache=True, nogil=True)
def _lwpr_error(row, off, d):
    """Pruning's sort key of an RF, (started, error): larger is worse."""
    nd0, lam0 = row[off[_N_DATA]], row[off[_LAM]]
    if nd0 * (1.0 - lam0) <= 0.1:  # its error statistics have not started
        return 1, -nd0
    nreg = int(row[off[_NREG]])
    used = nreg if (row[off[_N_DATA] + nreg - 1] > 2 * d or nreg == 1) else nreg - 1
    j = max(used - 1, 0)
    return 0, row[off[_SUM_E_CV2] + j] / row[off[_SUM_W] + j]


@njit(cache=True, nogil=True)
def _lwpr_prune(S, C, M, n_rf, n_pruned, o, k1, k2, off, R):
    """Remove the worse of the RFs k1, k2 of output o (the last RF takes its row)."""
    d = C.shape[2]
    a1, b1 = _lwpr_error(S[o, k1], off, d)
    a2, b2 = _lwpr_error(S[o, k2], off, d)
    k = k1 if (a1 > a2 or (a1 == a2 and b1 > b2)) else k2
    last = n_rf[o] - 1
    if k != last:
        for i in range(S.shape[2]):
            S[o, k, i] = S[o, last, i]
        for i in range(d):
            C[o, k, i] = C[o, last, i]
        for i in range(M.shape[2]):
            M[o, k, i] = M[o, last, i]
    _lwpr_empty_row(S[o, last], off, R)
    n_rf[o] = last
    n_pruned[o] += 1


@njit(cache=True, nogil=True)
def _lwpr_metric(row, Mk, w, dx, Mdx, e, ecv, j_used, nreg, Rc, off, diag, meta, penalty,
                 meta_rate, ps, ta, tb, D, MD, rowsq):  # fmt: skip
    """One gradient step on the RF's metric M (and its rates with ``meta``), in place.

    The leave-one-out cost's derivative uses the PLS statistics H_r, r_r, updated here.
    """
    d = dx.shape[0]
    ne = Mk.shape[0]
    o_s, o_ss2, o_H, o_r = off[_S], off[_SSS2], off[_H], off[_R]
    o_lam, o_nd = off[_LAM], off[_N_DATA]
    lam0 = row[o_lam]
    # Sums over the projection slots run over the Rc slots of the NumPy form, padded with 0.
    for r in range(Rc):
        if r < nreg:
            ok = row[o_nd + r] * (1.0 - lam0) > 0.1
            ps[r] = row[o_s + r] / row[o_ss2 + r] if ok else 0.0
            ta[r] = row[o_s + r]
        else:
            ps[r] = ta[r] = 0.0
    h = w * _dot(ps[:Rc], ta[:Rc])  # leverage of the sample in the local regression
    W = row[off[_SUM_W]]
    E = row[off[_SUM_E_CV2] + j_used]
    trans = min(1.0, (row[off[_SUM_E2]] / (E + 1e-10)) ** 4.0)  # damps the first steps
    e_cv2 = ecv * ecv
    for r in range(Rc):
        ta[r] = e * ps[r]
        tb[r] = row[o_H + r] if r < nreg else 0.0
    psh = _dot(ta[:Rc], tb[:Rc])
    for r in range(Rc):
        ta[r] = ps[r] * ps[r]
        tb[r] = row[o_r + r] if r < nreg else 0.0
    psr = _dot(ta[:Rc], tb[:Rc])
    dJ1dw = (-E / W + e_cv2 - 2.0 * psh) / W
    dJ1dw -= 2.0 * psr / W
    wW = w / W
    p4 = 4.0 * penalty / d
    dwdq = -0.5 * w
    ddJ1 = 0.0
    if meta:
        for r in range(Rc):
            ta[r] = row[o_s + r] if r < nreg else 0.0
            tb[r] = e * ps[r]
        sPse = _dot(ta[:Rc], tb[:Rc])
        for r in range(Rc):
            ta[r] = tb[r] / W + ps[r] * sPse
            tb[r] = row[o_H + r] if r < nreg else 0.0
        acc = _dot(ta[:Rc], tb[:Rc])
        ddJ1 = (2.0 * (e * e * h / w - e_cv2 / W) + E / (W * W) + 4.0 * acc) / W
    if not diag:  # D = M^T M, M D and the rows' squared norms, all before the step
        for i in range(d):
            for j in range(d):
                v = 0.0
                for n in range(d):
                    v += Mk[n * d + i] * Mk[n * d + j]
                D[i * d + j] = v
        for i in range(d):
            rowsq[i] = _dot(Mk[i * d : (i + 1) * d], Mk[i * d : (i + 1) * d])
            for j in range(d):
                v = 0.0
                for n in range(d):
                    v += Mk[i * d + n] * D[n * d + j]
                MD[i * d + j] = v
    big = 0.0
    for i in range(ne):
        big = max(big, abs(Mk[i]))
    big = 0.1 * big
    oa, ob, oh = off[_ALPHA], off[_B], off[_HM]
    for i in range(ne):
        m_i = Mk[i]
        if diag:
            xi = dx[i]
            dqdM = 2.0 * Mdx[i] * xi
            Dd = m_i * m_i
            dJ2dM = p4 * m_i * Dd
        else:
            a, b = i // d, i % d
            xi = dx[b]
            up = 1.0 if b >= a else 0.0
            dqdM = 2.0 * Mdx[a] * xi * up
            dJ2dM = p4 * MD[i] * up
        dwdM = dwdq * dqdM
        dJdM = wW * dJ2dM + dJ1dw * dwdM
        if meta:
            ddwdMdM = 0.25 * w * (dqdM * dqdM) + 2.0 * dwdq * (xi * xi)
            if diag:
                ddJ2 = 3.0 * p4 * Dd
            else:
                ddJ2 = p4 * (D[b * d + b] + rowsq[a] + m_i * m_i) * up
            ddJdMdM = wW * ddJ2 + dJ1dw * ddwdMdM + ddJ1 * (dwdM * dwdM)
            hM = row[oh + i]
            # Incremental delta-bar-delta (Sutton 1992) with the reference library's limits.
            step = min(max(meta_rate * trans * dJdM * hM, -0.1), 0.1)
            b_new = min(max(row[ob + i] - step, -10.0), 10.0)
            a_new = np.exp(b_new)
            decay = max(0.0, 1.0 - a_new * ddJdMdM * trans)
            row[ob + i] = b_new
            row[oa + i] = a_new
            row[oh + i] = hM * decay - a_new * trans * dJdM
        delta = row[oa + i] * trans * dJdM
        # A step larger than a tenth of M's largest entry is skipped and its rate halved.
        if abs(delta) > big:
            row[oa + i] *= 0.5
        else:
            Mk[i] = m_i - delta
    if h < 1.0:
        g = w * trans / (1.0 - h)
        for r in range(nreg):
            if row[o_nd + r] * (1.0 - lam0) > 0.1:
                s_r = row[o_s + r]
                row[o_H + r] = row[o_lam + r] * row[o_H + r] + (g * ecv) * s_r
                row[o_r + r] = row[o_lam + r] * row[o_r + r] + (g * w * e_cv2) * (s_r * s_r)


@njit(cache=True, nogil=True)
def _lwpr_update_rf(row, Mk, w, x, y, dx, Mdx, Rc, off, R, diag, meta, update_D, max_reg,
                    init_lambda, final_lambda, tau_lambda, add_threshold, penalty, meta_rate,
                    init_S2, z, zz, s0, ecv, ytg, ps, ta, tb, D, MD, rowsq):  # fmt: skip
    """Means, PLS, metric and projection updates of one activated RF; returns its nreg.

    Rc: the most projections of the RFs this sample activates (the NumPy form's sums over
    projections run over Rc slots).
    """
    d = x.shape[0]
    o_beta0, o_e2, o_ssp, o_trust = off[_BETA0], off[_SUM_E2], off[_SSP], off[_TRUST]
    o_nreg, o_mx, o_vx, o_beta = off[_NREG], off[_MEAN_X], off[_VAR_X], off[_BETA]
    o_ss2, o_ssy, o_sw, o_ecv2 = off[_SSS2], off[_SSYRES], off[_SUM_W], off[_SUM_E_CV2]
    o_nd, o_lam, o_s = off[_N_DATA], off[_LAM], off[_S]
    o_sxy, o_ssx, o_U, o_P = off[_SXY], off[_SSX], off[_U], off[_P]
    nreg = int(row[o_nreg])
    last = nreg - 1
    lam_last = row[o_lam + last]
    # 1. weighted means (the local origin and offset)
    swl = row[o_sw] * row[o_lam]
    inv = 1.0 / (swl + w)
    for i in range(d):
        mx = (row[o_mx + i] * swl + w * x[i]) * inv
        row[o_mx + i] = mx
        xmz = x[i] - mx
        z[i] = xmz
        row[o_vx + i] = (swl * row[o_vx + i] + w * (xmz * xmz)) * inv
    beta0 = (swl * row[o_beta0] + w * y) * inv
    row[o_beta0] = beta0
    ymz = y - beta0
    # 2. incremental PLS: the residual inputs z_r and projections s_r before the update
    cum = 0.0
    for r in range(nreg):
        if r > 0:
            for i in range(d):
                z[r * d + i] = z[(r - 1) * d + i] - row[o_P + (r - 1) * d + i] * s0[r - 1]
        v = _dot(row[o_U + r * d : o_U + (r + 1) * d], z[r * d : (r + 1) * d])
        s0[r] = v
        cum = cum + row[o_beta + r] * v if r > 0 else row[o_beta + r] * v
        ecv[r] = ymz - cum  # leave-one-out error after each stage
        ytg[r] = ymz if r == 0 else ecv[r - 1]
    for r in range(nreg, Rc):
        ta[r] = tb[r] = 0.0
    for r in range(nreg):
        lam = row[o_lam + r]
        row[o_sw + r] = row[o_sw + r] * lam + w
        f = 0.9 + 0.1 * lam  # the directions forget more slowly
        wy = w * ytg[r]
        a = o_sxy + r * d
        for i in range(d):
            row[a + i] = row[a + i] * f + wy * z[r * d + i]
        nrm = np.sqrt(_dot(row[a : a + d], row[a : a + d]))
        if nrm > 1e-12:
            for i in range(d):
                row[o_U + r * d + i] = row[a + i] / nrm
        ws = w * s0[r]
        row[o_ss2 + r] = row[o_ss2 + r] * lam + s0[r] * ws
        row[o_ssy + r] = row[o_ssy + r] * lam + ytg[r] * ws
        inv_s = 1.0 / row[o_ss2 + r]
        row[o_beta + r] = row[o_ssy + r] * inv_s
        for i in range(d):
            v = row[o_ssx + r * d + i] * lam + ws * z[r * d + i]
            row[o_ssx + r * d + i] = v
            row[o_P + r * d + i] = v * inv_s
        ta[r] = ws * ws
        tb[r] = inv_s
    row[o_ssp] = lam_last * row[o_ssp] + _dot(ta[:Rc], tb[:Rc])
    # the projections after the update
    for i in range(d):
        zz[i] = z[i]
    for r in range(nreg):
        v = _dot(row[o_U + r * d : o_U + (r + 1) * d], zz)
        row[o_s + r] = v
        if r + 1 < nreg:
            for i in range(d):
                zz[i] = zz[i] - row[o_P + r * d + i] * v
    # The newest projection predicts only once it has seen more than 2 d samples.
    n_used = nreg if (row[o_nd + last] > 2 * d or nreg == 1) else nreg - 1
    for r in range(Rc):
        ta[r] = row[o_beta + r] if r < n_used else 0.0
        tb[r] = row[o_s + r] if r < nreg else 0.0
    e = ymz - _dot(ta[:Rc], tb[:Rc])
    j_used = max(n_used - 1, 0)
    err_ok = row[o_nd] * (1.0 - row[o_lam]) > 0.1
    if err_ok:
        row[o_e2] = row[o_e2] * lam_last + w * e * e
        for r in range(nreg):
            row[o_ecv2 + r] = row[o_ecv2 + r] * row[o_lam + r] + w * (ecv[r] * ecv[r])
    if row[o_nd] > 2 * d:
        row[o_trust] = 1.0
    # 3. distance metric: one step on the penalised leave-one-out cost
    if update_D and err_ok:
        _lwpr_metric(row, Mk, w, dx, Mdx, e, ecv[j_used], j_used, nreg, Rc, off, diag, meta,
                     penalty, meta_rate, ps, ta, tb, D, MD, rowsq)  # fmt: skip
    # 4. add a projection where the last one still improves enough on the one before
    if R > 1 and nreg >= 2 and nreg < max_reg:
        jp = max(last - 1, 0)
        nd_last = row[o_nd + last]
        if (
            row[o_ecv2 + last] / row[o_sw + last] + 1e-10
            < add_threshold * (row[o_ecv2 + jp] / row[o_sw + jp] + 1e-10)
            and nd_last > 0.99 * row[o_nd]
            and nd_last * (1.0 - lam_last) > 0.5
        ):
            j = nreg  # < R: a spare slot is always kept
            row[o_ss2 + j] = init_S2
            row[o_U + j * d + j] = 1.0
            row[o_P + j * d + j] = 1.0
            row[o_sw + j] = 1e-10
            row[o_nd + j] = 0.0
            row[o_lam + j] = init_lambda
            row[o_ssp] = 0.0
            nreg += 1
            row[o_nreg] = nreg
    # 5. forgetting: counts, and lambda annealed towards final_lambda
    c = final_lambda * (1.0 - tau_lambda)
    for r in range(nreg):
        row[o_nd + r] = row[o_nd + r] * row[o_lam + r] + 1.0
        row[o_lam + r] = tau_lambda * row[o_lam + r] + c
    return nreg


@njit(cache=True, nogil=True)
def _lwpr_projections_in_use(S, n_rf, w, w_update, off):
    """The most projections of the RFs activated above w_update."""
    Rc = 0
    for o in range(S.shape[0]):
        for k in range(n_rf[o]):
            if w[o, k] > w_update:
                Rc = max(Rc, int(S[o, k, off[_NREG]]))
    return Rc


@njit(cache=True, nogil=True)
def lwpr_learn(
    Xn, Yn, start, S, C, M, n_rf, n_pruned, off, R, diag, meta, update_D, max_reg, init_M,
    init_alpha, w_gen, w_prune, w_update, init_lambda, final_lambda, tau_lambda, add_threshold,
    penalty, meta_rate, init_S2,
):  # fmt: skip
    """LWPR's update over the rows from ``start`` of normalised Xn (T, d), Yn (T, m), in place.

    ``S`` (m, cap, size): the RFs' packed state rows, ``off`` the offsets of LWPR_FIELDS in a
    row and ``R`` its projection slots; ``C`` (m, cap, d) the centres; ``M`` (m, cap, ne)
    the metrics' free entries (the diagonal, or the row-major (d, d) factor); ``n_rf``,
    ``n_pruned`` (m,) the RFs per output. Per row and output: every RF activated above
    ``w_update`` is updated; then, with the activations before the updates, an RF is created
    where none is activated above ``w_gen`` (with the metric of the most activated one when
    that is trustworthy and activated above w_gen / 10) and, of two RFs activated above
    ``w_prune``, the worse is removed.

    Returns (row, code): (T, LWPR_DONE); (t, LWPR_GROW) when row t needs an RF row beyond
    ``cap`` (nothing of row t has run); (t + 1, LWPR_RELAYOUT) when, after row t, an RF has
    used its last projection slot while more are allowed.
    """
    T, d = Xn.shape
    m, cap = S.shape[0], S.shape[1]
    w = np.zeros((m, cap))
    dx, Mdx = np.empty(d), np.empty(d)
    imax, isec = np.zeros(m, np.int64), np.zeros(m, np.int64)
    wmax, wsec = np.zeros(m), np.zeros(m)
    z, zz = np.empty(R * d), np.empty(d)
    s0, ecv, ytg = np.empty(R), np.empty(R), np.empty(R)
    ps, ta, tb = np.empty(R), np.empty(R), np.empty(R)
    nf = 1 if diag else d * d
    D, MD, rowsq = np.empty(nf), np.empty(nf), np.empty(d)
    # Below the least of the thresholds an activation decides nothing: the activation of an
    # RF whose q passes q_cut counts as 0 (its exact value is below that least threshold).
    lower = min(w_update, 0.1 * w_gen, w_prune)
    q_cut = -2.0 * np.log(lower) * (1.0 + 1e-9) + 1e-9
    for t in range(start, T):
        x = Xn[t]
        # The two most activated RFs of each output decide creation and pruning, with the
        # activations before this sample's updates.
        grow = False
        for o in range(m):
            K = n_rf[o]
            for k in range(K):
                w[o, k] = _lwpr_activation(C, M, o, k, x, diag, q_cut, dx, Mdx)
            best, ib = 0.0, 0
            if K > 0:
                best = w[o, 0]
            for k in range(1, K):
                if w[o, k] > best:
                    best, ib = w[o, k], k
            sec, isc = -1.0, 0
            for k in range(K):
                if k != ib and w[o, k] > sec:
                    sec, isc = w[o, k], k
            wmax[o], imax[o], wsec[o], isec[o] = best, ib, sec, isc
            if best <= w_gen and K == cap:
                grow = True
        if grow:
            return t, LWPR_GROW
        Rc = _lwpr_projections_in_use(S, n_rf, w, w_update, off)
        relayout = False
        for o in range(m):
            for k in range(n_rf[o]):
                if w[o, k] > w_update:
                    wk = _lwpr_activation(C, M, o, k, x, diag, q_cut, dx, Mdx)
                    nreg = _lwpr_update_rf(
                        S[o, k], M[o, k], wk, x, Yn[t, o], dx, Mdx, Rc, off, R, diag, meta,
                        update_D, max_reg, init_lambda, final_lambda, tau_lambda,
                        add_threshold, penalty, meta_rate, init_S2, z, zz, s0, ecv, ytg, ps,
                        ta, tb, D, MD, rowsq,
                    )  # fmt: skip
                    if R < max_reg and nreg >= R:
                        relayout = True
        for o in range(m):
            if wmax[o] <= w_gen:
                k = imax[o]
                trusted = wmax[o] > 0.1 * w_gen and S[o, k, off[_TRUST]] > 0
                _lwpr_add_rf(S, C, M, n_rf, o, x, Yn[t, o], k if trusted else -1, off, R,
                             init_M, init_alpha, max_reg, init_lambda, init_S2)  # fmt: skip
        for o in range(m):
            if wmax[o] > w_gen and wsec[o] > w_prune:
                _lwpr_prune(S, C, M, n_rf, n_pruned, o, imax[o], isec[o], off, R)
        if relayout:
            return t + 1, LWPR_RELAYOUT
    return T, LWPR_DONE
