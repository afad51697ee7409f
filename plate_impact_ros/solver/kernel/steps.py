"""A stage's evaluations and the solves of ``E(d1) = 0`` (eq. 23), for the steps of ``etd.py``.

``_kutta_eval`` (a Kutta node at ``d1``) and ``_rear_eval`` (the frozen wake truncated at
``d1``) evaluate a stage; ``_resolve_kutta`` solves a Kutta stage's regime (the trailing edge,
or the Brillouin-Villat root by ``_brillouin_villat_root`` and ``_secant``);
``resolve_kutta`` is a single stage of the driver. The codes of regimes and failures that
``Stepper`` turns into its regimes and exceptions, and the layout of the packed constants
(``_unpack``), are defined here.
"""

import math

import numpy as np

from plate_impact_ros.solver.kernel.blocks import _usable_blocks
from plate_impact_ros.solver.kernel.cache import compiled
from plate_impact_ros.solver.kernel.evaluation import evaluate_compiled, KUTTA_CODE


# regimes of a stage (integrator: TRAILING_EDGE, BRILLOUIN_VILLAT, WAGNER_REAR, 'mixed')
# and ABANDONED: a stage outside the regime that the step must keep (the steps' keep)
TRAILING_EDGE_CODE, BRILLOUIN_VILLAT_CODE, WAGNER_REAR_CODE, MIXED_CODE = 0, 1, 2, 3


ABANDONED_CODE = 4


# outcome of a step: OK, or the failure that Stepper turns into its exception
OK, OUT_OF_DOMAIN, SINGULAR, NO_INTERVAL, NO_ROOT, NOT_CONVERGED = 0, 1, 2, 3, 4, 5


# E > 0 at every doubling of u = sqrt(d1 - low) up to u_max: E is sampled at this many
# points evenly in u and the first sign change bracketed (E can dip below zero and rise
# again between two doublings: a root the doubling steps over, docs/validation.md)
BRACKET_SCAN = 64
# between two points of that scan where R2 turns negative, d2' = K(d2)/R2 has a pole, and E
# (eq. 21; its term -d2' K(d2) / (2 delta) is -K(d2)^2 / (2 delta R2)) falls to -inf before
# it: the root just before the pole can lie between two points (_before_the_pole)
POLE_BISECTIONS = 60


# ``hydro.packed_constants``' layout: sizes, then where each part of ``packed`` starts
LAYOUT_FIELDS = ('elastic', 'orders', 'size', 'levels', 'gauss', 'modes', 'by_mode',
                 'table', 'operators', 'reach', 'unit', 'weights2', 'stiffness', 'gravity',
                 'counts', 'mass')


@compiled(inline='always')
def _unpack(packed, layout, lam_max, r):
    """Return the views of ``packed`` an evaluation at half-length ``r`` uses.

    Returns ``(lam, by_mode, y, w_minus, w_plus, weighted_operator, unit, weights2,
    stiffness, gravity, mass, level)`` with the rule of ``HydroModel.rule_for(r)``.
    """
    (elastic, orders, size, levels, gauss, modes, at_by_mode, at_table, at_operators,
     at_reach, at_unit, at_weights2, at_stiffness, at_gravity, at_counts, at_mass) = layout
    level = levels - 1           # HydroModel.rule_for: the first rule whose reach covers r
    for candidate in range(levels):
        if lam_max * r <= packed[at_reach + candidate]:
            level = candidate
            break
    n = int(packed[at_counts + level])
    row = at_table + 3 * size * level
    start = at_operators + size * size * level
    return (packed[:elastic], packed[at_by_mode:at_table].reshape((elastic, 4, orders)),
            packed[row:row + n], packed[row + size:row + size + n],
            packed[row + 2 * size:row + 2 * size + n],
            packed[start:start + n * n].reshape((n, n)), packed[at_unit:at_unit + gauss],
            packed[at_weights2:at_weights2 + gauss], packed[at_stiffness:at_stiffness + modes],
            packed[at_gravity:at_gravity + modes],
            packed[at_mass:at_mass + modes * modes].reshape((modes, modes)), level)


