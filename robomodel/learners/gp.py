"""Gaussian-process regression: exact or sparse (SGPR), fitted with GPyTorch, predicted in NumPy.

One independent GP per output column (a GPyTorch batch of ``k`` GPs, each with its own
hyperparameters), zero mean on standardised targets, an ARD squared-exponential kernel with an
output scale, and Gaussian observation noise with a lower bound. Hyperparameters maximise the
exact log marginal likelihood (``method="exact"``) or Titsias' collapsed variational bound of a
sparse inducing-point GP (``method="sparse"``, GPyTorch's ``InducingPointKernel``). After ``fit``
everything prediction needs is cached as NumPy arrays, so ``predict`` never calls torch and a
single-row predict (a recursive rollout calls it once per step) costs tens of microseconds.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, ClassVar, Literal

import gpytorch
import numpy as np
import torch
from linear_operator.utils.cholesky import psd_safe_cholesky
from linear_operator.utils.errors import NanError, NotPSDError
from sklearn.base import BaseEstimator, MultiOutputMixin, RegressorMixin
from sklearn.cluster import KMeans
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils.validation import check_is_fitted

from robomodel.errors import ModelError
from robomodel.learners._columns import standardisation
from robomodel.learners._params import (
    RANDOM_STATE,
    Constraints,
    Integer,
    Options,
    Real,
    check_params,
)
from robomodel.learners._validation import checked_predictions, validated_x, validated_xy
from robomodel.saving import Saveable

__all__ = ["GaussianProcess"]

_DTYPE = torch.float64
# Largest matrix GPyTorch may factor by Cholesky instead of CG/Lanczos: always Cholesky, so the
# marginal likelihood and its gradient are exact and runs are bit-for-bit repeatable.
_MAX_CHOLESKY = 10**9
# Elements per (k, rows, M) kernel block in predict/fit chunks (about 16 MB of float64).
_CHUNK_ELEMENTS = 2**21


class _BatchGP(gpytorch.models.ExactGP):
    """A batch of ``k`` independent zero-mean GPs with ARD RBF kernels (optionally SGPR)."""

    def __init__(
        self,
        train_x: torch.Tensor,
        train_y: torch.Tensor,
        likelihood: gpytorch.likelihoods.GaussianLikelihood,
        inducing_points: torch.Tensor | None,
    ) -> None:
        super().__init__(train_x, train_y, likelihood)
        batch = torch.Size([train_y.shape[0]])
        self.mean_module = gpytorch.means.ZeroMean(batch_shape=batch)
        rbf = gpytorch.kernels.RBFKernel(ard_num_dims=train_x.shape[-1], batch_shape=batch)
        scaled = gpytorch.kernels.ScaleKernel(rbf, batch_shape=batch)
        if inducing_points is None:
            self.covar_module = scaled
        else:
            self.covar_module = gpytorch.kernels.InducingPointKernel(
                scaled, inducing_points, likelihood
            )

    @property
    def scaled_kernel(self) -> gpytorch.kernels.ScaleKernel:
        """The ScaleKernel(RBF) of every output (the base kernel under SGPR)."""
        cm = self.covar_module
        return cm.base_kernel if isinstance(cm, gpytorch.kernels.InducingPointKernel) else cm

    def forward(self, x: torch.Tensor) -> gpytorch.distributions.MultivariateNormal:
        return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))


def _build_gpytorch(
    x: torch.Tensor,
    y: torch.Tensor,
    inducing_points: torch.Tensor | None,
    noise_lower_bound: float,
    lengthscale: torch.Tensor,
    outputscale: torch.Tensor,
    noise: torch.Tensor,
) -> _BatchGP:
    """GPyTorch batch model on x (N, d), y (k, N) with the given hyperparameters, float64."""
    k = y.shape[0]
    likelihood = gpytorch.likelihoods.GaussianLikelihood(
        batch_shape=torch.Size([k]),
        noise_constraint=gpytorch.constraints.GreaterThan(noise_lower_bound),
    )
    model = _BatchGP(x, y, likelihood, inducing_points).to(_DTYPE)
    model.scaled_kernel.base_kernel.lengthscale = lengthscale.reshape(k, 1, -1)
    model.scaled_kernel.outputscale = outputscale
    likelihood.noise = noise.reshape(k, 1)
    return model


class _StopOptimisation(Exception):
    """Raised inside the optimiser closure when the objective turns non-finite."""


class GaussianProcess(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Independent Gaussian processes, one per output, exact or sparse (SGPR).

    Each standardised output :math:`j` is a zero-mean GP with an ARD squared-exponential kernel
    and Gaussian noise; the exact model predicts

    .. math::

        k_j(x, x') = s_j \exp\!\big(-\tfrac12 \textstyle\sum_l (x_l - x'_l)^2 / \ell_{jl}^2\big),
        \quad
        \mu_j(x_*) = k_j(x_*, X)\,(K_j + \sigma_j^2 I)^{-1} y_j,
        \quad
        \operatorname{var}_j(x_*) = k_j(x_*, x_*) - k_j(x_*, X)(K_j + \sigma_j^2 I)^{-1}
        k_j(X, x_*) + \sigma_j^2,

    and the sparse model replaces :math:`K_j` by the Nystroem approximation
    :math:`Q_j = K_{XU} K_{UU}^{-1} K_{UX}` on ``n_inducing`` inducing inputs :math:`U_j`
    (Titsias 2009, the collapsed bound; GPyTorch's ``InducingPointKernel``).

    Inputs and targets are standardised internally (mean 0, standard deviation 1 per column,
    statistics stored), so the lengthscales, output scales and noise are in standardised units.
    Hyperparameters (lengthscales :math:`\ell_j`, output scale :math:`s_j`, noise
    :math:`\sigma_j^2 \ge` ``noise_lower_bound``, and for SGPR the inducing inputs) maximise the
    sum over outputs of the exact log marginal likelihood, or Titsias' bound, with L-BFGS
    (strong-Wolfe line search) or Adam for ``max_iter`` iterations, starting from
    :math:`\ell = \sqrt d`, :math:`s = 1`, :math:`\sigma^2 = \max(10^{-2}, 2 \cdot` lower
    bound :math:`)`, inducing inputs at k-means centres (or a seeded subset) of the inputs.

    For speed the objective is maximised on a seeded random subset of at most
    ``max_opt_samples`` rows (all rows when ``None``); the posterior is then conditioned on all
    rows with those hyperparameters. The sparse predictive is Titsias' (that of the
    approximation whose bound was maximised): mean :math:`k_{*U}\Sigma K_{UX} y / \sigma^2`,
    latent variance :math:`k_{**} - Q_{**} + k_{*U}\Sigma k_{U*}` with
    :math:`\Sigma = (K_{UU} + \sigma^{-2} K_{UX} K_{XU})^{-1}`. Its mean is GPyTorch's eval-mode
    mean under ``gpytorch.settings.sgpr_diagonal_correction(False)``, whose variance however
    starts from :math:`Q_{**}` instead of :math:`k_{**}` (DTC: it falls to the noise far from
    the inducing inputs); GPyTorch's default (correction on) conditions on
    :math:`Q + \operatorname{diag}(K - Q)`, a FITC-like posterior.

    ``predict`` is pure NumPy on arrays cached in ``fit``: for each output the weights
    :math:`\alpha_j` of the mean :math:`\mu_j(x_*) = k_j(x_*, \cdot)\,\alpha_j` over the support
    points (the training inputs, or the inducing inputs) and factors :math:`F_j` of the variance.
    ``return_std=True`` gives the standard deviation of the noisy predictive
    :math:`y_*` (latent variance plus the noise :math:`\sigma_j^2`), in the targets' units.

    Parameters
    ----------
    method : {"auto", "exact", "sparse"}, default="auto"
        ``"auto"``: exact when the number of training rows is at most ``max_exact``, otherwise
        sparse.
    max_exact : int, default=1000
        Largest training set for which ``"auto"`` picks the exact GP. With ``k`` outputs one
        objective evaluation of the exact GP costs ``k`` Cholesky factorisations and their
        gradients, and the cache holds ``k * N**2`` floats (110 MB at ``N = 1000``, 14 outputs;
        a single-row ``return_std`` reads all of it), so the sparse GP takes over early.
    n_inducing : int, default=256
        Number of inducing inputs per output of the sparse GP (capped at the number of rows;
        with as many as rows the inducing inputs start at the rows themselves).
    inducing_init : {"kmeans", "random"}, default="kmeans"
        Initial inducing inputs: k-means centres of (a seeded subsample of at most
        ``20 * n_inducing``) training inputs, or a seeded random subset of the training inputs.
    max_opt_samples : int or None, default=1000
        Maximise the marginal likelihood on a seeded random subset of this many rows (``None``:
        all rows). The cost of one objective evaluation is about ``k * n * m**2`` (sparse) or
        ``k * n**3`` (exact) for ``n`` optimisation rows.
    optimizer : {"lbfgs", "adam"}, default="lbfgs"
        ``"lbfgs"``: ``torch.optim.LBFGS`` with a strong-Wolfe line search (at most
        ``max_iter`` iterations, ``1.25 * max_iter`` evaluations); ``"adam"``: ``max_iter``
        Adam steps of learning rate ``lr``.
    max_iter : int, default=50
        Optimiser iterations; 0 keeps the initial hyperparameters.
    lr : float, default=0.05
        Adam's learning rate (unused by L-BFGS, whose step comes from the line search).
    noise_lower_bound : float, default=1e-6
        Lower bound of every noise variance, in standardised target units (relative to each
        target's variance), so that the model never becomes an interpolating, singular GP.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the optimisation subset and the inducing-input initialisation; the same seed
        gives the same numbers.

    Attributes
    ----------
    method_ : {"exact", "sparse"}
        Which GP was fitted.
    n_inducing_ : int or None
        Inducing inputs per output (``None`` for the exact GP).
    n_opt_samples_ : int
        Rows on which the hyperparameters were optimised.
    n_iter_ : int
        Optimiser iterations run.
    log_marginal_likelihood_ : ndarray of shape (n_outputs,)
        Per-row log marginal likelihood (exact) or Titsias bound (sparse) of each output at the
        returned hyperparameters, on the optimisation rows, in standardised units.
    lengthscale_ : ndarray of shape (n_outputs, n_features)
        ARD lengthscales, in standardised input units.
    outputscale_ : ndarray of shape (n_outputs,)
        Signal variances, in standardised target units.
    noise_ : ndarray of shape (n_outputs,)
        Noise variances, in standardised target units.
    inducing_points_ : ndarray of shape (n_outputs, n_inducing_, n_features) or None
        Inducing inputs (standardised) of the sparse GP, ``None`` for the exact GP.
    x_mean_, x_scale_ : ndarray of shape (n_features,)
        Input standardisation (a column without spread gets scale max(1, |mean|)).
    y_mean_, y_scale_ : ndarray of shape (n_outputs,)
        Target standardisation.
    alpha_ : ndarray of shape (n_outputs, M)
        Mean weights over the M support points (training rows or inducing inputs).
    var_factor_ : ndarray of shape (n_outputs, M, P)
        Variance factors :math:`F_j`: latent variance :math:`= s_j - \sum_p
        \text{var\_sign\_}_p \big(k_j(x_*, \cdot) F_j\big)_p^2`.
    var_sign_ : ndarray of shape (P,)
        Signs of the variance factors' columns (+1 subtracts, -1 adds).
    support_t_, support_sq_, support_centre_ : ndarray
        Support points divided by each output's lengthscales and centred, transposed
        (n_outputs, n_features, M); their squared norms (n_outputs, M); the centres
        (n_outputs, n_features).
    n_features_in_ : int
        Number of input columns.
    y_ndim_ : int
        1 or 2: dimensionality of the fitted targets, which ``predict`` returns.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.gp import GaussianProcess
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-3, 3, size=(200, 1))
    >>> y = np.sin(X[:, 0]) + 0.01 * rng.standard_normal(200)
    >>> gp = GaussianProcess(max_iter=30).fit(X, y)
    >>> gp.method_
    'exact'
    >>> mean, std = gp.predict(np.array([[0.5]]), return_std=True)
    >>> bool(abs(mean[0] - np.sin(0.5)) < 0.05)
    True
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "method": [Options("auto", "exact", "sparse")],
        "max_exact": [Integer(1, None)],
        "n_inducing": [Integer(1, None)],
        "inducing_init": [Options("kmeans", "random")],
        "max_opt_samples": [None, Integer(1, None)],
        "optimizer": [Options("lbfgs", "adam")],
        "max_iter": [Integer(0, None)],
        "lr": [Real(0, None, closed="neither")],
        "noise_lower_bound": [Real(0, None, closed="neither")],
        "random_state": RANDOM_STATE,
    }

    def __init__(
        self,
        method: Literal["auto", "exact", "sparse"] = "auto",
        *,
        max_exact: int = 1000,
        n_inducing: int = 256,
        inducing_init: Literal["kmeans", "random"] = "kmeans",
        max_opt_samples: int | None = 1000,
        optimizer: Literal["lbfgs", "adam"] = "lbfgs",
        max_iter: int = 50,
        lr: float = 0.05,
        noise_lower_bound: float = 1e-6,
        random_state: int | np.random.Generator | None = 0,
    ) -> None:
        self.method = method
        self.max_exact = max_exact
        self.n_inducing = n_inducing
        self.inducing_init = inducing_init
        self.max_opt_samples = max_opt_samples
        self.optimizer = optimizer
        self.max_iter = max_iter
        self.lr = lr
        self.noise_lower_bound = noise_lower_bound
        self.random_state = random_state

    # ------------------------------------------------------------------ fitting
    def fit(self, X: Any, y: Any) -> GaussianProcess:
        """Fit the hyperparameters and cache the posterior.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Targets.

        Returns
        -------
        self : GaussianProcess
            The fitted estimator.
        """
        check_params(self)
        X, y = validated_xy(self, X, y, reset=True)
        y_ndim = y.ndim
        Y = y.reshape(len(y), -1)
        n, d = X.shape
        k = Y.shape[1]
        rng = np.random.default_rng(self.random_state)

        x_mean, x_scale = standardisation(X)
        y_mean, y_scale = standardisation(Y)
        Xs = (X - x_mean) / x_scale
        Ys = (Y - y_mean) / y_scale

        method = self.method
        if method == "auto":
            method = "exact" if n <= self.max_exact else "sparse"

        opt_idx = np.arange(n)
        if self.max_opt_samples is not None and n > self.max_opt_samples:
            opt_idx = np.sort(rng.choice(n, size=self.max_opt_samples, replace=False))

        inducing = None
        if method == "sparse":
            inducing = self._init_inducing(Xs, rng)
            inducing = np.broadcast_to(inducing, (k, *inducing.shape)).copy()

        x_opt = torch.as_tensor(Xs[opt_idx], dtype=_DTYPE)
        y_opt = torch.as_tensor(Ys[opt_idx].T.copy(), dtype=_DTYPE)
        z_t = None if inducing is None else torch.as_tensor(inducing, dtype=_DTYPE)
        noise0 = max(1e-2, 2.0 * self.noise_lower_bound)
        model = _build_gpytorch(
            x_opt,
            y_opt,
            z_t,
            float(self.noise_lower_bound),
            torch.full((k, d), math.sqrt(d), dtype=_DTYPE),
            torch.ones(k, dtype=_DTYPE),
            torch.full((k,), noise0, dtype=_DTYPE),
        )
        n_iter, lml = self._optimise(model, x_opt, y_opt)

        with torch.no_grad():
            kern = model.scaled_kernel
            self.lengthscale_ = kern.base_kernel.lengthscale.detach().reshape(k, d).numpy().copy()
            self.outputscale_ = kern.outputscale.detach().reshape(k).numpy().copy()
            self.noise_ = model.likelihood.noise.detach().reshape(k).numpy().copy()
            if method == "sparse":
                z = model.covar_module.inducing_points.detach().numpy().copy()
                self.inducing_points_ = z
            else:
                self.inducing_points_ = None
        self.method_ = method
        self.n_inducing_ = None if method == "exact" else int(self.inducing_points_.shape[1])
        self.n_opt_samples_ = len(opt_idx)
        self.n_iter_ = int(n_iter)
        self.log_marginal_likelihood_ = lml
        self.x_mean_, self.x_scale_ = x_mean, x_scale
        self.y_mean_, self.y_scale_ = y_mean, y_scale
        self.y_ndim_ = y_ndim
        self._cache_posterior(model.scaled_kernel, Xs, Ys)
        return self

    def _init_inducing(self, Xs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Initial inducing inputs (m, d), standardised."""
        n = len(Xs)
        m = min(self.n_inducing, n)
        if m == n:
            return Xs.copy()
        if self.inducing_init == "random":
            return Xs[np.sort(rng.choice(n, size=m, replace=False))].copy()
        # k-means on a subsample: 20 points per centre place them as well as all rows would,
        # at a fraction of the cost (N = 17,400, m = 256: 3.3 s on all rows).
        sub = Xs
        if n > 20 * m:
            sub = Xs[np.sort(rng.choice(n, size=20 * m, replace=False))]
        seed = int(rng.integers(2**31 - 1))
        with warnings.catch_warnings():
            # Fewer distinct points than centres: duplicates are harmless, the jitter of the
            # Cholesky and the optimiser separate them.
            warnings.simplefilter("ignore", ConvergenceWarning)
            km = KMeans(n_clusters=m, n_init=1, max_iter=100, random_state=seed).fit(sub)
        return np.ascontiguousarray(km.cluster_centers_, dtype=np.float64)

    def _optimise(
        self, model: _BatchGP, x: torch.Tensor, y: torch.Tensor
    ) -> tuple[int, np.ndarray]:
        """Maximise the summed marginal likelihood; return (iterations, per-output lml)."""
        model.train()
        mll = gpytorch.mlls.ExactMarginalLogLikelihood(model.likelihood, model)
        params = [p for p in model.parameters() if p.requires_grad]
        best: dict[str, Any] = {"loss": math.inf, "state": None, "lml": None}

        def objective() -> torch.Tensor:
            lml = mll(model(x), y)  # (k,), per row
            loss = -lml.sum()
            if not torch.isfinite(loss):
                raise _StopOptimisation
            if loss.item() < best["loss"]:
                best["loss"] = loss.item()
                best["state"] = {n: t.detach().clone() for n, t in model.state_dict().items()}
                best["lml"] = lml.detach().numpy().copy()
            return loss

        n_iter = 0
        # Exact: Cholesky, never CG/Lanczos. SGPR: GPyTorch's Woodbury path (O(k n m^2)) is
        # used whatever this setting; fast_computations must stay on, or log_prob densifies
        # the (n, n) low-rank covariance and costs O(k n^3).
        with gpytorch.settings.max_cholesky_size(_MAX_CHOLESKY):
            try:
                if self.max_iter > 0 and self.optimizer == "lbfgs":
                    opt = torch.optim.LBFGS(
                        params,
                        lr=1.0,
                        max_iter=self.max_iter,
                        max_eval=int(1.25 * self.max_iter) + 1,
                        history_size=20,
                        line_search_fn="strong_wolfe",
                    )

                    def closure() -> torch.Tensor:
                        opt.zero_grad()
                        loss = objective()
                        loss.backward()
                        return loss

                    opt.step(closure)
                    n_iter = int(opt.state[params[0]].get("n_iter", 0))
                else:
                    if self.max_iter > 0:
                        opt = torch.optim.Adam(params, lr=self.lr)
                        for n_iter in range(1, self.max_iter + 1):  # noqa: B007
                            opt.zero_grad()
                            objective().backward()
                            opt.step()
                    # Adam's last step (or the initial values) has not been evaluated yet;
                    # L-BFGS's final point always has.
                    with torch.no_grad():
                        objective()
            except (_StopOptimisation, NotPSDError, NanError):
                warnings.warn(
                    "GaussianProcess: the marginal likelihood became non-finite during "
                    "optimisation; keeping the best hyperparameters found so far.",
                    ConvergenceWarning,
                    stacklevel=3,
                )
        if best["state"] is None:
            raise ModelError(
                "GaussianProcess: the marginal likelihood is not finite at the initial "
                "hyperparameters; check the inputs (duplicate rows with a tiny "
                "noise_lower_bound?)"
            )
        model.load_state_dict(best["state"])
        return n_iter, best["lml"]

    def _cache_posterior(
        self, kern: gpytorch.kernels.ScaleKernel, Xs: np.ndarray, Ys: np.ndarray
    ) -> None:
        """Cache alpha_, var_factor_, var_sign_ and the scaled support points (NumPy).

        ``kern`` is the fitted batch ScaleKernel(RBF), so the cache uses exactly the
        hyperparameters stored in ``lengthscale_``, ``outputscale_`` and ``noise_``.
        """
        k = len(self.noise_)
        x = torch.as_tensor(Xs, dtype=_DTYPE)
        y = torch.as_tensor(Ys.T.copy(), dtype=_DTYPE)  # (k, N)
        z = None if self.inducing_points_ is None else torch.as_tensor(self.inducing_points_)
        noise = torch.as_tensor(self.noise_, dtype=_DTYPE)
        with torch.no_grad():
            if z is None:
                # Exact: (K + s2 I) = L L^T;  alpha = (K + s2 I)^-1 y;  var = k** - |L^-1 k*|^2.
                K = kern(x, x).to_dense()
                K.diagonal(dim1=-2, dim2=-1).add_(noise[:, None])
                L = psd_safe_cholesky(K)
                del K  # k * N^2 floats each: keep at most two such arrays alive
                alpha = torch.cholesky_solve(y[..., None], L)[..., 0]
                eye = torch.eye(L.shape[-1], dtype=_DTYPE).expand_as(L)
                # (L^-1)^T = (L^T)^-1, built directly in the (k, M, P) layout predict uses.
                factor_t = torch.linalg.solve_triangular(L.mT, eye, upper=True)
                del L
                sign = np.ones(factor_t.shape[-1])
                support = np.broadcast_to(Xs, (1, *Xs.shape))
            else:
                # SGPR (Titsias), with GPyTorch's factors (SGPRPredictionStrategy): Kuu = U^T U,
                # R = Kxu U^-1, B = I + R^T R / s2 = LB LB^T;
                # alpha_u = U^-1 B^-1 R^T y / s2;  var = k** - |U^-T k_u*|^2 + |LB^-1 U^-T k_u*|^2.
                Kuu = kern(z, z).to_dense()
                U = psd_safe_cholesky(Kuu, upper=True)
                m = U.shape[-1]
                eye = torch.eye(m, dtype=_DTYPE).expand_as(U)
                inv_root = torch.linalg.solve_triangular(U, eye, upper=True)
                RtR = torch.zeros(k, m, m, dtype=_DTYPE)
                Rty = torch.zeros(k, m, 1, dtype=_DTYPE)
                step = max(1, _CHUNK_ELEMENTS // (k * m))
                for start in range(0, len(Xs), step):
                    Kxu = kern(x[start : start + step], z).to_dense()  # (k, c, m)
                    R = Kxu @ inv_root
                    RtR += R.mT @ R
                    Rty += R.mT @ y[:, start : start + step, None]
                B = RtR / noise[:, None, None]
                B.diagonal(dim1=-2, dim2=-1).add_(1.0)
                LB = torch.linalg.cholesky(B)
                alpha = (inv_root @ torch.cholesky_solve(Rty, LB))[..., 0] / noise[:, None]
                F2 = torch.linalg.solve_triangular(LB, inv_root.mT, upper=False)
                # Factors F1 = U^-T and F2 = LB^-1 U^-T, transposed side by side: (k, m, 2m).
                factor_t = torch.cat([inv_root, F2.mT], dim=-1)
                sign = np.concatenate([np.ones(m), -np.ones(m)])
                support = self.inducing_points_
        # Support points scaled by each output's lengthscales and centred (as GPyTorch centres
        # before its squared-distance expansion, for precision).
        scaled = support / self.lengthscale_[:, None, :]  # (k, M, d)
        centre = scaled.mean(axis=1)  # (k, d)
        scaled = scaled - centre[:, None, :]
        self.alpha_ = alpha.numpy().copy()
        # Stored transposed, (k, M, P), so predict's product is a contiguous BLAS matmul.
        self.var_factor_ = np.ascontiguousarray(factor_t.numpy())
        self.var_sign_ = sign
        self.support_t_ = np.ascontiguousarray(scaled.transpose(0, 2, 1))  # (k, d, M)
        self.support_sq_ = (scaled**2).sum(axis=2)  # (k, M)
        self.support_centre_ = centre

    def _to_gpytorch(self, X: Any, y: Any) -> _BatchGP:
        """The fitted GP as a GPyTorch model in eval mode, conditioned on (X, y).

        Inputs and targets are standardised with the stored statistics; the model's outputs are
        in standardised units. Used to check the NumPy predictive against GPyTorch's own.
        """
        check_is_fitted(self)
        X = validated_x(self, X)
        Y = np.asarray(y, dtype=np.float64).reshape(len(X), -1)
        if Y.shape[1] != len(self.y_mean_):
            raise ModelError(f"y has {Y.shape[1]} outputs; the model has {len(self.y_mean_)}")
        x = torch.as_tensor((X - self.x_mean_) / self.x_scale_, dtype=_DTYPE)
        ys = torch.as_tensor(((Y - self.y_mean_) / self.y_scale_).T.copy(), dtype=_DTYPE)
        z = None if self.inducing_points_ is None else torch.as_tensor(self.inducing_points_)
        model = _build_gpytorch(
            x,
            ys,
            z,
            float(self.noise_lower_bound),
            torch.as_tensor(self.lengthscale_, dtype=_DTYPE),
            torch.as_tensor(self.outputscale_, dtype=_DTYPE),
            torch.as_tensor(self.noise_, dtype=_DTYPE),
        )
        model.eval()
        return model

    # ------------------------------------------------------------------ prediction
    def predict(
        self, X: Any, return_std: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Predictive mean (and standard deviation of the noisy target), pure NumPy.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Query inputs.
        return_std : bool, default=False
            Also return the predictive standard deviation of the noisy target
            (latent variance plus noise variance).

        Returns
        -------
        mean : ndarray of shape (n_samples,) or (n_samples, n_outputs)
            Predictive mean, same dimensionality as the fitted targets.
        std : ndarray, same shape as mean
            Only when ``return_std`` is true.
        """
        check_is_fitted(self)
        X = validated_x(self, X)
        k, _, M = self.support_t_.shape
        Xs = (X - self.x_mean_) / self.x_scale_
        n = len(Xs)
        mean = np.empty((k, n))
        var = np.empty((k, n)) if return_std else None
        step = max(1, _CHUNK_ELEMENTS // (k * M))
        os_ = self.outputscale_[:, None, None]
        for start in range(0, n, step):
            xs = Xs[None, start : start + step, :] / self.lengthscale_[:, None, :]
            xs -= self.support_centre_[:, None, :]  # (k, q, d)
            sq = (xs**2).sum(axis=2)[:, :, None] + self.support_sq_[:, None, :]
            sq -= 2.0 * (xs @ self.support_t_)
            np.maximum(sq, 0.0, out=sq)
            Kq = os_ * np.exp(-0.5 * sq)  # (k, q, M)
            mean[:, start : start + step] = (Kq @ self.alpha_[:, :, None])[:, :, 0]
            if var is not None:
                v = Kq @ self.var_factor_  # (k, q, P)
                quad = (v * v) @ self.var_sign_
                var[:, start : start + step] = self.outputscale_[:, None] - quad
        mean_out = checked_predictions(mean.T * self.y_scale_ + self.y_mean_, "GaussianProcess")
        if self.y_ndim_ == 1:
            mean_out = mean_out[:, 0]
        if var is None:
            return mean_out
        # Cancellation can leave a latent variance a hair below zero; it is >= 0 in exact maths.
        np.maximum(var, 0.0, out=var)
        std = np.sqrt(var + self.noise_[:, None]).T * self.y_scale_
        if self.y_ndim_ == 1:
            std = std[:, 0]
        return mean_out, std
