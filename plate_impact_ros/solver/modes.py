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
        self._lam = lam
        self._sign = sign
        # tanh(l/2)^{(-1)^k}: tanh for even k, coth for odd k (eq. 26).
        self._sigma = np.where(sign > 0, np.tanh(lam / 2.0), 1.0 / np.tanh(lam / 2.0))
        self._denominator = sign + np.exp(-lam)
        self._powers = [lam ** order for order in range(6)]

    def values(self, s, derivatives=2):
        """Return ``[psi, psi', ..., psi^(derivatives)]`` at stations ``s``, each ``(len(s), M)``.

        Eqs. (25)-(26); derivatives with respect to ``s``. ``s`` may lie slightly outside
        [0, 1] (the modes are entire functions).
        """
        s = np.asarray(s, dtype=float)
        n = s.shape[0]
        lam = self._lam
        ls = np.multiply.outer(s, lam)
        cos, sin = np.cos(ls), np.sin(ls)
        right = np.exp(ls - lam) / self._denominator                     # e^{l(s-1)} / D
        left = self._sign * np.exp(-ls) / self._denominator              # (-1)^k e^{-ls} / D
        even = cos - self._sigma * sin
        odd = sin + self._sigma * cos
        orders = derivatives + 1
        out = np.zeros((orders, n, self.count))
        # d^o/ds^o: lambda^o [e^{l(s-1)} + (-1)^o (-1)^k e^{-ls}] and the trig cycle of period 4
        cycle = (even, -odd, -even, odd)
        for order in range(orders):
            exps = right + left if order % 2 == 0 else right - left
            out[order, :, 2:] = self._powers[order] * (exps + cycle[order % 4])
        out[0, :, 0] = 1.0
        out[0, :, 1] = SQRT3 * (2.0 * s - 1.0)
        if orders > 1:
            out[1, :, 1] = 2.0 * SQRT3
        return list(out)

    def natural_periods(self, mu, theta):
        """Return the dry periods ``T_k = 2 pi lambda_k^-2 (mu/theta)^(1/2)``, k >= 2."""
        return 2.0 * math.pi / self._lam ** 2 * math.sqrt(mu / theta)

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