@compiled()
def _kutta_eval(t, a, ad, d2, d1, wake, blocks, constants, status):
    """``Stepper.kutta_eval``: the evaluation with the Kutta node at ``d1``.

    ``wake = (x, phi, big_a, count, compress)``; ``blocks = (low, high, i1, xq, nu, phi0,
    a0, separation, points)``. Returns the kernel's result array; on a failure ``status[0]``
    is set (``OUT_OF_DOMAIN`` or ``SINGULAR``) with ``status[1:]`` = ``t, d1, d2``.
    """
    x, phi, big_a, count, compress = wake
    nodes = count
    if d1 > x[count - 1] + constants[-1]:
        x[count] = d1
        nodes = count + 1
    status[4] += 1.0                         # evaluations (counted as HydroModel.evaluate)
    if not 0.0 < d1 < d2:
        status[0], status[1], status[2], status[3] = OUT_OF_DOMAIN, t, d1, d2
        return np.empty(0)
    usable = _usable_blocks(d1, blocks[0], blocks[1], blocks[7], compress)
    start = blocks[2][usable - 1] if usable > 0 else 0
    return _evaluate_on(t, a, ad, d1, d2, x[start:nodes], phi[start:nodes],
                        big_a[start:nodes], KUTTA_CODE, usable, blocks, constants, status)


@compiled(inline='always')
def _evaluate_on(t, a, ad, d1, d2, wx, wphi, wa, kind, usable, blocks, constants, status):
    """``evaluate_compiled`` on the near wake ``wx, wphi, wa`` and the ``usable`` far blocks.

    The Chebyshev rule of the state from the packed ``constants``; a singular mass matrix
    sets ``status`` (``SINGULAR``). Shared by ``_kutta_eval`` and ``_rear_eval`` (inlined:
    no call that would count the references of its arrays).
    """
    xq_all, nu_all, phi0, a0, points = blocks[3], blocks[4], blocks[5], blocks[6], blocks[8]
    packed, layout, lam_max, first = constants[0], constants[1], constants[2], constants[3]
    # the rule of the state and the constants as views of the one packed array
    (lam, by_mode, y, w_minus, w_plus, weighted_operator, unit, weights2, stiffness, gravity,
     mass, _level) = _unpack(packed, layout, lam_max, 0.5 * (d2 - d1))
    out = evaluate_compiled(t, a, ad, d1, d2, wx, wphi, wa, kind, usable > 0,
                            xq_all[:usable * points], nu_all[:, :usable * points], phi0, a0,
                            lam, by_mode, y, w_minus, w_plus, weighted_operator, unit,
                            weights2, mass, first, stiffness, gravity)
    if out[16] == 0.0:
        status[0], status[1], status[2], status[3] = SINGULAR, t, d1, d2
    return out


