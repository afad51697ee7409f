"""Chebyshev quadrature and exact Hilbert transforms on the wetted interval ``d1 < x < d2``.

With ``x = m + r y`` (``m = (d1 + d2)/2``, ``r = (d2 - d1)/2``) a plate function is sampled at
the ``N`` Gauss-Chebyshev nodes of the first kind ``y_i = cos((2 i + 1) pi / (2 N))`` and
represented by its interpolating Chebyshev series ``sum b_n T_n(y)``. Then, exactly for that
series (degree < 2N for the products below):

* ``int sqrt((1+y)/(1-y)) g dy = (pi/N) sum (1 + y_i) g_i``, ``int sqrt((1-y)/(1+y)) g dy =
  (pi/N) sum (1 - y_i) g_i``, ``int sqrt(1-y^2) g dy = (pi/N) sum (1 - y_i^2) g_i``;
* the regular part of the pressure of eq. (15) as reconstructed in ``model.md`` (1.3),
  ``-(1/pi) G T`` with ``T = PV int W / ((xi - x) G) dxi`` and ``W(xi) = int_{d1}^{xi}
  omega_tt``: using ``PV int T_n(eta) / ((eta - y) sqrt(1 - eta^2)) d eta = pi U_{n-1}(y)``,
  ``p_reg(y) = -sqrt(1 - y^2) sum_{n>=1} w_n U_{n-1}(y)`` with ``W = sum w_n T_n``.

``W = r * (integration matrix) @ b``, so ``p_reg`` at the nodes is ``r * Q @ omega_tt``.
"""

import functools
import math

import numpy as np
from numpy.polynomial import chebyshev as cheb

# Node counts of the adaptive rule (SolverSettings.chebyshev_nodes = 0) and the bound it
# keeps on the highest Chebyshev coefficient of the modes on the wetted interval.
LADDER = (8, 10, 12, 16, 24, 32, 48, 64, 96)
COEFFICIENT_BOUND = 1e-5


def reach(count, bound=COEFFICIENT_BOUND):
    """Return the largest ``x = lambda r`` for which ``N = count`` nodes resolve the modes.

    On the wetted interval ``s = c + r y`` a mode is a combination of ``e^{l(s-1)}``,
    ``e^{-l s}``, ``cos l s``, ``sin l s`` (eqs. 25-26) with O(1) coefficients. Their
    Chebyshev coefficients of degree ``n`` in ``y`` are ``2 e^{l(c-1)} I_n(l r)``,
    ``2 e^{-l c} I_n(l r)`` (both ``<= 2 I_n(x) e^{-x}`` since ``0 <= c - r`` and ``c + r <=
    1``) and ``2 J_n(l r)``, all ``<= 2 (x/2)^n / n!`` (``I_n(x) <= (x/2)^n e^{x^2/(4(n+1))} /
    n!`` and ``x <= 4 (n + 1)``). The rules of this module are exact for the products of
    degree ``< 2N`` of the plate functions, so the error of a product is of the order of the
    square of the first neglected coefficient. ``reach`` solves ``2 (x/2)^N / N! = bound``:
    ``x = 2 (bound N! / 2)^(1/N)``.
    """
    return 2.0 * math.exp((math.log(0.5 * bound) + math.lgamma(count + 1.0)) / count)


class ChebyshevRule:
    """Nodes, weights and the pressure operator for ``N`` Gauss-Chebyshev nodes.

    Parameters
    ----------
    count : int
        Number ``N`` of nodes.
    """

    def __init__(self, count):
        self.count = count
        angles = (2.0 * np.arange(count)[::-1] + 1.0) * np.pi / (2.0 * count)
        self.angles = angles                         # ascending y
        self.y = np.cos(angles)
        self.root = np.sin(angles)                   # sqrt(1 - y^2)
        base = np.pi / count
        self.w_plus = base * (1.0 + self.y)          # weight sqrt((1+y)/(1-y))
        self.w_minus = base * (1.0 - self.y)         # weight sqrt((1-y)/(1+y))
        self.w_root = base * self.root               # sqrt(1-y^2) * (p_reg / sqrt(1-y^2))
        self.w_inverse = np.full(count, base)        # weight 1 / sqrt(1-y^2)
        self.weight_pair = np.array([self.w_minus, self.w_plus])   # both rows at once
        n = np.arange(count)
        table = np.cos(np.outer(angles, n))          # T_n(y_i)
        to_series = (2.0 / count) * table.T
        to_series[0] /= 2.0
        self.to_series = to_series                   # b = to_series @ f
        integrate = np.zeros((count + 1, count))
        for j in range(count):
            unit = np.zeros(count)
            unit[j] = 1.0
            integrate[:, j] = cheb.chebint(unit, lbnd=-1.0)
        self.integrate = integrate @ to_series       # coefficients of int_{-1}^{y} f
        # U_{n-1}(y_i) = sin(n theta_i) / sin(theta_i), n = 1..N (column 0: n = 0, unused).
        u_table = np.zeros((count, count + 1))
        u_table[:, 1:] = np.sin(np.outer(angles, np.arange(1, count + 1))) / self.root[:, None]
        self._u_table = u_table
        # p_reg at the nodes = r * Q @ omega_tt at the nodes.
        self.pressure_operator = -self.root[:, None] * (u_table @ self.integrate)
        # w_root-weighted operator: int p_reg g dy = r g^T @ weighted_operator @ omega_tt
        self.weighted_operator = self.w_root[:, None] * self.pressure_operator

    def regular_pressure_at(self, omega_tt, r, y):
        """Evaluate ``p_reg`` (eq. 15, third term) at arbitrary ``y`` in [-1, 1].

        Parameters
        ----------
        omega_tt : array (N,)
            ``omega_tt`` at the nodes.
        r : float
            Half the wetted length.
        y : array
            Points in the reference interval.

        Returns
        -------
        array
            The regular pressure.
        """
        y = np.clip(np.asarray(y, dtype=float), -1.0, 1.0)
        w = r * (self.integrate @ omega_tt)
        theta = np.arccos(y)
        n = np.arange(1, self.count + 1)
        # sqrt(1-y^2) U_{n-1}(y) = sin(n theta): no division at the ends.
        return -(np.sin(np.outer(theta, n)) @ w[1:])


@functools.lru_cache(maxsize=None)
def rule(count):
    """Return the ``ChebyshevRule`` of ``count`` nodes, built once per process.

    Shared by every ``HydroModel``: its arrays are never written.
    """
    return ChebyshevRule(count)
