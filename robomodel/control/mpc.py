r"""Model-predictive control of cutting through a learned DeepMPC model.

The optimiser chooses the next T forces :math:`U = (F_x, F_z)_{t+1:t+T}` by projected
AdaGrad on

.. math::

    C(U) = \underbrace{\sum_{k} P_z^{(k)} + \gamma P_z^{(t+T)}}_{C_{cut}}
    + \beta \underbrace{\sum_k \max(0, |P_x^{(k)} - P_x^*| - d_S + \lambda)^2}_{C_{saw}}
    + w_1 \sum_k \lVert \Delta U_k \rVert^2 + w_2 \sum_k \lVert \Delta^2 U_k \rVert^2
    + w_0 \sum_k \lVert U_k \rVert^2

(eqs. 11-13 of the study plus its smoothing and L2 terms), where the positions
:math:`P^{(k)}` are the model's recurrent predictions from the past 0.7 s and the forces
:math:`U`, and every force is clipped to the limits after each step. The model's forward pass
and its gradient with respect to the forces are written by hand in NumPy (float64) for a batch
of one: a PyTorch graph of this size costs more in per-operation overhead than in arithmetic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.special import expit

from robomodel.arrays import finite_array
from robomodel.errors import ConfigError, DataError, ModelError

if TYPE_CHECKING:
    from robomodel.learners.neural.deepmpc import DeepMPC

__all__ = ["CuttingCost", "DeepMPCRollout", "MPCOptimizer", "SawingStarts"]


_OPTIONAL = ("saw_center", "fz_max", "fz_min", "fx_max", "rate_x", "rate_z")
_SIGNED = ("saw_center", "fz_max", "fz_min")


@dataclass(frozen=True)
class CuttingCost:
    r"""Weights of the cutting cost (positions in metres, forces in newtons).

    Parameters
    ----------
    gamma : float
        Extra weight :math:`\gamma` of the final height in :math:`C_{cut}`.
    beta : float
        Weight :math:`\beta` of the sawing-range term (per m^2).
    saw_center : float or None
        :math:`P_x^*` (m); ``None``: the knife's X position when the context is first set.
    saw_range : float
        :math:`d_S` (m), half-width of the sawing range (the study's range is 4 cm wide).
    saw_margin : float
        :math:`\lambda` (m): the penalty starts :math:`\lambda` inside the range's edge.
    w_first, w_second, w_l2 : float
        Weights of the first- and second-difference smoothing and of the L2 term (per N^2).
    force_limit : float
        Bound on each force component (N).
    fz_max : float or None
        Tighter upper bound on the vertical force (N), e.g. 0 to forbid lifting the knife:
        a model learned from stiffness-controlled cuts has seldom seen upward forces, and
        an optimiser exploits a model where it is wrong. ``None``: ``force_limit``.
    fz_min, fx_max : float or None
        A trust region on the force box (not in the study): the most downward vertical force
        (N, negative) and the bound on :math:`|F_x|` (N). ``None``: ``force_limit``.
    rate_x, rate_z : float or None
        A trust region on the force rate (not in the study): steps of :math:`F_x` / :math:`F_z`
        larger than this (N per 10 ms step) cost
        ``w_rate * sum(max(0, |dU| - rate)^2)``; the stiffness-controlled training cuts hold
        99 % of their steps within 1.5 N (X) and 0.6 N (Z). ``None``: no penalty.
    w_rate : float
        Weight of that penalty (per N^2).
    """

    gamma: float = 10.0
    beta: float = 2.0e4
    saw_center: float | None = None
    saw_range: float = 0.02
    saw_margin: float = 0.005
    w_first: float = 2.0e-5
    w_second: float = 2.0e-5
    w_l2: float = 1.0e-6
    force_limit: float = 30.0
    fz_max: float | None = None
    fz_min: float | None = None
    fx_max: float | None = None
    rate_x: float | None = None
    rate_z: float | None = None
    w_rate: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in _OPTIONAL and value is None:
                continue
            if not isinstance(value, int | float) or isinstance(value, bool):
                raise ConfigError(f"CuttingCost.{f.name} must be a number; got {value!r}")
            if not math.isfinite(value) or (f.name not in _SIGNED and value < 0):
                raise ConfigError(f"CuttingCost.{f.name} must be finite and >= 0; got {value!r}")
        if self.force_limit <= 0:
            raise ConfigError(f"CuttingCost.force_limit must be > 0; got {self.force_limit!r}")
        for name in ("fz_max", "fz_min", "fx_max"):
            value = getattr(self, name)
            if value is not None and abs(value) > self.force_limit:
                raise ConfigError(f"CuttingCost.{name} must lie within +-force_limit")
        lo, hi = self.bounds()
        if np.any(lo > hi):
            raise ConfigError(f"CuttingCost force bounds are empty: lower {lo}, upper {hi}")

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper force bounds (2,) of (Fx, Fz)."""
        lim = self.force_limit
        fx = lim if self.fx_max is None else self.fx_max
        hi = lim if self.fz_max is None else self.fz_max
        lo = -lim if self.fz_min is None else self.fz_min
        return np.array([-fx, lo]), np.array([fx, hi])


@dataclass(frozen=True)
class SawingStarts:
    r"""Sawing candidates for the optimiser's start at each new block (not in the study).

    At every new context the shifted plan competes with square waves of the sawing force,
    :math:`F_x(k) = A\,\mathrm{sgn}\,\sin(2\pi (k + \phi + 1/2) / P)` for every amplitude
    ``A``, period ``P`` (10 ms steps) and ``phases`` phases :math:`\phi = jP/phases`, each with
    the shifted plan's vertical forces; the one of lowest cost under the model becomes the
    start of AdaGrad. Gradient steps from a plan that barely saws do not find sawing (the
    cost is not convex in it); the candidates let the model choose it.

    Parameters
    ----------
    amplitudes : tuple of float
        A (N).
    periods : tuple of int
        P (steps of 10 ms).
    phases : int
        Phases per period.
    """

    amplitudes: tuple[float, ...] = (15.0, 20.0, 25.0)
    periods: tuple[int, ...] = (12, 16, 24)
    phases: int = 4

    def __post_init__(self) -> None:
        if not self.amplitudes or not self.periods:
            raise ConfigError("SawingStarts needs at least one amplitude and one period")
        if any(not (math.isfinite(a) and a > 0) for a in self.amplitudes):
            raise ConfigError(f"SawingStarts.amplitudes must be > 0; got {self.amplitudes!r}")
        if any(isinstance(p, bool) or not isinstance(p, int) or p < 2 for p in self.periods):
            raise ConfigError(f"SawingStarts.periods must be integers >= 2; got {self.periods!r}")
        if isinstance(self.phases, bool) or not isinstance(self.phases, int) or self.phases < 1:
            raise ConfigError(f"SawingStarts.phases must be an integer >= 1; got {self.phases!r}")

    def waves(self, horizon: int) -> np.ndarray:
        """(n_candidates, horizon) sawing forces."""
        k = np.arange(horizon, dtype=np.float64)
        out = [
            a * np.sign(np.sin(2.0 * np.pi * (k + p * j / self.phases + 0.5) / p))
            for a in self.amplitudes
            for p in self.periods
            for j in range(self.phases)
        ]
        return np.array(out)


class DeepMPCRollout:
    """Recurrent prediction of a fitted DeepMPC and its gradient, by hand, batch of one.

    ``set_context(past_x, past_u)`` warms the latent state on the observed blocks (the last
    ``warmup_blocks + 1`` full blocks, as in training); ``cost_and_grad(U)`` predicts the
    positions for the future forces ``U`` (T, 2), T a multiple of the block size, and
    returns the cost and its gradient with respect to ``U``.

    Parameters
    ----------
    model
        A fitted :class:`~robomodel.learners.neural.deepmpc.DeepMPC`.
    """

    def __init__(self, model: DeepMPC) -> None:
        w = model.weights()
        self.B = int(model.block_size)
        self.n_past_blocks = int(model.warmup_blocks) + 1
        self.nx = 2 * self.B
        nx, noh, nlh = self.nx, int(model.n_output_hidden), int(model.n_latent_hidden)
        self.noh, self.nlh = noh, nlh
        # one product of the visible block gives the pre-activations of h_c, h_lc and the
        # next block's h_lp; one product of the latent gives h_l's and the recurrence's
        self.Wv = np.ascontiguousarray(np.hstack([w["W_c"], w["W_lc"], w["W_lp"]]))
        self.bv = np.concatenate([w["b_c"], w["b_lc"], w["b_lp"]])
        self.Wlat = np.ascontiguousarray(np.hstack([w["W_l"], w["W_ll"]]))
        self.b_l = w["b_l"]
        self.W_f, self.b_f = w["W_f"], w["b_f"]
        self.W_o, self.b_o = w["W_o"], w["b_o"]
        self.W_lo, self.b_lo = w["W_lo"], w["b_lo"]
        self.x_scale, self.u_mean, self.u_scale = w["x_scale"], w["u_mean"], w["u_scale"]
        self.a_mean, self.a_scale = w["a_mean"], w["a_scale"]
        self.ratio = self.x_scale / self.a_scale
        # v = (rel (2B), us (2B), abs (2)); rel = y - y[-1] per axis, abs = abs0 + off * ratio
        Wx, self.Wu, Wa = self.Wv[:nx], self.Wv[nx : 2 * nx], self.Wv[2 * nx :]
        self.My = Wx.copy()
        self.My[-2:] -= Wx.reshape(self.B, 2, -1).sum(axis=0)
        self.Ma = Wa * self.ratio[:, None]
        self.Wstk = np.ascontiguousarray(np.vstack([w["W_lo"], w["W_ll"]]))  # W_lo over W_ll
        self._model = model
        self.anchor: np.ndarray | None = None

    # ------------------------------------------------------------------ context
    def set_context(self, past_x: np.ndarray, past_u: np.ndarray) -> None:
        """Warm the latent state on the last full blocks of (P, 2) positions and forces."""
        px = np.asarray(past_x, dtype=np.float64)
        pu = np.asarray(past_u, dtype=np.float64)
        B, nb = self.B, self.n_past_blocks
        if px.ndim != 2 or px.shape[1] != 2 or pu.shape != px.shape:
            raise DataError(f"context must be two (P, 2) arrays; got {px.shape}, {pu.shape}")
        if len(px) < 2 * B:
            raise DataError(f"context needs at least two blocks ({2 * B} samples); got {len(px)}")
        if not (np.isfinite(px).all() and np.isfinite(pu).all()):
            raise DataError("context holds non-finite values")
        nb = min(nb, len(px) // B)
        V, _, A = self._model._blocks(px[len(px) - nb * B :], pu[len(pu) - nb * B :])
        noh, nlh = self.noh, self.nlh
        latent = np.zeros(self.Wlat.shape[0])
        z = V @ self.Wv + self.bv
        s = expit(z)
        for b in range(1, nb):
            h = s[b, noh : noh + nlh] * s[b - 1, noh + nlh :]
            latent = expit(h @ self.W_lo + self.b_lo + latent @ self.Wlat[:, noh:])
        self.v0 = V[-1]
        self.s0 = s[-1]  # sigmoids of v0's products: h_c, h_lc, h_lp
        self.l0 = latent
        self.anchor = A[-1]
        self.abs0 = V[-1, -2:]
        self.c_v = self.bv + self.abs0 @ self.Wv[-2:]

    # ------------------------------------------------------------------ cost and gradient
    def predict(self, U: np.ndarray) -> np.ndarray:
        """Predicted positions (T, 2), metres, for the future forces U (T, 2)."""
        return self._forward(U)[0]

    def _forward(self, U: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        if self.anchor is None:
            raise ModelError("set_context(past_x, past_u) before predicting")
        B, nx, noh, nlh = self.B, self.nx, self.noh, self.nlh
        T = U.shape[0]
        if T % B or U.shape != (T, 2) or T == 0:
            raise DataError(f"forces must be (T, 2) with T a multiple of {B}; got {U.shape}")
        nb = T // B
        us = ((U - self.u_mean) / self.u_scale).reshape(nb, nx)
        hf = expit(us @ self.W_f + self.b_f)  # every block's future-control features at once
        # the visible block v_{k+1} = (y_k - y_k[-1], us_k, abs0 + off_{k+1} ratio) is linear
        # in y_k and off_{k+1}: its product with Wv is y_k M_y + off_{k+1} M_a + C_k
        C = us @ self.Wu + self.c_v
        S = np.empty((nb, self.Wv.shape[1]))  # sigmoids of each block's visible products
        L = np.empty((nb, self.Wlat.shape[0]))
        HL = np.empty((nb, noh))
        Y = np.empty((nb, nx))
        S[0], L[0] = self.s0, self.l0
        off = np.zeros(2)
        My, Ma, Wlat, W_o, b_o, b_l = self.My, self.Ma, self.Wlat, self.W_o, self.b_o, self.b_l
        W_lo, b_lo = self.W_lo, self.b_lo
        for k in range(nb):
            lz = L[k] @ Wlat
            hl = HL[k]
            expit(lz[:noh] + b_l, out=hl)
            y = Y[k]
            np.dot(S[k, :noh] * hf[k] * hl, W_o, out=y)
            y += b_o
            if k + 1 == nb:
                break
            off = off + y[-2:]
            s = S[k + 1]
            expit(y @ My + off @ Ma + C[k], out=s)
            L[k + 1] = expit((s[noh : noh + nlh] * S[k, noh + nlh :]) @ W_lo + b_lo + lz[noh:])
        Yb = Y.reshape(nb, B, 2)
        offs = np.zeros((nb, 1, 2))
        np.cumsum(Yb[:-1, -1, :], axis=0, out=offs[1:, 0, :])
        P = (Yb + offs).reshape(T, 2) * self.x_scale + self.anchor
        return P, {"hf": hf, "S": S, "L": L, "HL": HL, "nb": nb}

    def grad(self, U: np.ndarray, gP: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions for U and the gradient with respect to U of sum(gP * positions).

        ``gP`` (T, 2) is dC/dP; returns (P, dC/dU), both (T, 2).
        """
        P, c = self._forward(U)
        return P, self._backward(c, gP)

    def _backward(self, c: dict[str, Any], gP: np.ndarray) -> np.ndarray:
        B, noh, nlh = self.B, self.noh, self.nlh
        nb, hf, S, L, HL = c["nb"], c["hf"], c["S"], c["L"], c["HL"]
        # element-wise factors of the chain rule, for all blocks at once
        dS = S * (1.0 - S)
        hc = S[:, :noh]
        Qc = hf * HL * dS[:, :noh]  # dy/d(pre h_c) = W_o^T (Qc * .)
        Ql = hc * hf * HL * (1.0 - HL)
        Qf = hc * HL * hf * (1.0 - hf)
        lc, lp = slice(noh, noh + nlh), slice(noh + nlh, None)
        Rc = np.zeros((nb, nlh))
        Rp = np.zeros((nb, nlh))
        Rc[1:] = S[:-1, lp] * dS[1:, lc]
        Rp[1:] = S[1:, lc] * dS[:-1, lp]
        dL = L * (1.0 - L)
        # positions: pos_k = y_k + sum_{j<k} y_j[-1], so y_j[-1] collects later blocks' grads
        gpos = (gP * self.x_scale).reshape(nb, B, 2)
        GY = gpos.reshape(nb, -1).copy()
        tail = gpos.sum(axis=1)
        GY[:-1, -2:] += np.cumsum(tail[::-1], axis=0)[::-1][1:]
        GZ = np.zeros((nb, self.Wv.shape[1]))  # dC/d(pre-activations of S[k])
        GG = np.empty((nb, noh))
        gl = np.zeros(L.shape[1])
        run = np.zeros(2)  # dC/d(y_k[-1]) through later blocks' anchor features
        My, Ma, W_o, Wl, Wstk = self.My, self.Ma, self.W_o, self.Wlat[:, :noh], self.Wstk
        for k in range(nb - 1, -1, -1):
            gy = GY[k]
            if k + 1 < nb:
                gy += My @ GZ[k + 1]
                run += Ma @ GZ[k + 1]
                gy[-2:] += run
            gg = GG[k]
            np.dot(W_o, gy, out=gg)
            if k == 0:
                break
            gl += Wl @ (gg * Ql[k])
            np.multiply(gg, Qc[k], out=GZ[k, :noh])
            t = Wstk @ (gl * dL[k])
            gh = t[:nlh]
            gl = t[nlh:]
            np.multiply(gh, Rc[k], out=GZ[k, lc])
            np.multiply(gh, Rp[k], out=GZ[k - 1, lp])
        gus = (GG * Qf) @ self.W_f.T
        gus[:-1] += GZ[1:] @ self.Wu.T
        return gus.reshape(-1, 2) / self.u_scale


class MPCOptimizer:
    r"""Projected AdaGrad on the cutting cost through a :class:`DeepMPCRollout`.

    AdaGrad (Duchi et al.): with :math:`G \leftarrow G + g^2` element-wise,
    :math:`U \leftarrow \mathrm{clip}(U - \eta\, g / (\sqrt{G} + \epsilon), \pm F_{max})`.
    ``new_context`` (once per block, when new measurements arrive) shifts the solution by the
    elapsed steps (the tail holds the last force: the warm start) and resets :math:`G`, so
    that each block's optimisation starts with full-size steps.

    Parameters
    ----------
    model
        A fitted DeepMPC.
    cost : CuttingCost
        Cost weights and force limits.
    horizon : int, default=100
        T, future steps optimised (1 s at 100 Hz); a multiple of the block size.
    learning_rate : float, default=1.0
        :math:`\eta` (N).
    eps : float, default=1e-8
        AdaGrad's :math:`\epsilon`.
    saw_starts : SawingStarts or None, default=None
        Sawing candidates for the start of each block's optimisation (None: the shifted plan
        alone, as in the study).
    """

    def __init__(
        self,
        model: DeepMPC,
        cost: CuttingCost | None = None,
        horizon: int = 100,
        learning_rate: float = 1.0,
        eps: float = 1e-8,
        saw_starts: SawingStarts | None = None,
    ) -> None:
        self.rollout = DeepMPCRollout(model)
        self.cost = cost if cost is not None else CuttingCost()
        B = self.rollout.B
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < B or horizon % B:
            raise ConfigError(f"horizon must be a positive multiple of {B} steps; got {horizon!r}")
        if not (isinstance(learning_rate, int | float) and learning_rate > 0):
            raise ConfigError(f"learning_rate must be a number > 0; got {learning_rate!r}")
        self.horizon = horizon
        self.learning_rate = float(learning_rate)
        self.eps = float(eps)
        self.U = np.zeros((horizon, 2))
        self.G = np.zeros((horizon, 2))
        self.u_prev = np.zeros(2)
        self.saw_center: float | None = self.cost.saw_center
        self.n_iter = 0
        self.saw_starts = saw_starts
        self._waves = None if saw_starts is None else saw_starts.waves(horizon)
        self.start_choice = -1  # index of the sawing candidate chosen at the last context

    def new_context(
        self, past_x: np.ndarray, past_u: np.ndarray, elapsed: int | None = None
    ) -> None:
        """New measurements: warm the latent on them, shift the solution by ``elapsed``."""
        self.rollout.set_context(past_x, past_u)
        if self.saw_center is None:
            self.saw_center = float(np.asarray(past_x)[-1, 0])
        n = self.rollout.B if elapsed is None else int(elapsed)
        if n > 0:
            n = min(n, self.horizon)
            self.U = np.concatenate([self.U[n:], np.repeat(self.U[-1:], n, axis=0)])
        self.G[:] = 0.0
        self.u_prev = np.asarray(past_u, dtype=np.float64)[-1].copy()
        if self._waves is not None:
            self._choose_start()

    def _choose_start(self) -> None:
        # the shifted plan against the sawing candidates, by the model's cost (forward only)
        lo, hi = self.cost.bounds()
        best, best_cost = -1, self.cost_and_grad(self.U, grad=False)[0]
        cand = self.U.copy()
        for i, wave in enumerate(self._waves):
            cand[:, 0] = np.clip(wave, lo[0], hi[0])
            c = self.cost_and_grad(cand, grad=False)[0]
            if c < best_cost:
                best, best_cost = i, c
        if best >= 0:
            self.U[:, 0] = np.clip(self._waves[best], lo[0], hi[0])
        self.start_choice = best

    def initialise(self, U: np.ndarray) -> None:
        """Set the current solution (T, 2), clipped to the limits (NaN or inf: a DataError,
        which the clip would pass on or turn into a full push)."""
        U = np.asarray(U)
        if U.shape != (self.horizon, 2):
            raise DataError(f"a solution must be ({self.horizon}, 2); got {U.shape}")
        U = finite_array(U, "U", "MPCOptimizer.initialise")
        lo, hi = self.cost.bounds()
        self.U = np.clip(U, lo, hi)

    def cost_and_grad(
        self, U: np.ndarray, grad: bool = True
    ) -> tuple[float, np.ndarray | None, np.ndarray]:
        """Cost, its gradient with respect to U (None when ``grad`` is False), and the
        predicted positions."""
        c = self.cost
        P, cache = self.rollout._forward(U)
        T = len(U)
        total = P[:, 1].sum() + c.gamma * P[-1, 1]
        dx = P[:, 0] - (self.saw_center if self.saw_center is not None else P[0, 0])
        excess = np.maximum(0.0, np.abs(dx) - c.saw_range + c.saw_margin)
        total += c.beta * float(excess @ excess)
        # smoothing: first differences from the force being applied now, second differences
        ext = np.vstack([self.u_prev, U])
        d1 = np.diff(ext, axis=0)
        d2 = ext[2:] - 2.0 * ext[1:-1] + ext[:-2]
        total += c.w_first * float((d1**2).sum()) + c.w_second * float((d2**2).sum())
        total += c.w_l2 * float((U**2).sum())
        over = None
        if c.rate_x is not None or c.rate_z is not None:
            r = np.array([np.inf if c.rate_x is None else c.rate_x,
                          np.inf if c.rate_z is None else c.rate_z])  # fmt: skip
            over = np.maximum(0.0, np.abs(d1) - r) * np.sign(d1)
            total += c.w_rate * float((over**2).sum())
        if not grad:
            return float(total), None, P
        gP = np.zeros((T, 2))
        gP[:, 1] = 1.0
        gP[-1, 1] += c.gamma
        gP[:, 0] = 2.0 * c.beta * excess * np.sign(dx)
        gU = self.rollout._backward(cache, gP)
        last = np.zeros((1, 2))
        gU += 2.0 * c.w_first * (d1 - np.vstack([d1[1:], last]))
        g2 = np.zeros_like(ext)
        g2[2:] += d2
        g2[1:-1] -= 2.0 * d2
        g2[:-2] += d2
        gU += 2.0 * c.w_second * g2[1:]
        if over is not None:
            gU += 2.0 * c.w_rate * (over - np.vstack([over[1:], last]))
        gU += 2.0 * c.w_l2 * U
        return float(total), gU, P

    def step(self, n_iter: int = 1) -> float:
        """Run ``n_iter`` projected AdaGrad iterations; the cost before the last one."""
        lo, hi = self.cost.bounds()
        cost = math.nan
        for _ in range(n_iter):
            cost, g, _ = self.cost_and_grad(self.U)
            self.G += g * g
            self.U -= self.learning_rate * g / (np.sqrt(self.G) + self.eps)
            np.clip(self.U, lo, hi, out=self.U)
            self.n_iter += 1
        return cost