@compiled()
def _secant(t, a, ad, d2, low, u0, u_low, u_high, wake, blocks, constants, status, tol):
    """``Stepper._secant``: ``E(u) = 0`` from ``u0``; returns ``(found, d1, out)``.

    ``tol = (root_tol, accept_step, iterations, interpolate_tol)``
    (``integrator.STEP_TOLERANCES``); ``status[5]`` holds the slope ``dE/dd1`` at the last
    root (NaN: none yet) and is updated on success. A root close enough to the last two
    iterates takes their linear interpolation (``integrator._interpolable``).
    """
    root_tol, accept_step, iterations, interpolate_tol = tol
    u = u0
    out = _kutta_eval(t, a, ad, d2, low + u * u, wake, blocks, constants, status)
    if status[0] != OK:
        return False, 0.0, out
    slope = status[5]
    if math.isnan(slope):
        u_prev = u0 * (1.0 - 1e-3)
        out_prev = _kutta_eval(t, a, ad, d2, low + u_prev * u_prev, wake, blocks, constants,
                               status)
        if status[0] != OK:
            return False, 0.0, out
        slope = (out[6] - out_prev[6]) / (u - u_prev)
    else:
        slope *= 2.0 * u0                     # dE/du at the guess
    u_back = math.nan
    out_back = out
    for _ in range(iterations):
        if not slope < 0.0:
            return False, 0.0, out
        step = -out[6] / slope
        if abs(step) < root_tol * max(1.0, u) or out[6] == 0.0:
            status[5] = slope / (2.0 * u)
            return True, low + u * u, out
        if (not math.isnan(u_back) and abs((u + step - u_back) * step) <= interpolate_tol * u * u
                and out_back.size == out.size):
            w = step / (u - u_back)
            root = u + step
            status[5] = slope / (2.0 * root)
            return True, low + root * root, out + w * (out - out_back)
        u_new = u + step
        if not u_low < u_new < u_high:
            return False, 0.0, out
        out_new = _kutta_eval(t, a, ad, d2, low + u_new * u_new, wake, blocks, constants,
                              status)
        if status[0] != OK:
            return False, 0.0, out_new
        slope = (out_new[6] - out[6]) / (u_new - u)
        u_back, out_back = u, out
        u, out = u_new, out_new
        if abs(step) < accept_step * max(1.0, u) and slope < 0.0:
            status[5] = slope / (2.0 * u)
            return True, low + u * u, out
    return False, 0.0, out


@compiled()
def _first_trial(e_low, slope, u_small, u_max):
    """Return the first trial ``u`` of the bracket search when the guess is of no use.

    One Newton step from ``low`` with the last root's ``dE/dd1`` (``slope``, NaN: none):
    ``d1 - low = E(low+) / (-slope)``, kept within ``[2 u_small, u_max / 2]``; without a
    slope ``10 u_small``. The search doubles ``u`` from there. (Measured, the paper's case with
    etd4: the roots at a departure from the trailing edge or behind a guess that fell behind
    ``low`` lie 6e-5 to 4e-3 ahead of it, 12 doublings from ``10 u_small``.)
    """
    u0 = 10.0 * u_small
    if slope < 0.0 and e_low > 0.0:
        u0 = max(math.sqrt(e_low / -slope), 2.0 * u_small)
    return min(u0, 0.5 * u_max)


@compiled()
def _before_the_pole(t, a, ad, d2, low, u_lo, u_hi, wake, blocks, constants, status):
    """Return ``(found, u, E)``: ``E <= 0`` with ``R2 > 0`` just before a pole of ``d2'``.

    ``R2`` (``out[4]``, eq. 18 differentiated) is positive at ``u_lo`` and not at ``u_hi``:
    bisect on its sign until a midpoint on the pole's near side has ``E <= 0``, at most
    ``POLE_BISECTIONS`` times. Not found: ``E`` stays positive up to the pole (or a failure,
    in ``status``). (Measured: 14.31 deg, 13.59, 6.15 m/s, pitch rate 2.92 rad/s, M = 6,
    ventilated, at t = 0.9165: E > 0 from the last wake node to d1 = 0.926131 and below zero
    only from there to the pole at 0.926155, 4e-3 of u_max wide, between two of the 64.)
    """
    for _ in range(POLE_BISECTIONS):
        mid = 0.5 * (u_lo + u_hi)
        out_m = _kutta_eval(t, a, ad, d2, low + mid * mid, wake, blocks, constants, status)
        if status[0] != OK:
            return False, mid, math.nan
        if out_m[4] > 0.0:
            if out_m[6] <= 0.0:
                return True, mid, out_m[6]
            u_lo = mid
        else:
            u_hi = mid
    return False, u_lo, math.nan


