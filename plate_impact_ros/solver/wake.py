"""The wake ``0 < x < d1``: linear splines for ``phibar_x`` and ``A`` and product integration.

``phibar_x(x)`` (eq. 6) and the history term ``A(x)`` of the displacement potential
(``Phi_x = t phibar_x + A`` in the wake, eqs. 17-18) are linear splines with one node per time
step at the separation point (model.md 3.3). The wake integrals of eqs. (14), (17)-(19) and of
the contact-point derivatives have the form ``int_0^{d1} (d1-xi)^a (d2-xi)^b f(xi) dxi`` with
``a = +-1/2`` and ``b`` in {-3/2, -1/2, 1/2}. They are computed as ``sum_j W_j f_j`` with
"hat" weights ``W_j = int (d1-xi)^a (d2-xi)^b h_j(xi) dxi`` (``h_j`` the spline basis): on
each segment the substitution ``d1 - xi = v^2`` removes the square-root end singularity and
Gauss-Legendre in ``v`` integrates the rest (model.md 1.8).

The node arrays grow by one node per step; they are kept in preallocated buffers.
"""

import numpy as np


class Wake:
    """Spline nodes ``x_j`` with ``phibar_x`` and ``A`` values, in growable buffers."""

    def __init__(self, capacity=1024):
        self.x = np.empty(capacity)
        self.phi = np.empty(capacity)
        self.big_a = np.empty(capacity)
        self.count = 0

    def _grow(self, needed):
        if needed <= self.x.size:
            return
        size = max(needed, 2 * self.x.size)
        for name in ('x', 'phi', 'big_a'):
            old = getattr(self, name)
            new = np.empty(size)
            new[:self.count] = old[:self.count]
            setattr(self, name, new)

    def append(self, x, phi, big_a):
        """Commit a node (``x`` must exceed the last node)."""
        self._grow(self.count + 2)
        self.x[self.count] = x
        self.phi[self.count] = phi
        self.big_a[self.count] = big_a
        self.count += 1

    def set_last(self, phi, big_a):
        """Overwrite the values at the last node."""
        self.phi[self.count - 1] = phi
        self.big_a[self.count - 1] = big_a

    def view(self, extra=0):
        """Return ``(x, phi, A)`` views over the committed nodes plus ``extra`` free slots."""
        self._grow(self.count + extra + 1)
        end = self.count + extra
        return self.x[:end], self.phi[:end], self.big_a[:end]

    def values_at(self, x):
        """Linear-spline values ``(phibar_x, A)`` at ``x`` (end values beyond the last node)."""
        n = self.count
        return (float(np.interp(x, self.x[:n], self.phi[:n])),
                float(np.interp(x, self.x[:n], self.big_a[:n])))

    def truncate(self, x):
        """Drop the nodes at or beyond ``x`` and end the spline with an interpolated node at x.

        Used when the wetted region grows backwards (rear Wagner phase) and when a Kutta
        phase restarts from a separation point behind the last node.
        """
        n = self.count
        phi, big_a = self.values_at(x)
        keep = int(np.searchsorted(self.x[:n], x, side='left'))
        self.count = keep
        if keep > 0 and x - self.x[keep - 1] <= 1e-14:
            self.count = keep - 1
        self.append(x, phi, big_a)

    def copy(self):
        """Make an independent copy of the wake (used for trial steps)."""
        other = Wake(self.x.size)
        n = self.count
        other.x[:n] = self.x[:n]
        other.phi[:n] = self.phi[:n]
        other.big_a[:n] = self.big_a[:n]
        other.count = n
        return other


class WakeQuadrature:
    """Hat and box weights of ``(d1-xi)^a (d2-xi)^b`` on a linear spline over ``[0, d1]``.

    Parameters
    ----------
    points : int
        Gauss-Legendre points per segment (in ``v = sqrt(d1 - xi)``).
    """

    def __init__(self, points=4):
        nodes, weights = np.polynomial.legendre.leggauss(points)
        self.unit = 0.5 * (nodes + 1.0)      # on [0, 1]
        self.unit_weights = 0.5 * weights
        self._weights2 = (2.0 * self.unit_weights)[:, None]

    def prepare(self, x, d1, d2):
        """Return the per-segment sample data for nodes ``x`` (ascending, ``x[-1] <= d1``).

        Returns a tuple ``(tau, base_minus, base_plus, gap)`` of arrays of shape
        ``(points, segments)``: at each Gauss point of each segment, ``tau`` is the local
        spline coordinate, ``base_minus`` the factor ``(d1-xi)^{-1/2} dxi`` and ``base_plus``
        the factor ``(d1-xi)^{1/2} dxi`` (Gauss weights and Jacobian included), and
        ``gap = d2 - xi``.
        """
        root = np.sqrt(np.maximum(d1 - x, 0.0))
        va, vb = root[:-1], root[1:]
        span = va - vb
        v = vb + self.unit[:, None] * span
        v2 = v * v
        left = d1 - x[:-1]                          # xi - x_j = (d1 - x_j) - v^2
        tau = (left - v2) / (x[1:] - x[:-1])
        base_minus = self._weights2 * span          # dxi = 2 v dv; (d1-xi)^{-1/2} = 1/v
        base_plus = base_minus * v2
        gap = (d2 - d1) + v2
        return tau, base_minus, base_plus, gap

    @staticmethod
    def hat(tau, factor):
        """Hat weights (one per node) of the sampled integrand ``factor``."""
        total = factor.sum(axis=0)
        right = (factor * tau).sum(axis=0)
        out = np.empty(total.size + 1)
        out[:-1] = total - right
        out[-1] = 0.0
        out[1:] += right
        return out

    @staticmethod
    def box(factor):
        """Box weights (one per segment) of ``factor``: integrals of piecewise constants."""
        return factor.sum(axis=0)
