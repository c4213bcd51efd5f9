"""Least-squares fit of the thickness parameter to ``(P_ext, mu_M)`` data.

The paper chooses ``alpha_A = 0.2`` (Figs. 2(b), 3(c)), ``alpha_B = 0.2`` (Figs. 2(c), 3(d))
and the 2013 ``alpha = 0.05`` (Supplementary Fig. S3) "to match the results of the FEM
simulations". :func:`fit_alpha` makes that choice reproducible: it minimises
``sum_i w_i (mu_M,model(P_i, size_i; alpha) - mu_M,i)^2`` over ``alpha > 0``, the model being
eq. (6) with eq. (4), eq. (11), or S-eq. Ac_equal_2013.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import models
from .common import PAPER, ModelParams, check_params, positive

#: A fitted ``log(alpha)`` this close to an end of the search interval is at that end.
_BOUND_TOL = 1e-6


@dataclasses.dataclass(frozen=True)
class FitResult:
    """The fitted thickness parameter.

    Attributes
    ----------
    model : str
    alpha : float
        Best-fit thickness parameter.
    residuals : ndarray
        ``mu_M,model - mu_M,data`` at the best fit, in the order of the data.
    rms : float
        Root-mean-square residual (unweighted).
    n_clipped : int
        Data points where the model predicts ``A_c/A_0 >= 1`` (``mu_M = mu_S``): they carry
        no information on ``alpha`` and are kept only in the residuals.
    success : bool
    message : str
    at_bound : str or None
        ``"lower"`` or ``"upper"`` when the best ``alpha`` is an end of the search interval
        (the residual still falls beyond it, so the data do not determine ``alpha``), else
        None.
    """

    model: str
    alpha: float
    residuals: np.ndarray
    rms: float
    n_clipped: int
    success: bool
    message: str
    at_bound: str | None


def fit_alpha(model: str, p_ext, mu_m, size, params: ModelParams = PAPER, *,
              weights=None, alpha0: float | None = None,
              bounds: tuple[float, float] = (1e-4, 1e2)) -> FitResult:
    """Fit the thickness parameter of ``model`` to measured ``mu_M`` by least squares.

    Parameters
    ----------
    model : str
        One of ``"large-l"``, ``"large-w"``, ``"otsuki2013"``.
    p_ext : array_like
        External pressures ``> 0`` of the data (stress units).
    mu_m : array_like
        Measured macroscopic static friction coefficients (same shape), finite.
    size : float or array_like
        ``L`` (large-l, otsuki2013) or ``W`` (large-w) of each point, ``> 0`` (broadcast).
    params : ModelParams
    weights : array_like or None
        Non-negative weights of the squared residuals (default 1).
    alpha0 : float or None
        Starting value (default: the paper's value for the model).
    bounds : (float, float)
        Search interval for ``alpha``, ``0 < low < high``; a best fit at one of its ends is
        reported in :attr:`FitResult.at_bound`, not widened.

    Returns
    -------
    FitResult
    """
    from scipy.optimize import least_squares

    check_params(params)
    predict = models.model(model).mu_m
    p_ext = np.atleast_1d(positive("p_ext", p_ext)).ravel()
    mu_data = np.atleast_1d(np.asarray(mu_m, dtype=float)).ravel()
    if mu_data.size != p_ext.size:
        raise ValueError(f"mu_m has {mu_data.size} values but p_ext has {p_ext.size}: they "
                         "must pair up")
    if p_ext.size == 0:
        raise ValueError("p_ext is empty: at least one data point is needed")
    if not np.all(np.isfinite(mu_data)):
        raise ValueError("mu_m must be finite (allowed range: finite reals)")
    size = np.broadcast_to(positive("size", size), p_ext.shape).astype(float)
    w = np.ones_like(p_ext) if weights is None else np.broadcast_to(
        np.asarray(weights, dtype=float), p_ext.shape)
    if np.any(~np.isfinite(w)) or np.any(w < 0):
        raise ValueError("weights must be finite and >= 0 (allowed range: [0, inf))")
    lo, hi = (float(b) for b in bounds)
    if not (0.0 < lo < hi and np.isfinite(hi)):
        raise ValueError(f"bounds = {bounds!r}: need 0 < low < high < inf")
    if alpha0 is None:
        alpha0 = models.default_alpha(model)
    alpha0 = float(positive("alpha0", alpha0))
    if not lo <= alpha0 <= hi:
        raise ValueError(f"alpha0 = {alpha0:g} is outside the allowed range [{lo:g}, {hi:g}]")
    sw = np.sqrt(w)

    # fit log(alpha): alpha enters as a power law in the small-area limit, so the residual
    # is close to linear in log(alpha), and positivity is automatic
    def residual(x):
        return sw * (predict(p_ext, size, np.exp(x[0]), params) - mu_data)

    sol = least_squares(residual, [np.log(alpha0)], bounds=([np.log(lo)], [np.log(hi)]),
                        x_scale=[1.0], xtol=1e-14, ftol=1e-14, gtol=1e-14)
    alpha = float(np.exp(sol.x[0]))
    # an end of the interval is reached to the solver's tolerance in log(alpha)
    at_bound = ("lower" if sol.x[0] - np.log(lo) < _BOUND_TOL
                else "upper" if np.log(hi) - sol.x[0] < _BOUND_TOL else None)
    res = predict(p_ext, size, alpha, params) - mu_data
    n_clipped = int(np.sum(np.isclose(predict(p_ext, size, alpha, params), params.mu_s,
                                      rtol=0, atol=1e-15)))
    return FitResult(model=model, alpha=alpha, residuals=np.asarray(res, dtype=float),
                     rms=float(np.sqrt(np.mean(res ** 2))), n_clipped=n_clipped,
                     success=bool(sol.success), message=str(sol.message), at_bound=at_bound)