@compiled()
def _brillouin_villat_root(t, a, ad, d2, low, guess, wake, blocks, constants, status, tol):
    """``Stepper.brillouin_villat_root``: returns ``(regime code, d1, out)``.

    ``guess`` NaN: none. ``WAGNER_REAR_CODE`` when ``E(low+) < 0``; failures in ``status``.
    """
    root_tol = tol[0]
    delta = d2 - low
    if not delta > 0.0:
        status[0], status[1], status[2], status[3] = NO_INTERVAL, t, low, d2
        return WAGNER_REAR_CODE, math.nan, np.empty(0)
    u_max = math.sqrt(0.999 * delta)
    u_small = math.sqrt(1e-12 * max(delta, 1e-300)) + 1e-7
    if low + 4.0 * u_small ** 2 < guess < low + 0.9 * u_max ** 2:
        found, d1, out = _secant(t, a, ad, d2, low, math.sqrt(guess - low), 4.0 * u_small,
                                 u_max, wake, blocks, constants, status, tol)
        if status[0] != OK:
            return WAGNER_REAR_CODE, math.nan, out
        if found:
            return BRILLOUIN_VILLAT_CODE, d1, out
    out_small = _kutta_eval(t, a, ad, d2, low + u_small * u_small, wake, blocks, constants,
                            status)
    if status[0] != OK:
        return WAGNER_REAR_CODE, math.nan, out_small
    if out_small[6] < 0.0:
        return WAGNER_REAR_CODE, math.nan, np.empty(0)
    u0 = math.nan
    if guess > low:
        u0 = math.sqrt(max(guess - low, 0.0))
    if math.isnan(u0) or u0 <= u_small or u0 >= u_max:
        u0 = _first_trial(out_small[6], status[5], u_small, u_max)
    lo_u, lo_e = u_small, out_small[6]
    hi_u = hi_e = math.nan
    out0 = _kutta_eval(t, a, ad, d2, low + u0 * u0, wake, blocks, constants, status)
    if status[0] != OK:
        return WAGNER_REAR_CODE, math.nan, out0
    if out0[6] > 0.0:
        lo_u, lo_e = u0, out0[6]
    else:
        hi_u, hi_e = u0, out0[6]
    trial = u0
    while math.isnan(hi_u):                  # bracket: doubling u (the first root)
        trial = min(2.0 * trial, u_max)
        out_t = _kutta_eval(t, a, ad, d2, low + trial * trial, wake, blocks, constants,
                            status)
        if status[0] != OK:
            return WAGNER_REAR_CODE, math.nan, out_t
        if out_t[6] > 0.0:
            lo_u, lo_e = trial, out_t[6]
            if trial >= u_max:
                break
        else:
            hi_u, hi_e = trial, out_t[6]
    if math.isnan(hi_u):
        # E > 0 at every doubling: its first root may lie between two of them
        lo_u, lo_e, lo_r2 = u_small, out_small[6], out_small[4]
        for i in range(1, BRACKET_SCAN + 1):
            trial = u_small + (u_max - u_small) * i / BRACKET_SCAN
            out_t = _kutta_eval(t, a, ad, d2, low + trial * trial, wake, blocks, constants,
                                status)
            if status[0] != OK:
                return WAGNER_REAR_CODE, math.nan, out_t
            if out_t[6] <= 0.0:
                hi_u, hi_e = trial, out_t[6]
                break
            if lo_r2 > 0.0 and not out_t[4] > 0.0:
                # a pole of d2' between the two points: E < 0 just before it?
                found, u_p, e_p = _before_the_pole(t, a, ad, d2, low, lo_u, trial, wake,
                                                   blocks, constants, status)
                if status[0] != OK:
                    return WAGNER_REAR_CODE, math.nan, out_t
                if found:
                    hi_u, hi_e = u_p, e_p
                    break
            lo_u, lo_e, lo_r2 = trial, out_t[6], out_t[4]
        if math.isnan(hi_u):
            status[0], status[1], status[2], status[3] = NO_ROOT, t, low, d2
            return WAGNER_REAR_CODE, math.nan, out_t
    # regula falsi (Illinois) on the bracket, in d1 - low = u^2 where E is nearly linear
    side = 0
    best = np.empty(0)
    best_d1 = math.nan
    converged = False
    for _ in range(60):
        w_lo, w_hi = lo_u * lo_u, hi_u * hi_u
        u = math.sqrt(max(w_hi - hi_e * (w_hi - w_lo) / (hi_e - lo_e), 0.0))
        if not lo_u < u < hi_u:
            u = 0.5 * (lo_u + hi_u)
        out_u = _kutta_eval(t, a, ad, d2, low + u * u, wake, blocks, constants, status)
        if status[0] != OK:
            return WAGNER_REAR_CODE, math.nan, out_u
        best, best_d1 = out_u, low + u * u
        if out_u[6] > 0.0:
            lo_u, lo_e = u, out_u[6]
            if side == -1:
                hi_e *= 0.5
            side = -1
        else:
            hi_u, hi_e = u, out_u[6]
            if side == 1:
                lo_e *= 0.5
            side = 1
        if hi_u - lo_u < root_tol * max(1.0, hi_u) or out_u[6] == 0.0:
            converged = True
            break
    if not converged:
        status[0], status[1] = NOT_CONVERGED, t
        return WAGNER_REAR_CODE, math.nan, best
    return BRILLOUIN_VILLAT_CODE, best_d1, best


