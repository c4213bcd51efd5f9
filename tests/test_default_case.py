"""The default case of ``skfric run`` (the paper's Fig. 2(a) at dx = H/10): slow, ~10 min."""

import numpy as np
import pytest

import skfric
from skfric.presets import DEFAULT_U_END


@pytest.mark.slow
def test_default_case_reaches_a_bulk_slip_below_mu_s():
    params = skfric.preset(u_end=DEFAULT_U_END)
    result = skfric.run(params)
    s = result.series
    mu_s, mu_k = params.law.mu_s, params.law.mu_k
    assert result.mu_m, "no slip event before u_end"
    first = result.mu_m[0]
    assert mu_k < first < mu_s
    # measured 0.260695 (preset iwashita2023-corrected; 0.260552 with iwashita2023, where
    # the CSR operator gave every digit and the implicit integrator at 300x +0.09 %): a
    # change of the physics moves it by more than 1e-3
    assert first == pytest.approx(0.26069, rel=1e-3)
    i = np.searchsorted(s["U"], result.summary["U_at_mu_m"][0])
    # the bulk slip: just after the peak every loaded node slips at some record
    assert (s["slip_area"][i:] >= 0.99 * s["contact_area"][i:]).any()
    # the drop ends near mu_K: closer to it than to the peak
    assert abs(s["ratio"][i:].min() - mu_k) < 0.5 * (first - mu_k)
