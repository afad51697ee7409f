"""Dry modes of the free-free Euler beam, eqs. (24)-(29) of Reinhard, Korobkin & Cooker (2012).

``psi_0 = 1``, ``psi_1 = sqrt(3) (2 s - 1)`` (rigid heave and rotation, ``lambda_0 = lambda_1 =
0``) and, for ``k >= 2``, the elastic modes of eq. (26) as reconstructed in ``model.md``::

    psi_k(s) = (-1)^k [e^{-l s} + (-1)^k e^{l (s - 1)}] / ((-1)^k + e^{-l})
               + cos(l s) - tanh(l / 2)^{(-1)^k} sin(l s),        l = lambda_k,

with ``cos(l) cosh(l) = 1`` (eq. 27). This is the textbook free-free mode written without the
large ``cosh``/``sinh`` terms, so it is evaluated without cancellation for any ``k``. The modes
are orthonormal on [0, 1]; ``psi_k(0) = 2`` and ``psi_k(1) = 2 (-1)^k`` for ``k >= 2``.
"""

import math

import numpy as np
from scipy.optimize import brentq

SQRT3 = math.sqrt(3.0)


def eigenvalue(k):
    """Return ``lambda_k``, the k-th root of ``cos(l) cosh(l) = 1`` (eq. 27), to ~1e-15.

    The equation is solved in the stable form ``cos(l) - 1 / cosh(l) = 0``, whose k-th root
    lies in ``((k - 1) pi, k pi)`` where the function changes sign.

    Parameters
    ----------
    k : int
        Mode number; 0 and 1 are the rigid modes (``lambda = 0``).

    Returns
    -------
    float
        ``lambda_k``.
    """
    if k < 2:
        return 0.0

    def stable(lam):
        return math.cos(lam) - 1.0 / math.cosh(lam)

    return brentq(stable, (k - 1) * math.pi, k * math.pi, xtol=1e-15, rtol=1e-15, maxiter=200)


class ModeSet:
    """The first ``M`` dry modes ``psi_0 .. psi_{M-1}`` and their s-derivatives.

    Parameters
    ----------
    count : int
        Number ``M >= 2`` of retained modes (``M = 2`` is the rigid plate).
    """

    def __init__(self, count):
        if count < 2:
            raise ValueError(f'need at least the 2 rigid modes, got M = {count}')
        self.count = count
        self.lambdas = np.array([eigenvalue(k) for k in range(count)])
        lam = self.lambdas[2:]
        sign = (-1.0) ** np.arange(2, count)
        self.lam = lam
        self._sign = sign
        # tanh(l/2)^{(-1)^k}: tanh for even k, coth for odd k (eq. 26).
        self._sigma = np.where(sign > 0, np.tanh(lam / 2.0), 1.0 / np.tanh(lam / 2.0))
        self._denominator = sign + np.exp(-lam)
        self._powers = [lam ** order for order in range(6)]
        # d^o/ds^o psi_k = lambda^o [e^{l(s-1)} + (-1)^o (-1)^k e^{-ls}] / D + lambda^o T_o
        # with the trig cycle T = (even, -odd, -even, odd), even = cos - sigma sin,
        # odd = sin + sigma cos: coefficients of the four basis functions, orders 0..5
        sigma = self._sigma
        trig = ((1.0, -sigma), (-sigma, -1.0), (-1.0, sigma), (sigma, 1.0))
        coefficients = np.empty((6, 4, lam.size))
        for order in range(6):
            power = self._powers[order]
            coefficients[order, 0] = power / self._denominator
            coefficients[order, 1] = (-1.0) ** order * power * sign / self._denominator
            coefficients[order, 2] = power * trig[order % 4][0]
            coefficients[order, 3] = power * trig[order % 4][1]
        self.by_mode = np.ascontiguousarray(coefficients.transpose(2, 1, 0))   # (M-2, 4, 6)

    def values(self, s, derivatives=2):
        """Return ``[psi, psi', ..., psi^(derivatives)]`` at ``s``, an array (orders, len(s), M).

        Eqs. (25)-(26); derivatives with respect to ``s``. ``s`` may lie slightly outside
        [0, 1] (the modes are entire functions).
        """
        s = np.asarray(s, dtype=float)
        n = s.shape[0]
        lam = self.lam
        orders = derivatives + 1
        # basis e^{l(s-1)}, e^{-ls}, cos(ls), sin(ls) of every elastic mode: (M-2, n, 4),
        # times the coefficients (M-2, 4, orders): one batched matrix product
        ls = np.multiply.outer(lam, s)
        basis = np.empty((lam.size, n, 4))
        np.exp(ls - lam[:, None], out=basis[:, :, 0])
        np.exp(-ls, out=basis[:, :, 1])
        np.cos(ls, out=basis[:, :, 2])
        np.sin(ls, out=basis[:, :, 3])
        out = np.empty((orders, n, self.count))
        out[:, :, 2:] = np.matmul(basis, self.by_mode[:, :, :orders]).transpose(2, 1, 0)
        out[:, :, :2] = 0.0
        out[0, :, 0] = 1.0
        out[0, :, 1] = SQRT3 * (2.0 * s - 1.0)
        if orders > 1:
            out[1, :, 1] = 2.0 * SQRT3
        return out

    def derivative_bounds(self, orders):
        """Return bounds of ``max |psi_k^(o)|`` on [0, 1], an array (len(orders), M).

        The sums of the absolute coefficients of the basis ``e^{l(s-1)}``, ``e^{-ls}``, ``cos
        ls``, ``sin ls`` (each at most 1 in magnitude on [0, 1]) for the elastic modes; 0 for
        the rigid ones (``orders`` >= 2).
        """
        bounds = np.zeros((len(orders), self.count))
        bounds[:, 2:] = np.abs(self.by_mode[:, :, list(orders)]).sum(axis=1).T
        return bounds

    def natural_periods(self, mu, theta):
        """Return the dry periods ``T_k = 2 pi lambda_k^-2 (mu/theta)^(1/2)``, k >= 2."""
        return 2.0 * math.pi / self.lam ** 2 * math.sqrt(mu / theta)

    def shortest_period(self, mu, theta):
        """``T_(M-1)``, the shortest retained dry period, or ``inf`` for the rigid plate."""
        if self.count <= 2:
            return math.inf
        return float(self.natural_periods(mu, theta)[-1])

    def initial_coordinates(self):
        """Principal coordinates of ``zeta(s, 0) = s``: ``(1/2, sqrt(3)/6, 0, ...)``."""
        a = np.zeros(self.count)
        a[0] = 0.5
        a[1] = SQRT3 / 6.0
        return a
