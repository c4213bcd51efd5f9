"""Elastodynamics of a free bar: the lowest longitudinal mode and its Kelvin-Voigt decay."""

import numpy as np
import pytest

import laws
from skfric import Geometry, Loading, Material
from skfric.assembly import assemble
from skfric.stepping import ContactLoop, stable_dt
from skfric.mesh import build_mesh

BAR_L = 8.0  # along y; cross-section 1 x 1


def free_bar(material):
    block = build_mesh(Geometry(L=BAR_L, W=1.0, H=1.0, dx=0.25), Loading(rod_side=0.25))
    mats = assemble(block, material)
    dt = 0.9 * stable_dt(mats)
    none = np.zeros(0, dtype=np.int64)
    loop = ContactLoop(mats, np.zeros(block.n_dofs), none, none, laws.ConstantFriction(0.0),
                       dt, v_rod=1.0)
    y = block.mesh.p[1]
    amplitude = 1e-3
    loop.u[1::3] = amplitude * np.cos(np.pi * y / BAR_L)
    # the velocity lives at half steps: start it at -dt/2 of a cosine in time (v ~ 0)
    return block, loop


def end_history(loop, block, t_end, every=5):
    ends = np.nonzero(block.mesh.p[1] == 0.0)[0]
    times, values = [], []
    while loop.t < t_end:
        loop.advance(every)
        times.append(loop.t)
        values.append(loop.u[3 * ends + 1].mean())
    return np.array(times), np.array(values)


def zero_crossings(t, x):
    idx = np.nonzero(np.sign(x[1:]) != np.sign(x[:-1]))[0]
    return t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])


def test_lowest_longitudinal_mode_of_a_free_bar():
    """Thin-bar theory: omega = pi c / L with c = sqrt(E / rho) (here 1), i.e. period 2 L."""
    block, loop = free_bar(Material(E=1.0, nu=0.34, rho=1.0, eta1=0.0, eta2=0.0))
    t, x = end_history(loop, block, 3.2 * BAR_L)
    crossings = zero_crossings(t, x)
    period = 2 * np.mean(np.diff(crossings))
    # measured 16.009 vs 16: the lateral-inertia correction (~(nu pi r / L)^2 / 2 ~ 0.1 %)
    # and the mesh error are both below 1 %
    assert period == pytest.approx(2 * BAR_L, rel=0.01)


def test_kelvin_voigt_decay_of_the_mode():
    """With eta2 / eta1 = lambda / (2 mu), C = beta K with beta = eta1 / (2 mu): each mode
    decays as exp(-beta omega^2 t / 2) (Kelvin-Voigt theory)."""
    base = Material(E=1.0, nu=0.34, rho=1.0)
    lam, mu = base.lame
    eta1 = 0.1
    beta = eta1 / (2 * mu)
    block, loop = free_bar(Material(E=1.0, nu=0.34, rho=1.0, eta1=eta1,
                                    eta2=eta1 * lam / (2 * mu)))
    t, x = end_history(loop, block, 6 * BAR_L)
    omega = 2 * np.pi / (2 * np.mean(np.diff(zero_crossings(t, x))))
    # amplitude of successive half-cycle extrema
    crossings = zero_crossings(t, x)
    peaks_t, peaks_x = [], []
    for a, b in zip(crossings[:-1], crossings[1:]):
        sel = (t > a) & (t < b)
        k = np.argmax(np.abs(x[sel]))
        peaks_t.append(t[sel][k])
        peaks_x.append(abs(x[sel][k]))
    rate = -np.polyfit(peaks_t, np.log(peaks_x), 1)[0]
    assert rate == pytest.approx(beta * omega**2 / 2, rel=0.02)  # measured: 0.4 % off
