"""The GP with an ARD Matérn 3/2 kernel (table 4.2's ``gp-matern32-ard``), fitted without the gradient tensor.

scikit-learn's :class:`~sklearn.gaussian_process.GaussianProcessRegressor` maximises the log marginal likelihood
``log p(y | X, θ)`` with L-BFGS, and for its gradient asks the kernel for ``dK/dθ`` as an ``(n, n, d)`` array,
one ``n × n`` matrix per hyperparameter, then contracts it with ``W = α αᵀ - K⁻¹`` (Rasmussen & Williams,
eq. 5.9: ``∂/∂θ_k log p = ½ tr(W ∂K/∂θ_k)``). With one length scale per input (ARD) that array is ``n² d``:
for 300 points of a 360-reading scan and the driver's stick, 261 MB of float64 built and contracted at every
step of the optimiser, which made this one model a third of table 4.2's time.

:class:`ArdMaternGP` is the same regressor with that gradient contracted in closed form. For
``K = c k(r) + s I`` with ``k(r) = (1 + √3 r) exp(-√3 r)`` and ``r_ij = |(x_i - x_j) / ℓ|`` (log-parameters,
as scikit-learn's ``theta``):

- ``∂K/∂log c = c k``, ``∂K/∂log s = s I``;
- ``∂K_ij/∂log ℓ_k = 3 c exp(-√3 r_ij) u_ijk²`` with ``u = (x_i - x_j) / ℓ``, so with ``M = W ∘ 3 c exp(-√3 r)``
  (symmetric), ``½ Σ_ij M_ij (u_ik - u_jk)² = Σ_i u_ik² (M 1)_i - Σ_i u_ik (M u)_ik``: two matrix products.

The kernel, objective, optimiser, bounds, start and predictions are scikit-learn's; only the gradient's
arithmetic differs (the same value to rounding, checked against scikit-learn's in ``tests/learn``), so the fitted
model is the same GP as the thesis' table describes.

Example:
    >>> import numpy as np
    >>> from sklearn.gaussian_process import kernels
    >>> x = np.random.default_rng(0).normal(size=(40, 3)); y = x[:, 0] - x[:, 1] ** 2
    >>> kernel = kernels.ConstantKernel(0.1) * kernels.Matern(np.ones(3), nu=1.5) + kernels.WhiteKernel(0.1)
    >>> gp = ArdMaternGP(kernel=kernel, normalize_y=True, random_state=0).fit(x, y)
    >>> bool(gp.score(x, y) > 0.9)
    True
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_solve, cholesky
from scipy.spatial.distance import pdist, squareform
from sklearn.gaussian_process import GaussianProcessRegressor, kernels

SQRT3 = np.sqrt(3.0)


def ard_matern_parts(kernel: kernels.Kernel) -> tuple[float, np.ndarray, float]:
    """``(c, ℓ (d,), s)`` of a kernel ``ConstantKernel(c) * Matern(ℓ, nu=1.5) + WhiteKernel(s)`` with every
    hyperparameter free; raises ``ValueError`` naming what differs for any other kernel."""
    ok = (isinstance(kernel, kernels.Sum) and isinstance(kernel.k1, kernels.Product)
          and isinstance(kernel.k1.k1, kernels.ConstantKernel) and isinstance(kernel.k1.k2, kernels.Matern)
          and isinstance(kernel.k2, kernels.WhiteKernel))
    if not ok or kernel.k1.k2.nu != 1.5 or any(h.fixed for h in kernel.hyperparameters):
        raise ValueError(f"ArdMaternGP fits ConstantKernel * Matern(nu=1.5) + WhiteKernel with every "
                         f"hyperparameter free; got {kernel}")
    return (float(kernel.k1.k1.constant_value), np.atleast_1d(np.asarray(kernel.k1.k2.length_scale, float)),
            float(kernel.k2.noise_level))


class ArdMaternGP(GaussianProcessRegressor):
    """scikit-learn's GP regressor for the kernel ``ConstantKernel * Matern(ℓ, nu=1.5) + WhiteKernel`` (ℓ one
    length scale per input or one for all), whose marginal-likelihood gradient costs ``O(n² d)`` arithmetic in
    ``O(n²)`` memory instead of an ``(n, n, d)`` array (see the module docstring). Everything else, fitting and
    predicting included, is :class:`~sklearn.gaussian_process.GaussianProcessRegressor`'s."""

    def log_marginal_likelihood(self, theta=None, eval_gradient=False, clone_kernel=True):
        """As scikit-learn's: ``log p(y | X, θ)`` and, with ``eval_gradient``, its gradient ``(len(θ),)``
        with respect to the log-hyperparameters ``θ`` (kernel order: ``log c``, ``log ℓ``, ``log s``)."""
        if not eval_gradient:
            return super().log_marginal_likelihood(theta, eval_gradient, clone_kernel)
        if theta is None:
            raise ValueError("Gradient can only be evaluated for theta!=None")
        kernel = self.kernel_.clone_with_theta(theta) if clone_kernel else self.kernel_
        if not clone_kernel:
            kernel.theta = theta
        c, length_scale, s = ard_matern_parts(kernel)
        x, y = self.X_train_, self.y_train_
        if y.ndim != 1:
            raise ValueError(f"ArdMaternGP fits one output; got targets of shape {y.shape}")
        u = x / length_scale  # (n, d)
        r = squareform(pdist(u, metric="euclidean"))  # (n, n)
        decay = np.exp(-SQRT3 * r)
        shape = (1.0 + SQRT3 * r) * decay  # k(r)
        k = c * shape
        k[np.diag_indices_from(k)] += s + self.alpha
        try:
            lower = cholesky(k, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            return -np.inf, np.zeros_like(theta)
        alpha = cho_solve((lower, True), y, check_finite=False)  # (n,)
        log_likelihood = -0.5 * y @ alpha - np.log(np.diag(lower)).sum() - len(y) / 2 * np.log(2 * np.pi)
        w = np.outer(alpha, alpha) - cho_solve((lower, True), np.eye(len(y)), check_finite=False)  # (n, n)
        m = w * (3.0 * c * decay)
        length_gradient = (u * u).T @ m.sum(axis=1) - np.einsum("ik,ik->k", u, m @ u)  # (d,)
        if len(length_scale) == 1 and u.shape[1] > 1:  # one length scale for every input
            length_gradient = length_gradient.sum(keepdims=True)
        gradient = np.concatenate([[0.5 * np.sum(w * (c * shape))], length_gradient, [0.5 * s * np.trace(w)]])
        return log_likelihood, gradient
