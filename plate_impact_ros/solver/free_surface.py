"""Free-surface elevation from the displacement potential (paper section 3.1, eqs. 11, 22).

With ``Phi = int_0^t phi d tau`` the elevation is ``eta = Phi_y`` on ``y = 0`` outside the
wetted interval. The mixed problem for ``Phi`` is that of eqs. (13)-(14) with ``phibar_x ->
Phi_x = t phibar_x + A`` in the wake and ``omega_t -> omega`` on the plate (model.md 1.4); the
same Riemann-Hilbert solution ``h = w g``, ``g(z) = sqrt((z - d1)(z - d2)) ~ z``, gives outside
``[d1, d2]``::

    eta(x, t) = K_Phi(x) / (pi g(x)),   g(x) = sign(x - d2) sqrt(|(x - d1)(x - d2)|),
    K_Phi(x) = int_0^{d1} sqrt((d1-xi)(d2-xi)) Phi_x / (xi - x) dxi
             + int_{d1}^{d2} G(xi) omega(xi, t) / (xi - x) dxi

(a principal value in the wake when ``0 < x < d1``). Checked: for the flat plate this is the
classical ``phi_y = V (|x| / sqrt(x^2 - c^2) - 1)``; eqs. (17)-(18) make ``eta`` finite and
equal to ``omega`` at ``d1`` and ``d2``; near ``d1`` the gap follows eq. (22).

The plate integral subtracts ``omega(z)``: ``int sqrt(1-eta^2) f / (eta - z) = int sqrt(1-eta^2)
(f(eta) - f(z)) / (eta - z) + f(z) (-pi (z - sign(z) sqrt(z^2 - 1)))`` for ``|z| > 1``, the
first part by Gauss-Chebyshev (smooth integrand). The wake integral uses the spline product
integration of ``wake.py``, with the same subtraction for the principal value.
"""

import numpy as np

from plate_impact_ros.solver import kernel
from plate_impact_ros.solver.wake import CHEB_Y, FAR_BLOCK, FAR_POINTS, FAR_SEPARATION


def elevation(model, t, a, d1, d2, wx, wphi, wa, x, blocks=None, leaves=None):
    """Return ``eta(x, t)`` (units of eps L) at points ``x`` outside ``[d1, d2]``.

    Parameters
    ----------
    model : HydroModel
        Modes and quadrature rules.
    t : float
        Time.
    a : array (M,)
        Principal coordinates.
    d1, d2 : float
        Wetted interval.
    wx, wphi, wa : arrays
        Wake nodes ending at ``d1`` with ``phibar_x`` and ``A``.
    x : array
        Points with ``x < d1`` or ``x > d2`` (``x != 0``).
    blocks : tuple, optional
        The wake's far blocks, ``Wake.block_arrays()`` (their node indices are those of
        ``wx``). A block usable at ``d1`` (``wake.py``) and as far from a point ``x`` is
        integrated by its moments: O(blocks) instead of O(wake nodes) per point.
    leaves : tuple, optional
        ``Wake.leaf_arrays()``: a block too close to a point is summed by those of its leaves
        (``FAR_BLOCK`` segments) that are far enough from it, by their moments.

    Returns
    -------
    array
        ``eta`` at ``x``.
    """
    return _elevation_and_plate(model, t, a, d1, d2, wx, wphi, wa, x, blocks, leaves)[0]


def _elevation_and_plate(model, t, a, d1, d2, wx, wphi, wa, x, blocks, leaves=None):
    """Return ``(eta, omega)`` at ``x``: ``elevation`` and the plate's ``omega(x - t)``."""
    x = np.asarray(x, dtype=float)
    quad = model.quad
    rule = model.rule_for(0.5 * (d2 - d1))
    weights = rule.w_root * rule.root                           # (pi/N) (1 - y^2)
    low, high, last, xq, nu, *_rest, separation, _points = (
        blocks if blocks is not None else NO_BLOCKS)
    leaves = leaves if leaves is not None else NO_LEAVES
    return kernel.surface_elevation(x, t, a, d1, d2, rule.y, weights, model.modes.lam,
                                    model.modes.by_mode, wx, wphi, wa, quad.unit,
                                    quad.point_weights, (low, high, last, xq, nu, separation),
                                    leaves, CHEB_Y)


NO_BLOCKS = (np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0),
             np.zeros((4, 0)), 0.0, 0.0, FAR_SEPARATION, FAR_POINTS)
NO_LEAVES = (np.zeros((0, 4, FAR_POINTS)), 0, FAR_BLOCK)