@compiled()
def _resolve_kutta(t, a, ad, d2, guess, ventilation, keep, wake, blocks, constants, status,
                   tol):
    """``Stepper.resolve_kutta``: returns ``(regime code, d1, out)``.

    ``keep`` ``TRAILING_EDGE_CODE``: ``ABANDONED_CODE`` instead of the Brillouin-Villat root
    when ``E > 0`` at the trailing edge (the step is repeated shorter whatever the root).
    """
    x, count, node_tol = wake[0], wake[3], constants[-1]
    last = x[count - 1]
    if t >= last - node_tol:
        d1 = max(t, last)
        out = _kutta_eval(t, a, ad, d2, d1, wake, blocks, constants, status)
        if status[0] != OK:
            return WAGNER_REAR_CODE, math.nan, out
        if not ventilation or out[6] <= 0.0:
            return TRAILING_EDGE_CODE, d1, out
        if keep == TRAILING_EDGE_CODE:
            return ABANDONED_CODE, math.nan, out
        low = max(t, last)
    else:
        low = last
    return _brillouin_villat_root(t, a, ad, d2, low, guess, wake, blocks, constants, status,
                                  tol)


@compiled(nogil=True)
def resolve_kutta(t, a, ad, d2, guess, ventilation, low, tol, wake, blocks, constants,
                  status):
    """Return ``(regime code, d1, out)`` of a single stage of the driver.

    ``Stepper.resolve_kutta`` (``low`` NaN) or ``Stepper.brillouin_villat_root`` from ``low``.
    """
    if math.isnan(low):
        return _resolve_kutta(t, a, ad, d2, guess, ventilation, -1, wake, blocks, constants,
                              status, tol)
    return _brillouin_villat_root(t, a, ad, d2, low, guess, wake, blocks, constants, status,
                                  tol)


@compiled()
def _rear_eval(t, a, ad, d2, d1, kind, wake, blocks, constants, status):
    """``Stepper.rear_eval``: the frozen wake truncated at ``d1``, its end interpolated."""
    x, phi, big_a, count, compress = wake
    keep = np.searchsorted(x[:count], d1 - constants[-1], side='left')
    phi_end = np.interp(d1, x[:count], phi[:count])
    a_end = np.interp(d1, x[:count], big_a[:count])
    usable = _usable_blocks(d1, blocks[0], blocks[1], blocks[7], compress)
    start = blocks[2][usable - 1] if usable > 0 else 0
    size = max(keep - start, 0) + 1
    wx = np.empty(size)
    wphi = np.empty(size)
    wa = np.empty(size)
    for j in range(size - 1):
        wx[j] = x[start + j]
        wphi[j] = phi[start + j]
        wa[j] = big_a[start + j]
    wx[size - 1], wphi[size - 1], wa[size - 1] = d1, phi_end, a_end
    status[4] += 1.0
    if not 0.0 < d1 < d2:
        status[0], status[1], status[2], status[3] = OUT_OF_DOMAIN, t, d1, d2
        return np.empty(0)
    return _evaluate_on(t, a, ad, d1, d2, wx, wphi, wa, kind, usable, blocks, constants,
                        status)
