"""Dry modes of the Euler beam: the paper's free plate and the plate held at both ends.

Eqs. (24)-(29) of Reinhard, Korobkin & Cooker (2012); the supported beam's modes derived in
``docs/supported_plate.md``.

``psi_0 = 1``, ``psi_1 = sqrt(3) (2 s - 1)`` (rigid heave and rotation, ``lambda_0 = lambda_1 =
0``) and, for ``k >= 2``, the elastic modes of eq. (26) as reconstructed in ``model.md``::

    psi_k(s) = (-1)^k [e^{-l s} + (-1)^k e^{l (s - 1)}] / ((-1)^k + e^{-l})
               + cos(l s) - tanh(l / 2)^{(-1)^k} sin(l s),        l = lambda_k,

with ``cos(l) cosh(l) = 1`` (eq. 27). This is the textbook free-free mode written without the
large ``cosh``/``sinh`` terms, so it is evaluated without cancellation for any ``k``. The modes
are orthonormal on [0, 1]; ``psi_k(0) = 2`` and ``psi_k(1) = 2 (-1)^k`` for ``k >= 2``.

A plate held by its carrier at both ends (``supports``) keeps ``psi_0``, ``psi_1`` as the
carrier's rigid motion and takes the modes of the supported beam as its elastic coordinates
``k >= 2`` (mode ``n = k - 1`` of that beam):

* ``clamped`` (``w = w' = 0`` at both ends): ``cos(l) cosh(l) = 1`` again, and
  ``phi = cosh(l s) - cos(l s) - sigma (sinh(l s) - sin(l s))``, ``sigma = (cosh l - cos l) /
  (sinh l - sin l)``;
* ``pinned`` (``w = w'' = 0``): ``phi_n = sqrt(2) sin(n pi s)``, ``lambda_n = n pi``.

Every elastic mode is ``g e^{l(s-1)} + d e^{-ls} + C cos(ls) + S sin(ls)`` with coefficients
of order one, so the derivatives of every order and every support come from one table
(``by_mode``) and one evaluation (``ModeSet.values``, ``kernel._modes``).
"""

import functools
import math

import numpy as np
from scipy.optimize import brentq

SQRT3 = math.sqrt(3.0)
SUPPORTS = ('free', 'clamped', 'pinned')


