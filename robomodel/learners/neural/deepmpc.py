r"""DeepMPC: a recurrent conditional deep model of dynamics with latent material properties.

Lenz, Knepper and Saxena, "DeepMPC: Learning Deep Latent Features for Model Predictive
Control", RSS 2015. The model predicts the positions of the next block of ``B`` samples from
the current block's positions and forces, the next block's forces and a latent state carried
from block to block by transforming recurrent units (TRUs). It is trained in three phases:
sparse auto-encoder pre-training of the TRUs, one-block prediction without recurrence, and
warm-latent multi-step recurrent training through time, each by L-BFGS.

Training and batched prediction run in PyTorch (float32, one thread by default); the learned
weights are exported in float64 by :meth:`DeepMPC.weights` for the hand-written NumPy rollout
and gradient that model-predictive control uses (:mod:`robomodel.control.mpc`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, ClassVar

import numpy as np
import torch
from sklearn.base import BaseEstimator

from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.learners._params import Boolean, Constraints, Integer, Real, check_params
from robomodel.learners._validation import check_values, checked_predictions, in_range
from robomodel.saving import Saveable
from robomodel.threads import torch_threads

__all__ = ["DeepMPC", "deepmpc_variant"]

# Parameter names and what each multiplies (rows) -> produces (columns).
_PARAMS = (
    "W_c", "b_c", "W_f", "b_f", "W_l", "b_l", "W_o", "b_o",
    "W_lc", "b_lc", "W_lp", "b_lp", "W_lo", "b_lo", "W_ll",
)  # fmt: skip
_TRU = ("W_lc", "b_lc", "W_lp", "b_lp", "W_lo", "b_lo")
_DECAYED = ("W_c", "W_f", "W_l", "W_o", "W_lc", "W_lp", "W_lo", "W_ll")
_PROGRESS_EVERY = 25  # loss evaluations between progress reports


def _check_pair(x: Any, u: Any, where: str) -> tuple[np.ndarray, np.ndarray]:
    try:
        xa = np.asarray(x, dtype=np.float64)
        ua = np.asarray(u, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise DataError(
            f"positions and forces must be numeric arrays ({err})", field=where
        ) from err
    if xa.ndim != 2 or xa.shape[1] != 2:
        raise DataError(f"positions must have shape (T, 2); got {xa.shape}", field=where)
    if ua.shape != xa.shape:
        raise DataError(
            f"forces must have the positions' shape {xa.shape}; got {ua.shape}", field=where
        )
    for name, a in (("positions", xa), ("forces", ua)):
        check_values(a, name, field=where)
    return xa, ua


class DeepMPC(Saveable, BaseEstimator):
    r"""Recurrent conditional deep predictive model of blocks of (positions, forces).

    Time is cut into blocks of ``block_size`` = B samples. For block :math:`b` the visible
    features are :math:`v^{(b)} = (\tilde X_b, \tilde U_b, \tilde a_b)`: the block's
    positions relative to its last one, :math:`a_b`, in standardised units; its standardised
    forces; and :math:`a_b` itself, standardised (so the model knows the depth but its
    predictions do not depend on where the cut started). With :math:`\sigma` the logistic
    function, the next block's positions relative to :math:`a_b` are (eqs. 3-6 of the study)

    .. math::

        h^{c} = \sigma(W_c v^{(b)} + b_c),\quad h^{f} = \sigma(W_f u^{(b+1)} + b_f),\quad
        h^{l} = \sigma(W_l l^{(b)} + b_l),\quad
        \hat x^{(b+1)}_j = \textstyle\sum_i W_o[i, j]\, h^{c}_i h^{f}_i h^{l}_i + b_{o,j}

    and the latent state follows the transforming recurrent units (eqs. 7-9)

    .. math::

        l^{(b)} = \sigma\big(W_{lo}\,(\sigma(W_{lc} v^{(b)} + b_{lc}) \odot
        \sigma(W_{lp} v^{(b-1)} + b_{lp})) + b_{lo} + W_{ll}\, l^{(b-1)}\big),
        \quad l^{(0)} = 0 .

    Prediction is recurrent: a predicted block becomes the visible block of the next step.
    The study writes no biases; each linear map here has one (the usual convention).

    Learning (each phase by ``torch.optim.LBFGS`` with a strong-Wolfe line search, full
    batch, on standardised data, with an L2 penalty ``weight_decay`` on the weight matrices):

    1. *Sparse auto-encoder* (``pretrain``): the TRUs' non-recurrent weights
       :math:`W_{lc}, W_{lp}, W_{lo}` (and biases) encode a pair
       :math:`(v^{(b)}, v^{(b-1)})` into :math:`l` and a linear decoder (discarded after)
       reconstructs the pair; the loss is the mean squared reconstruction error plus
       ``sparsity_weight`` times :math:`\sum_j \mathrm{KL}(\rho \Vert \hat\rho_j)`, with
       :math:`\hat\rho_j` the mean activation of latent unit j and :math:`\rho` =
       ``sparsity_target`` (Ng's sparse auto-encoder).
    2. *One-block prediction* (``pretrain``): :math:`W_{ll}` held at zero, every parameter
       else minimises the squared error of :math:`\hat x^{(b+1)}` over all blocks b >= 1 of
       all cuts (eq. 10).
    3. *Warm-latent recurrent training* (``recurrent``): on windows of ``warmup_blocks`` + 1
       observed blocks and ``horizon_blocks`` future blocks, the latent state is propagated
       through the observed blocks without any penalty, then the model predicts the future
       blocks recurrently from the future forces and the squared error of all predicted
       positions (relative to the last observed one) is minimised, back-propagated through
       time, warm-up included.

    ``pretrain=False`` (``deepmpc-random-init``) skips phases 1 and 2 and starts phase 3 from
    the random initialisation; ``recurrent=False`` (``deepmpc-no-recurrence``) keeps
    :math:`W_{ll} = 0` and skips phase 3.

    Standardisation (from the training cuts, per axis): positions relative to the anchor,
    inputs and targets alike, are divided by the standard deviation ``x_scale_`` of the
    one-block-ahead displacement :math:`x^{(b+1)} - a_b` (not centred: a displacement's zero
    means "no motion"); forces and anchors are centred and scaled (``u_mean_``, ``u_scale_``,
    ``a_mean_``, ``a_scale_``). The loss is thus in units of ``x_scale_`` on each axis.

    Parameters
    ----------
    block_size : int, default=10
        B, samples per block (0.1 s at 100 Hz).
    n_latent_hidden, n_latent, n_output_hidden : int, default=50, 50, 100
        :math:`N_{lh}`, :math:`N_l`, :math:`N_{oh}` (the study's sizes).
    warmup_blocks : int, default=6
        :math:`B_w`, latent updates before the first penalised prediction in phase 3
        (the observed window is ``warmup_blocks + 1`` blocks: 0.7 s with the defaults).
    horizon_blocks : int, default=5
        Predicted blocks per window in phase 3 (0.5 s with the defaults).
    pretrain : bool, default=True
        Run phases 1 and 2.
    recurrent : bool, default=True
        Learn :math:`W_{ll}` and run phase 3.
    pretrain_iter, one_block_iter, recurrent_iter : int, default=200, 300, 2000
        L-BFGS iterations of phases 1, 2 and 3. Phase 3 is where the model learns to
        predict 0.5 s ahead, and it converges slowly: on the cutting bench's validation
        cuts the 0.5 s error was 2.58 mm after 300 iterations and 2.31 mm after 2000 (on
        8,000 windows).
    sparsity_target, sparsity_weight : float, default=0.1, 0.1
        :math:`\rho` and the weight of the KL sparsity term in phase 1.
    weight_decay : float, default=1e-5
        L2 coefficient on the weight matrices, every phase.
    max_rows : int, default=60000
        Block pairs used by phases 1 and 2 (a seeded subsample beyond that).
    max_windows : int, default=30000
        Windows used by phase 3 (a seeded subsample beyond that). The cutting bench's 1,040
        training cuts give 27,888 windows, so the default uses them all, as the recurrent
        baselines do: on its validation cuts the 0.5 s error fell from 2.31 mm (8,000
        windows) to 2.02 mm, and phase 3 took about 50 min of one core instead of 8.
    window_stride : int, default=1
        Blocks between the starts of consecutive phase-3 windows of one cut.
    history_size : int, default=20
        L-BFGS memory.
    n_threads : int or None, default=1
        Torch intra-op threads during fit and predict (restored afterwards).
    warm_start : bool, default=False
        When the model is already fitted, ``fit`` continues phase 3 from its weights for
        another ``recurrent_iter`` iterations (a fresh L-BFGS memory), keeping its
        standardisation and skipping phases 1 and 2; ``loss_curves_["recurrent"]`` grows.
        This is how to train longer without starting again (scikit-learn's convention).
    random_state : int or None, default=0
        Seeds the initialisation and the subsamples.

    Attributes
    ----------
    params_ : dict of str to torch.Tensor
        The weights (float32), named as in the equations above.
    x_scale_, u_mean_, u_scale_, a_mean_, a_scale_ : ndarray of shape (2,)
        Standardisation.
    loss_curves_ : dict of str to ndarray
        Training loss at every loss evaluation (one or more per L-BFGS iteration, with the
        line search) of each phase that ran (``"autoencoder"``, ``"one_block"``,
        ``"recurrent"``).
    n_train_windows_ : int
        Windows that phase 3 used.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> U = [rng.normal(0, 1, (200, 2)) for _ in range(8)]
    >>> X = [np.cumsum(np.cumsum(u, axis=0), axis=0) * 1e-4 for u in U]
    >>> m = DeepMPC(n_output_hidden=20, n_latent=8, n_latent_hidden=8, pretrain_iter=5,
    ...             one_block_iter=5, recurrent_iter=5).fit(X, U)
    >>> m.predict(np.stack([x[:70] for x in X]), np.stack([u[:70] for u in U]),
    ...           np.stack([u[70:120] for u in U])).shape
    (8, 50, 2)
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "block_size": [Integer(1, None)],
        "n_latent_hidden": [Integer(1, None)],
        "n_latent": [Integer(1, None)],
        "n_output_hidden": [Integer(1, None)],
        "warmup_blocks": [Integer(1, None)],
        "horizon_blocks": [Integer(1, None)],
        "pretrain": [Boolean()],
        "recurrent": [Boolean()],
        "pretrain_iter": [Integer(0, None)],
        "one_block_iter": [Integer(0, None)],
        "recurrent_iter": [Integer(0, None)],
        "sparsity_target": [Real(0, 1, closed="neither")],
        "sparsity_weight": [Real(0, None, closed="left")],
        "weight_decay": [Real(0, None, closed="left")],
        "max_rows": [Integer(1, None)],
        "max_windows": [Integer(1, None)],
        "window_stride": [Integer(1, None)],
        "history_size": [Integer(1, None)],
        "n_threads": [None, Integer(1, None)],
        "warm_start": [Boolean()],
        "random_state": [None, Integer(0, None)],  # a seed: torch draws from it too
    }

    def __init__(
        self,
        block_size: int = 10,
        *,
        n_latent_hidden: int = 50,
        n_latent: int = 50,
        n_output_hidden: int = 100,
        warmup_blocks: int = 6,
        horizon_blocks: int = 5,
        pretrain: bool = True,
        recurrent: bool = True,
        pretrain_iter: int = 200,
        one_block_iter: int = 300,
        recurrent_iter: int = 2000,
        sparsity_target: float = 0.1,
        sparsity_weight: float = 0.1,
        weight_decay: float = 1e-5,
        max_rows: int = 60000,
        max_windows: int = 30000,
        window_stride: int = 1,
        history_size: int = 20,
        n_threads: int | None = 1,
        warm_start: bool = False,
        random_state: int | None = 0,
    ) -> None:
        self.block_size = block_size
        self.n_latent_hidden = n_latent_hidden
        self.n_latent = n_latent
        self.n_output_hidden = n_output_hidden
        self.warmup_blocks = warmup_blocks
        self.horizon_blocks = horizon_blocks
        self.pretrain = pretrain
        self.recurrent = recurrent
        self.pretrain_iter = pretrain_iter
        self.one_block_iter = one_block_iter
        self.recurrent_iter = recurrent_iter
        self.sparsity_target = sparsity_target
        self.sparsity_weight = sparsity_weight
        self.weight_decay = weight_decay
        self.max_rows = max_rows
        self.max_windows = max_windows
        self.window_stride = window_stride
        self.history_size = history_size
        self.n_threads = n_threads
        self.warm_start = warm_start
        self.random_state = random_state

    # ------------------------------------------------------------------ validation
    def _check_params(self) -> None:
        check_params(self)
        if not self.pretrain and not self.recurrent:
            raise ConfigError("pretrain=False and recurrent=False leave nothing to train")

    # ------------------------------------------------------------------ sizes
    @property
    def n_x_(self) -> int:
        """Numbers per block of positions (and of forces): 2 B."""
        return 2 * int(self.block_size)

    @property
    def n_v_(self) -> int:
        """Visible features per block: relative positions, forces, anchor (4 B + 2)."""
        return 4 * int(self.block_size) + 2

    # ------------------------------------------------------------------ features
    def _blocks(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cut (T, 2) arrays into full blocks (trailing samples dropped).

        Returns V (nb, n_v) visible features, Uf (nb, 2B) standardised forces, and
        A (nb, 2) anchors (last position of each block, metres).
        """
        B = int(self.block_size)
        nb = len(x) // B
        xb = x[: nb * B].reshape(nb, B, 2)
        ub = u[: nb * B].reshape(nb, B, 2)
        anchor = xb[:, -1, :]
        rel = (xb - anchor[:, None, :]) / self.x_scale_
        us = (ub - self.u_mean_) / self.u_scale_
        ab = (anchor - self.a_mean_) / self.a_scale_
        V = np.concatenate([rel.reshape(nb, -1), us.reshape(nb, -1), ab], axis=1)
        return V, us.reshape(nb, -1), anchor

    def _fit_standardisation(self, X: list[np.ndarray], U: list[np.ndarray]) -> None:
        B = int(self.block_size)
        disp, forces, anchors = [], [], []
        for x, u in zip(X, U, strict=True):
            nb = len(x) // B
            xb = x[: nb * B].reshape(nb, B, 2)
            anchors.append(xb[:, -1, :])
            disp.append((xb[1:] - xb[:-1, -1:, :]).reshape(-1, 2))
            forces.append(u[: nb * B])
        d = np.concatenate(disp)
        self.x_scale_ = _scale(np.sqrt(np.mean(d**2, axis=0)))
        f = np.concatenate(forces)
        self.u_mean_, self.u_scale_ = f.mean(axis=0), _scale(f.std(axis=0))
        a = np.concatenate(anchors)
        self.a_mean_, self.a_scale_ = a.mean(axis=0), _scale(a.std(axis=0))

    # ------------------------------------------------------------------ the network
    def _init_params(self, rng: np.random.Generator) -> dict[str, torch.Tensor]:
        nv, nx, nl, nlh, noh = (
            self.n_v_, self.n_x_, int(self.n_latent), int(self.n_latent_hidden),
            int(self.n_output_hidden),
        )  # fmt: skip

        def glorot(n_in: int, n_out: int) -> np.ndarray:
            r = math.sqrt(6.0 / (n_in + n_out))
            return rng.uniform(-r, r, size=(n_in, n_out))

        p = {
            "W_c": glorot(nv, noh), "b_c": np.zeros(noh),
            "W_f": glorot(nx, noh), "b_f": np.zeros(noh),
            "W_l": glorot(nl, noh), "b_l": np.zeros(noh),
            # the product of three sigmoids is about 1/8: scale the output weights up to match
            "W_o": 8.0 * glorot(noh, nx) / math.sqrt(noh), "b_o": np.zeros(nx),
            "W_lc": glorot(nv, nlh), "b_lc": np.zeros(nlh),
            "W_lp": glorot(nv, nlh), "b_lp": np.zeros(nlh),
            "W_lo": glorot(nlh, nl), "b_lo": np.zeros(nl),
            "W_ll": np.zeros((nl, nl)),
        }  # fmt: skip
        return {k: torch.tensor(v, dtype=torch.float32) for k, v in p.items()}

    @staticmethod
    def _tru(
        p: dict[str, torch.Tensor], v: torch.Tensor, v_prev: torch.Tensor, l_prev: torch.Tensor
    ) -> torch.Tensor:
        h = torch.sigmoid(v @ p["W_lc"] + p["b_lc"]) * torch.sigmoid(v_prev @ p["W_lp"] + p["b_lp"])
        return torch.sigmoid(h @ p["W_lo"] + p["b_lo"] + l_prev @ p["W_ll"])

    @staticmethod
    def _out(
        p: dict[str, torch.Tensor], v: torch.Tensor, u_next: torch.Tensor, latent: torch.Tensor
    ) -> torch.Tensor:
        hc = torch.sigmoid(v @ p["W_c"] + p["b_c"])
        hf = torch.sigmoid(u_next @ p["W_f"] + p["b_f"])
        hl = torch.sigmoid(latent @ p["W_l"] + p["b_l"])
        return (hc * hf * hl) @ p["W_o"] + p["b_o"]

    def _rollout(
        self, p: dict[str, torch.Tensor], V: torch.Tensor, Uf: torch.Tensor
    ) -> torch.Tensor:
        """Warm the latent through observed blocks V (N, Pb, n_v), predict Hb blocks.

        Uf (N, Hb, 2B) holds the future blocks' standardised forces. Returns the predicted
        positions relative to the last observed one, in units of ``x_scale_``: (N, Hb, B, 2).
        """
        N, Pb, _ = V.shape
        B, nx = int(self.block_size), self.n_x_
        latent = V.new_zeros(N, int(self.n_latent))
        for b in range(1, Pb):
            latent = self._tru(p, V[:, b], V[:, b - 1], latent)
        ratio = torch.as_tensor(self.x_scale_ / self.a_scale_, dtype=V.dtype)
        v, anchor0 = V[:, -1], V[:, -1, -2:]
        offset = V.new_zeros(N, 1, 2)  # predicted anchor relative to the last observed one
        out = []
        for k in range(Uf.shape[1]):
            y = self._out(p, v, Uf[:, k], latent).view(N, B, 2)
            pos = y + offset
            out.append(pos)
            if k + 1 == Uf.shape[1]:
                break
            rel = (y - y[:, -1:, :]).reshape(N, nx)
            offset = pos[:, -1:, :]
            v_new = torch.cat([rel, Uf[:, k], anchor0 + offset[:, 0, :] * ratio], dim=1)
            latent = self._tru(p, v_new, v, latent)
            v = v_new
        return torch.stack(out, dim=1)

    # ------------------------------------------------------------------ optimisation
    def _lbfgs(
        self,
        tensors: list[torch.Tensor],
        loss_fn: Callable[[], torch.Tensor],
        n_iter: int,
        label: str,
        progress: Callable[[str], None] | None,
    ) -> np.ndarray:
        """Run L-BFGS on ``tensors`` for ``n_iter`` iterations; the loss at each evaluation.

        ``progress`` hears ``label``, the evaluations so far and the loss every
        ``_PROGRESS_EVERY`` evaluations.
        """
        if n_iter == 0:
            return np.empty(0)
        for t in tensors:
            t.requires_grad_(True)
        max_eval = int(n_iter) * 5 // 4 + 1
        opt = torch.optim.LBFGS(
            tensors,
            lr=1.0,
            max_iter=int(n_iter),
            max_eval=max_eval,
            history_size=int(self.history_size),
            tolerance_grad=1e-9,
            tolerance_change=1e-12,
            line_search_fn="strong_wolfe",
        )
        curve: list[float] = []

        def closure() -> torch.Tensor:
            opt.zero_grad(set_to_none=True)
            loss = loss_fn()
            if not torch.isfinite(loss):
                raise ModelError("DeepMPC training diverged (non-finite loss)")
            loss.backward()
            curve.append(float(loss.detach()))
            if progress is not None and len(curve) % _PROGRESS_EVERY == 1:
                progress(
                    f"{label}: evaluation {len(curve)} of at most {max_eval}, loss {curve[-1]:.4g}"
                )
            return loss

        opt.step(closure)
        for t in tensors:
            t.requires_grad_(False)
        return np.array(curve)

    def _decay(self, p: dict[str, torch.Tensor], names: Sequence[str]) -> torch.Tensor:
        wd = float(self.weight_decay)
        total = sum((p[k] ** 2).sum() for k in names if k in _DECAYED)
        return 0.5 * wd * total

    def _phase_autoencoder(
        self,
        p: dict[str, torch.Tensor],
        v: torch.Tensor,
        v_prev: torch.Tensor,
        rng: np.random.Generator,
        progress: Callable[[str], None] | None,
    ) -> np.ndarray:
        nl, nv = int(self.n_latent), self.n_v_
        r = math.sqrt(6.0 / (nl + 2 * nv))
        dec_w = torch.tensor(rng.uniform(-r, r, (nl, 2 * nv)), dtype=torch.float32)
        dec_b = torch.zeros(2 * nv)
        target = torch.cat([v, v_prev], dim=1)
        rho = float(self.sparsity_target)
        zero = torch.zeros(1, nl)

        def loss() -> torch.Tensor:
            latent = self._tru(p, v, v_prev, zero)
            recon = latent @ dec_w + dec_b
            mse = 0.5 * ((recon - target) ** 2).sum(dim=1).mean()
            rho_hat = latent.mean(dim=0).clamp(1e-6, 1 - 1e-6)
            kl = rho * torch.log(rho / rho_hat) + (1 - rho) * torch.log((1 - rho) / (1 - rho_hat))
            decay = self._decay(p, _TRU) + 0.5 * float(self.weight_decay) * (dec_w**2).sum()
            return mse + float(self.sparsity_weight) * kl.sum() + decay

        return self._lbfgs(
            [p[k] for k in _TRU] + [dec_w, dec_b],
            loss,
            int(self.pretrain_iter),
            "phase 1 of 3, sparse auto-encoder",
            progress,
        )

    def _phase_one_block(
        self, p: dict[str, torch.Tensor], v: torch.Tensor, v_prev: torch.Tensor,
        u_next: torch.Tensor, y: torch.Tensor, progress: Callable[[str], None] | None,
    ) -> np.ndarray:  # fmt: skip
        names = [k for k in _PARAMS if k != "W_ll"]
        zero = torch.zeros(1, int(self.n_latent))

        def loss() -> torch.Tensor:
            latent = self._tru(p, v, v_prev, zero)
            pred = self._out(p, v, u_next, latent)
            return 0.5 * ((pred - y) ** 2).sum(dim=1).mean() + self._decay(p, names)

        return self._lbfgs(
            [p[k] for k in names],
            loss,
            int(self.one_block_iter),
            "phase 2 of 3, one-block prediction",
            progress,
        )

    def _phase_recurrent(
        self,
        p: dict[str, torch.Tensor],
        V: torch.Tensor,
        Uf: torch.Tensor,
        Y: torch.Tensor,
        progress: Callable[[str], None] | None,
    ) -> np.ndarray:
        def loss() -> torch.Tensor:
            pred = self._rollout(p, V, Uf)
            err = 0.5 * ((pred - Y) ** 2).sum(dim=(2, 3)).mean(dim=0).sum()
            return err / Y.shape[1] + self._decay(p, _PARAMS)

        return self._lbfgs(
            [p[k] for k in _PARAMS],
            loss,
            int(self.recurrent_iter),
            "phase 3 of 3, recurrent training",
            progress,
        )

    # ------------------------------------------------------------------ fitting
    def fit(
        self,
        X: Sequence[Any],
        U: Sequence[Any],
        *,
        progress: Callable[[str], None] | None = None,
    ) -> DeepMPC:
        """Learn from cuts: one (T_i, 2) position array (m) and one force array (N) per cut.

        ``progress``, if given, is called with a line of text (phase, loss evaluations, loss)
        now and then: phase 3 takes many minutes on the cutting bench's data.

        Cuts shorter than two blocks are skipped by phases 1-2 and cuts shorter than
        ``warmup_blocks + 1 + horizon_blocks`` blocks by phase 3.

        Returns
        -------
        self : DeepMPC
        """
        self._check_params()
        if isinstance(X, np.ndarray) and X.ndim == 2:
            raise DataError("fit takes a list of (T, 2) arrays, one per cut; got one array")
        if len(X) != len(U):
            raise DataError(f"{len(X)} position arrays but {len(U)} force arrays")
        if len(X) == 0:
            raise DataError("fit needs at least one cut")
        pairs = [_check_pair(x, u, f"cut {i}") for i, (x, u) in enumerate(zip(X, U, strict=True))]
        Xs = [x for x, _ in pairs]
        Us = [u for _, u in pairs]
        B = int(self.block_size)
        if max(len(x) for x in Xs) < 3 * B:
            raise DataError(f"every cut is shorter than three blocks ({3 * B} samples)")
        warm = self.warm_start and hasattr(self, "params_")
        if warm and not self.recurrent:
            raise ConfigError("warm_start continues phase 3, which recurrent=False skips")
        if not warm:  # a warm start keeps the scales its weights were learned in
            self._fit_standardisation(Xs, Us)
        rng = np.random.default_rng(self.random_state)

        rows_v, rows_vp, rows_un, rows_y = [], [], [], []
        win_v, win_u, win_y = [], [], []
        Pb, Hb, stride = (
            int(self.warmup_blocks) + 1,
            int(self.horizon_blocks),
            int(self.window_stride),
        )
        pretraining = self.pretrain and not warm  # phases 1-2 need block pairs
        for x, u in zip(Xs, Us, strict=True):
            V, Ub, A = self._blocks(x, u)
            nb = len(V)
            if pretraining and nb >= 3:
                rows_v.append(V[1:-1])
                rows_vp.append(V[:-2])
                rows_un.append(Ub[2:])
                xb = x[: nb * B].reshape(nb, B, 2)
                rows_y.append(((xb[2:] - A[1:-1, None, :]) / self.x_scale_).reshape(nb - 2, -1))
            for s in range(0, nb - Pb - Hb + 1, stride):
                win_v.append(V[s : s + Pb])
                win_u.append(Ub[s + Pb : s + Pb + Hb])
                fut = x[(s + Pb) * B : (s + Pb + Hb) * B].reshape(Hb, B, 2)
                win_y.append((fut - A[s + Pb - 1]) / self.x_scale_)
        if self.recurrent and not win_v:
            raise DataError(
                f"no cut is long enough for a training window of {Pb + Hb} blocks "
                f"({(Pb + Hb) * B} samples)"
            )

        def subsample(arrays: list[np.ndarray], cap: int) -> list[torch.Tensor]:
            n = len(arrays[0])
            idx = np.sort(rng.choice(n, cap, replace=False)) if n > cap else np.arange(n)
            return [torch.tensor(a[idx], dtype=torch.float32) for a in arrays]

        with torch_threads(self.n_threads):
            if warm:
                p = {k: t.clone() for k, t in self.params_.items()}
                previous = self.loss_curves_.get("recurrent", np.empty(0))
            else:
                p = self._init_params(rng)
                self.loss_curves_, previous = {}, np.empty(0)
            if pretraining:
                v, vp, un, y = subsample(
                    [np.concatenate(a) for a in (rows_v, rows_vp, rows_un, rows_y)],
                    int(self.max_rows),
                )
                self.loss_curves_["autoencoder"] = self._phase_autoencoder(p, v, vp, rng, progress)
                self.loss_curves_["one_block"] = self._phase_one_block(p, v, vp, un, y, progress)
            self.n_train_windows_ = 0
            if self.recurrent:
                V, Uf, Y = subsample(
                    [np.stack(win_v), np.stack(win_u), np.stack(win_y)], int(self.max_windows)
                )
                self.n_train_windows_ = len(V)
                curve = self._phase_recurrent(p, V, Uf, Y, progress)
                self.loss_curves_["recurrent"] = np.concatenate([previous, curve])
        self.params_ = {k: t.detach().clone() for k, t in p.items()}
        return self

    # ------------------------------------------------------------------ prediction
    def _check_fitted(self) -> None:
        if not hasattr(self, "params_"):
            raise ModelError("this DeepMPC is not fitted yet: call fit(X, U) first")

    def predict(self, past_x: Any, past_u: Any, future_u: Any) -> np.ndarray:
        """Predict future positions from past positions and forces and future forces.

        Parameters
        ----------
        past_x, past_u : array-like of shape (N, P, 2)
            Past positions (m) and forces (N), P >= 2 B. Only the last full blocks are
            used when P is not a multiple of B.
        future_u : array-like of shape (N, H, 2)
            Future forces; the last one is held to fill a partial last block.

        Returns
        -------
        future_x : ndarray of shape (N, H, 2)
            Predicted positions (m), float64.
        """
        self._check_fitted()
        px, pu, fu = (np.asarray(a, dtype=np.float64) for a in (past_x, past_u, future_u))
        B = int(self.block_size)
        if px.ndim != 3 or px.shape[2] != 2 or pu.shape != px.shape:
            raise DataError(
                f"past_x and past_u must both have shape (N, P, 2); got {px.shape}, {pu.shape}"
            )
        if fu.ndim != 3 or fu.shape[2] != 2 or fu.shape[0] != px.shape[0] or fu.shape[1] < 1:
            raise DataError(f"future_u must have shape ({px.shape[0]}, H >= 1, 2); got {fu.shape}")
        if px.shape[1] < 2 * B:
            raise DataError(f"the past must hold at least two blocks ({2 * B} samples); "
                            f"got {px.shape[1]}")  # fmt: skip
        for name, a in (("past_x", px), ("past_u", pu), ("future_u", fu)):
            if not in_range(a):  # one dot product; only then find the sequence and row
                for n, seq in enumerate(a):
                    check_values(seq, f"{name}[{n}]")
        N, P, _ = px.shape
        H = fu.shape[1]
        pb = P // B
        px, pu = px[:, P - pb * B :], pu[:, P - pb * B :]
        hb = -(-H // B)
        if hb * B > H:
            fu = np.concatenate([fu, np.repeat(fu[:, -1:], hb * B - H, axis=1)], axis=1)
        V = np.stack([self._blocks(x, u)[0] for x, u in zip(px, pu, strict=True)])
        Uf = ((fu - self.u_mean_) / self.u_scale_).reshape(N, hb, -1)
        with torch_threads(self.n_threads), torch.inference_mode():
            rel = self._rollout(
                self.params_,
                torch.tensor(V, dtype=torch.float32),
                torch.tensor(Uf, dtype=torch.float32),
            ).numpy()
        pos = rel.astype(np.float64).reshape(N, hb * B, 2) * self.x_scale_ + px[:, -1:, :]
        return checked_predictions(pos[:, :H], "DeepMPC (float32)", field="past_x")

    def weights(self) -> dict[str, np.ndarray]:
        """The learned weights and the standardisation as float64 NumPy arrays (copies)."""
        self._check_fitted()
        w = {k: t.numpy().astype(np.float64) for k, t in self.params_.items()}
        for k in ("x_scale_", "u_mean_", "u_scale_", "a_mean_", "a_scale_"):
            w[k.rstrip("_")] = np.array(getattr(self, k), dtype=np.float64)
        return w

    # ------------------------------------------------------------------ saving
    def _state_to_save(self) -> dict[str, Any]:
        """Everything but the torch tensors, plus them as float32 arrays (no pickle)."""
        state = {k: v for k, v in vars(self).items() if k != "params_"}
        if "params_" in vars(self):
            state["params_arrays_"] = {k: t.numpy().copy() for k, t in self.params_.items()}
        return state

    def _after_load(self) -> None:
        arrays = self.__dict__.pop("params_arrays_", None)
        if arrays is None:
            return
        if set(arrays) != set(_PARAMS):
            raise ModelError(f"a saved DeepMPC must hold the weights {sorted(_PARAMS)}")
        self.params_ = {k: torch.from_numpy(np.array(arrays[k], dtype=np.float32)) for k in _PARAMS}


def _scale(s: np.ndarray) -> np.ndarray:
    s = np.array(s, dtype=np.float64)
    s[~(s > 1e-12)] = 1.0
    return s


def deepmpc_variant(name: str, **overrides: Any) -> DeepMPC:
    """The model under its benchmark name: ``deepmpc``, ``deepmpc-no-recurrence`` or
    ``deepmpc-random-init`` (``overrides`` set other hyperparameters)."""
    flags = {
        "deepmpc": {},
        "deepmpc-no-recurrence": {"recurrent": False},
        "deepmpc-random-init": {"pretrain": False},
    }
    if name not in flags:
        raise ConfigError(f"unknown DeepMPC variant {name!r}; choose one of {sorted(flags)}")
    return DeepMPC(**{**flags[name], **overrides})
