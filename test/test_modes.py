"""Dry modes, eqs. (24)-(29): eigenvalues, orthonormality, free-free boundary conditions."""

import math

import numpy as np
import pytest

from plate_impact_ros.solver.modes import ModeSet, eigenvalue

# model.md Stage 0, independently computed to 1e-13.
REFERENCE = {2: 4.730040744862704, 3: 7.853204624095838, 4: 10.995607838001671,
             5: 14.137165491257464, 6: 17.278759657399480, 7: 20.420352245626059,
             8: 23.561944902040455, 9: 26.703537555508191, 10: 29.845130209103253,
             11: 32.986722862692822}


@pytest.mark.parametrize('k', sorted(REFERENCE))
def test_eigenvalues_to_1e12(k):
    lam = eigenvalue(k)
    assert abs(lam - REFERENCE[k]) < 1e-12
    # the residual of eq. (27) itself, relative to the size of cosh(l)
    assert abs(math.cos(lam) * math.cosh(lam) - 1.0) / math.cosh(lam) < 1e-14


def test_eigenvalue_asymptotics():
    # eq. (27): lambda_k -> (k - 1/2) pi; the difference decays like e^{-lambda}
    for k in (20, 30, 40):
        assert abs(eigenvalue(k) - (k - 0.5) * math.pi) < 1e-12


def test_orthonormal_on_unit_interval():
    modes = ModeSet(16)
    nodes, weights = np.polynomial.legendre.leggauss(200)
    s, w = 0.5 * (nodes + 1.0), 0.5 * weights
    psi = modes.values(s, derivatives=0)[0]
    gram = psi.T @ (w[:, None] * psi)
    # 200-point Gauss-Legendre is exact to rounding for these entire functions
    assert np.abs(gram - np.eye(16)).max() < 1e-12


def test_free_free_conditions_and_beam_equation():
    modes = ModeSet(16)
    lam = modes.lambdas[2:]
    ends = modes.values(np.array([0.0, 1.0]), derivatives=3)
    # eq. (29): psi'' = psi''' = 0 at both ends, relative to lambda^2, lambda^3
    assert np.abs(ends[2][:, 2:] / lam ** 2).max() < 1e-13
    assert np.abs(ends[3][:, 2:] / lam ** 3).max() < 1e-13
    # sign convention: psi_k(0) = 2, psi_k(1) = 2 (-1)^k
    assert np.allclose(ends[0][0, 2:], 2.0, atol=1e-13)
    assert np.allclose(ends[0][1, 2:], 2.0 * (-1.0) ** np.arange(2, 16), atol=1e-13)
    s = np.linspace(0.0, 1.0, 41)
    psi, *_rest, fourth = modes.values(s, derivatives=4)
    # eq. (28): psi'''' = lambda^4 psi
    assert np.abs((fourth[:, 2:] - lam ** 4 * psi[:, 2:]) / lam ** 4).max() < 1e-13


def test_derivatives_match_finite_differences():
    modes = ModeSet(8)
    s = np.linspace(0.05, 0.95, 7)
    h = 1e-5
    values = modes.values(s)
    plus, minus = modes.values(s + h), modes.values(s - h)
    for order in (0, 1):
        fd = (plus[order] - minus[order]) / (2 * h)
        # central difference error ~ h^2 lambda^3 psi ~ 1e-10 * 2e4
        assert np.abs(fd - values[order + 1]).max() < 1e-5 * modes.lambdas[-1] ** 2


def test_initial_shape_projection():
    modes = ModeSet(12)
    nodes, weights = np.polynomial.legendre.leggauss(200)
    s, w = 0.5 * (nodes + 1.0), 0.5 * weights
    psi = modes.values(s, derivatives=0)[0]
    a = psi.T @ (w * s)
    assert np.allclose(a, modes.initial_coordinates(), atol=1e-13)
    assert abs(modes.initial_coordinates()[1] - math.sqrt(3.0) / 6.0) < 1e-15


def test_periods():
    modes = ModeSet(10)
    mu, theta = 0.16, 0.23552
    periods = modes.natural_periods(mu, theta)
    assert abs(periods[0] - 0.2315) < 1e-4 and abs(periods[-1] - 0.00726) < 1e-5
    assert modes.shortest_period(mu, theta) == periods[-1]
    assert ModeSet(2).shortest_period(mu, theta) == math.inf