@functools.lru_cache(maxsize=None)
def eigenvalue(k):
    """Return ``lambda_k``, the k-th root of ``cos(l) cosh(l) = 1`` (eq. 27), to ~1e-15.

    Solved once a process for each ``k`` (every solve's modes and step bound take them).

    The equation is solved in the stable form ``cos(l) - 1 / cosh(l) = 0``, whose k-th root
    lies in ``((k - 1) pi, k pi)`` where the function changes sign. The clamped-clamped beam
    has the same frequency equation: its n-th mode has ``lambda = eigenvalue(n + 1)``.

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


def elastic_eigenvalues(count, supports='free'):
    """Return ``lambda`` of the elastic coordinates ``k = 2 .. count-1`` for ``supports``.

    Free and clamped: the roots of ``cos(l) cosh(l) = 1`` (``eigenvalue(k)``); pinned:
    ``(k - 1) pi``.
    """
    if supports == 'pinned':
        return math.pi * np.arange(1, count - 1, dtype=float)
    return np.array([eigenvalue(k) for k in range(2, count)])


def basis_coefficients(lam, supports):
    """Return the order-0 coefficients of the elastic modes in the four functions.

    ``psi(s) = g e^{l(s-1)} + d e^{-ls} + C cos(ls) + S sin(ls)`` as ``(g_num, g_den, d_num,
    d_den, C, S)`` arrays, ``g = g_num / g_den``, ``d = d_num / d_den`` (quotients, so that
    the free-free table is formed by the same operations as eq. (26) always was):

    * free (eq. 26): ``g = 1 / D``, ``d = (-1)^k / D``, ``D = (-1)^k + e^{-l}``, ``C = 1``,
      ``S = -tanh(l/2)^{(-1)^k}``;
    * clamped: ``g = (1 - sigma) e^l / 2 = (cos l - sin l - e^{-l}) / (1 - e^{-2l} - 2 e^{-l}
      sin l)``, ``d = (1 + sigma) / 2``, ``C = -1``, ``S = sigma`` with ``sigma = (1 + e^{-2l}
      - 2 e^{-l} cos l) / (1 - e^{-2l} - 2 e^{-l} sin l)`` (no large terms, no cancellation);
    * pinned: ``g = d = C = 0``, ``S = sqrt(2)``.
    """
    lam = np.asarray(lam, dtype=float)
    ones, zeros = np.ones_like(lam), np.zeros_like(lam)
    if supports == 'free':
        sign = (-1.0) ** np.arange(2, lam.size + 2)
        denominator = sign + np.exp(-lam)
        # tanh(l/2)^{(-1)^k}: tanh for even k, coth for odd k (eq. 26).
        sigma = np.where(sign > 0, np.tanh(lam / 2.0), 1.0 / np.tanh(lam / 2.0))
        return ones, denominator, sign, denominator, ones, -sigma
    if supports == 'clamped':
        decay = np.exp(-lam)
        below = 1.0 - decay * decay - 2.0 * decay * np.sin(lam)
        sigma = (1.0 + decay * decay - 2.0 * decay * np.cos(lam)) / below
        return (np.cos(lam) - np.sin(lam) - decay, below, 0.5 * (1.0 + sigma), ones, -ones,
                sigma)
    if supports == 'pinned':
        return zeros, ones, zeros, ones, zeros, math.sqrt(2.0) * ones
    raise ValueError(f'supports = {supports!r}: valid values are {", ".join(SUPPORTS)}')


class ModeSet:
    """The first ``M`` dry modes ``psi_0 .. psi_{M-1}`` and their s-derivatives.

    Parameters
    ----------
    count : int
        Number ``M >= 2`` of retained modes (``M = 2`` is the rigid plate).
    supports : str
        ``'free'`` (the paper, eqs. 24-29), ``'clamped'`` or ``'pinned'``: the elastic modes
        ``k >= 2`` of the free-free beam or of the beam held at both ends (module docstring).
        ``gram[j, k] = (psi_j, psi_k)`` on [0, 1]: the identity for free ends; for supported
        ones the rigid-elastic entries are ``rigid_projections()``.
    """

    def __init__(self, count, supports='free'):
        if count < 2:
            raise ValueError(f'need at least the 2 rigid modes, got M = {count}')
        if supports not in SUPPORTS:
            raise ValueError(f'supports = {supports!r}: valid values are {", ".join(SUPPORTS)}')
        self.count = count
        self.supports = supports
        lam = elastic_eigenvalues(count, supports)
        self.lambdas = np.concatenate([np.zeros(2), lam])
        self.lam = lam
        self._powers = [lam ** order for order in range(6)]
        grow, grow_below, decay, decay_below, cos_c, sin_c = basis_coefficients(lam, supports)
        # d^o/ds^o psi_k = lambda^o [g e^{l(s-1)} + (-1)^o d e^{-ls}] + lambda^o T_o with the
        # trig cycle T = (C, S), (S, -C), (-C, -S), (-S, C) of (cos ls, sin ls):
        # coefficients of the four basis functions, orders 0..5
        trig = ((cos_c, sin_c), (sin_c, -cos_c), (-cos_c, -sin_c), (-sin_c, cos_c))
        coefficients = np.empty((6, 4, lam.size))
        for order in range(6):
            power = self._powers[order]
            coefficients[order, 0] = power * grow / grow_below
            coefficients[order, 1] = (-1.0) ** order * power * decay / decay_below
            coefficients[order, 2] = power * trig[order % 4][0]
            coefficients[order, 3] = power * trig[order % 4][1]
        self.by_mode = np.ascontiguousarray(coefficients.transpose(2, 1, 0))   # (M-2, 4, 6)
        self.gram = np.eye(count)
        if supports != 'free':
            self.gram[:2, 2:] = self.rigid_projections()
            self.gram[2:, :2] = self.gram[:2, 2:].T

    def rigid_projections(self):
        """Return ``(psi_0, psi_k)`` and ``(psi_1, psi_k)`` of the elastic modes, (2, M-2).

        By parts with ``psi'''' = lambda^4 psi``: ``int psi ds = [psi''']_0^1 / lambda^4``,
        ``int s psi ds = (psi'''(1) - psi''(1) + psi''(0)) / lambda^4``, and ``psi_1 =
        sqrt(3) (2 s - 1)``. Zero for the free-free modes (eq. 29); ``sqrt(2) (1 - (-1)^n) /
        (n pi)`` and ``-sqrt(6) (1 + (-1)^n) / (n pi)`` for the pinned ones.
        """
        ends = self.values(np.array([0.0, 1.0]), derivatives=3)[:, :, 2:]
        lam4 = self._powers[4]
        mean = (ends[3, 1] - ends[3, 0]) / lam4
        first = (ends[3, 1] - ends[2, 1] + ends[2, 0]) / lam4
        return np.array([mean, SQRT3 * (2.0 * first - mean)])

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