# Points and tolerance of the along-the-way checks of eq. (11) (units of eps L). The gap
# omega - eta vanishes like (d1 - x)^{5/2} at a Brillouin-Villat point (eq. 22 with E = 0),
# below the resolution of the wake spline within a few node spacings of d1: points closer
# than CHECK_MARGIN (fraction of the dry length) to the contact points are not checked, and
# only a gap below -CHECK_TOLERANCE counts as contact.
CHECK_POINTS = 24
CHECK_MARGIN = 0.02
CHECK_TOLERANCE = 1e-4
CHECK_INTERVAL = 0.01     # nondimensional time between the checks (driver, kernel runs)
# and once more at the first step whose dry length ahead, t + 1 - d2, is at most this (units
# of L): the last state of a leading-edge stop is not checked (the gap ahead closes there
# with the dry length, and a check reads d2's own arrival as a contact), and a contact met
# after the last check grows into the dry plate by then (docs/validation.md)
CHECK_EDGE_LENGTH = 0.02
BEHIND = np.linspace(0.0, 1.0 - CHECK_MARGIN, CHECK_POINTS)    # fractions of the spans
AHEAD = np.linspace(CHECK_MARGIN, 1.0, CHECK_POINTS)


def _blocks(stepper):
    """Return the stepper's far blocks for ``elevation`` (None: the wake is not compressed)."""
    return stepper.wake.block_arrays() if stepper.compress else None


def _leaves(stepper):
    """Return the stepper's leaves for ``elevation`` (None: the wake is not compressed)."""
    return stepper.wake.leaf_arrays() if stepper.compress else None


def wake_arrays(stepper, ev):
    """Return the wake nodes ``(x, phibar_x, A)`` ending at ``ev.d1`` for an evaluation.

    Views of the wake's buffers when its last node is the evaluation's (a committed step:
    ``Stepper.commit_kutta`` or ``Wake.truncate`` put it there); otherwise copies with the end
    node of the evaluation.
    """
    wake = stepper.wake
    n = wake.count
    xs = wake.x[:n]
    if xs[n - 1] == ev.d1 and (ev.kind != 'kutta' or ev.phi_new is None or (
            wake.phi[n - 1] == ev.phi_new and wake.big_a[n - 1] == ev.a_new)):
        return xs, wake.phi[:n], wake.big_a[:n]
    keep = int(np.searchsorted(xs, ev.d1 - 1e-13, side='left'))
    phi_end, a_end = wake.values_at(ev.d1)
    if ev.kind == 'kutta' and ev.phi_new is not None:
        phi_end, a_end = ev.phi_new, ev.a_new
    return (np.append(xs[:keep], ev.d1), np.append(wake.phi[:keep], phi_end),
            np.append(wake.big_a[:keep], a_end))


def profile(stepper, ev, behind=60, ahead=60, reach=0.4):
    """Free surface on a grid at an evaluation: ``{'t', 'x', 'eta', 'omega', 'd1', 'd2'}``.

    The grid covers the wake ``0 < x < d1`` and ``d2 < x < t + 1 + reach`` (Fig. 6).
    """
    model = stepper.model
    wx, wphi, wa = wake_arrays(stepper, ev)
    u = (np.arange(behind) + 0.5) / behind
    v = (np.arange(ahead) + 0.5) / ahead
    x = np.concatenate([ev.d1 * u, ev.d2 + (ev.t + 1.0 + reach - ev.d2) * v ** 2])
    eta, omega = _elevation_and_plate(model, ev.t, ev.a, ev.d1, ev.d2, wx, wphi, wa, x,
                                      _blocks(stepper), _leaves(stepper))
    on_plate = (x >= ev.t) & (x <= ev.t + 1.0)
    return {'t': ev.t, 'x': x, 'eta': eta, 'omega': np.where(on_plate, omega, np.nan),
            'd1': ev.d1, 'd2': ev.d2}


def contact_check(stepper, ev):
    """Check eq. (11) behind ``d1`` and the dry plate ahead of ``d2``.

    Returns ``(violations, smallest)``: a list of violations ``{'t', 'x', 'gap', 'where'}``
    (``gap = omega - eta`` below ``-CHECK_TOLERANCE``; ``where`` is ``'behind'`` for eq. 11 on
    ``t < x < d1`` or ``'ahead'`` for ``d2 < x < t + 1``), the worst point of each side, and
    ``{side: smallest gap}`` for the sides checked. The points and gaps are
    ``kernel.contact_gaps``'s, which the compiled runs' checks call too.
    """
    points, gap, worst_behind, worst_ahead = stepper.contact_gaps(ev, *wake_arrays(stepper, ev))
    found, smallest = [], {}
    for where, worst in (('behind', worst_behind), ('ahead', worst_ahead)):
        if worst < 0:
            continue
        smallest[where] = float(gap[worst])
        if gap[worst] < -CHECK_TOLERANCE:
            found.append({'t': ev.t, 'x': float(points[worst]), 'gap': float(gap[worst]),
                          'where': where})
    return found, smallest
