"""The plain steps of the driver's loop, compiled: ``kutta_run`` and ``rear_run``.

Consecutive steps in which nothing but the step happens (the wake node committed, the
samples recorded, the wake compressed, the free-surface checks of ``_run_check``); the first
other step goes back to ``driver.py`` unapplied.
"""

import math

import numpy as np

from plate_impact_ros.solver.kernel.blocks import _compress, _compress_due
from plate_impact_ros.solver.kernel.cache import compiled
from plate_impact_ros.solver.kernel.elevation import surface_elevation
from plate_impact_ros.solver.kernel.etd import etd_kutta_step, etd_rear_step
from plate_impact_ros.solver.kernel.steps import (_unpack, BRILLOUIN_VILLAT_CODE, OK,
                                                  OUT_OF_DOMAIN, WAGNER_REAR_CODE)

# the stops of a state (``_end_of_impact``)
ALPHA_END, EXIT_END, EDGE_END = 1, 2, 3


@compiled()
def _end_bound(left, fraction, floor, landing_ratio):
    """Return the bound of a step approaching an end, ``left`` the time left at its rate.

    The ends: alpha = 0 and the wetted region reaching the leading edge. ``fraction`` of the
    time left while that is above the events' resolution ``floor``; then steps of ``floor``
    until at most two are left, one step that lands ``floor / landing_ratio`` short of the
    predicted end (the last sample, where the force is largest, then lies that close to the
    stop instead of anywhere within ``floor``), and the step that crosses.
    ``_step_bounds`` calls it.
    """
    if fraction * left >= floor:
        return fraction * left
    landing = floor / landing_ratio
    if 2.0 * landing < left <= 2.0 * floor:
        return left - landing
    return floor


@compiled()
def _step_bounds(t, d1, d2, dd2, a1, ad1, cap, growth, step, rules):
    """Return the largest step from a state: ``events.step_size``'s bounds, and the runs'.

    ``min(cap, growth t, rules[0] (d2 - d1) / d2')``: the regime's largest step
    (``Stepper.step_cap``), the geometric start, the forward contact point moving at most a
    fraction of the wetted length; and ``rules[11] / |d2' - 1|``, the forward contact point
    moving at most ``rules[11]`` along the plate, whose mode shapes move with it at unit speed
    (``Stepper.d2_advance``; 0 bounds nothing). Then the approaches to
    the ends: ``rules[8]`` of the time left until the wetted region reaches the leading
    edge, ``(t + 1 - d2) / (d2' - 1)`` (while ``d2' > 1``), and ``rules[9]`` of the time
    left until the mean angle's coordinate ``a1`` reaches zero at its rate ``ad1`` (while it
    falls), by ``_end_bound`` with the events'
    resolution ``step / rules[4]`` and ``rules[10]``; a fraction 0 bounds nothing. The loads
    are largest at either end: the pressure at the leading edge drives the modes where they
    are largest, and the force of a ventilated impact rises steeply as alpha falls to zero
    (the paper's case: by 10 % in its last 6e-4 L/U, docs/integrator2.md).
    """
    dt = min(cap, growth * t, rules[0] * (d2 - d1) / max(dd2, 1e-300))
    if rules[11] > 0.0 and dd2 != 1.0:
        dt = min(dt, rules[11] / abs(dd2 - 1.0))
    if rules[8] > 0.0 and dd2 > 1.0:
        dt = min(dt, _end_bound((t + 1.0 - d2) / (dd2 - 1.0), rules[8], step / rules[4],
                                rules[10]))
    if rules[9] > 0.0 and ad1 < 0.0 < a1:
        dt = min(dt, _end_bound(a1 / -ad1, rules[9], step / rules[4], rules[10]))
    return dt


@compiled()
def _plain_step_size(t, d1, d2, dd2, rate, a1, ad1, limits, rules):
    """Return the step size of ``driver.integrate`` if it is plain, else NaN (``kutta_run``).

    ``_step_bounds`` with the regime's largest step ``limits[8]``; ``a1``, ``ad1``: the mean
    angle's coordinate and its rate.
    """
    step, target = limits[0], limits[2]
    exit_length, rate_large, min_step = rules[1], rules[2], rules[3]
    dt = _step_bounds(t, d1, d2, dd2, a1, ad1, limits[8], limits[1], step, rules)
    closing = (1.0 if math.isnan(rate) else rate) - dd2
    if d2 - d1 < exit_length and closing > 0.0:
        return math.nan                     # a small wetted region that closes
    if dd2 > rate_large or dt < min_step:
        return math.nan                     # a Wagner turning point may be near
    if math.ceil((target - t) / dt - 1e-9) <= 2:
        return math.nan                     # the landing on the next output time
    return dt


@compiled()
def _end_of_impact(t, d1, d2, a1, shrink, step, rules):
    """Return the stop a state ends the impact with (0: none, else a code ``*_END``).

    In this order: the mean angle's coordinate ``a1`` below zero (``alpha_negative``); the
    wetted region closing within the events' resolution, ``d2 - d1 < min(rules[1],
    shrink step / rules[4])`` with ``shrink = d1' - d2'`` (``plate_exit``: ``Delta d2 <= 0.1
    (d2 - d1)`` refines the steps on the way, and a small wetted length that closes later,
    e.g. a tiny early wetted region, is followed further); the wetted region at the leading
    edge, ``d2 - t >= 1`` (``leading_edge_wetted``). ``stops.end_stop`` and the runs'
    ``_plain_after`` call it.
    """
    if a1 < 0.0:
        return ALPHA_END
    if d2 - d1 < min(rules[1], shrink * step / rules[4]):
        return EXIT_END
    if d2 - t >= 1.0:
        return EDGE_END
    return 0


@compiled()
def _plain_after(t_n, d1_n, d2_n, a1_n, shrink, out, m, done, limits, rules):
    """Return True if a result needs of the driver only its commit (see ``kutta_run``).

    ``check_evaluation``, and none of the stops (``alpha < 0``, the plate exit, the leading
    edge, ``t_end``, the step limit) or landings of ``driver.integrate`` after it (its
    free-surface checks the runs make themselves, ``_run_check``), and not the step whose dry
    length ahead first falls to ``limits[9]`` (the driver's check before the leading edge;
    -inf once made).
    """
    step, t_end = limits[0], limits[4]
    steps_left, first_target = int(limits[5]), limits[6]
    landing = rules[5]
    dd2_n = out[1]
    total = dd2_n + out[7] + out[3] + out[4]                # check_evaluation
    for j in range(m):
        total += out[17 + j]
    return not (not math.isfinite(total) or d2_n <= d1_n or dd2_n <= 0.0
                or _end_of_impact(t_n, d1_n, d2_n, a1_n, shrink, step, rules) != 0
                or abs(t_n - first_target) <= landing * 10
                or t_n >= t_end - landing or done + 1 >= steps_left
                or t_n + 1.0 - d2_n <= limits[9])


@compiled()
def _first_argmin(values, start, stop):
    """Return the index of ``values[start:stop]``'s minimum as numpy's ``argmin`` picks it.

    The first of equal minima; the first NaN wins.
    """
    best, where = values[start], start
    for i in range(start + 1, stop):
        if best != best:
            break
        value = values[i]
        if value < best or value != value:
            best, where = value, i
    return where


@compiled()
def contact_gaps(t, a, d1, d2, wx, wphi, wa, blocks, constants, far_block, check):
    """Return the free-surface check's ``(points, gap, worst behind, worst ahead)``.

    ``free_surface.contact_check`` and ``_run_check`` both call it. The points are the
    ``BEHIND`` fractions of the dry plate behind ``d1`` (``t < x < d1``, eq. 11) and the
    ``AHEAD`` fractions of the dry plate ahead of ``d2`` (``d2 < x < t + 1``), each side only
    where it is longer than 1e-6, without ``x <= 0`` and ``x = d1``; ``gap = omega - eta``
    there, by ``surface_elevation`` on the wake nodes ``wx, wphi, wa`` ending at ``d1`` with
    the far ``blocks`` (``Wake.block_arrays()``), the model's ``constants`` and ``check =
    (weights, BEHIND, AHEAD, CHECK_TOLERANCE, CHECK_INTERVAL, CHEB_Y, leaf_nu)``
    (``weights[level]`` the ladder rule's ``w_root root``). The worst point of each side is
    the index of its smallest gap as ``numpy.argmin`` picks it, -1 without that side.
    """
    weights, behind, ahead = check[0], check[1], check[2]
    cheb_y, leaf_nu = check[5], check[6]
    points = np.empty(behind.size + ahead.size)
    n_behind = 0
    if d1 - t > 1e-6:
        span = d1 - t
        for fraction in behind:
            xv = t + span * fraction
            if xv > 0.0 and xv != d1:
                points[n_behind] = xv
                n_behind += 1
    n = n_behind
    span = t + 1.0 - d2
    if span > 1e-6:
        for fraction in ahead:
            xv = d2 + span * fraction
            if xv > 0.0 and xv != d1:
                points[n] = xv
                n += 1
    if n == 0:
        return points[:0], np.empty(0), -1, -1
    (lam, by_mode, y, _w_minus, _w_plus, _operator, unit, weights2, _stiffness, _gravity,
     _mass, level) = _unpack(constants[0], constants[1], constants[2], 0.5 * (d2 - d1))
    i1 = blocks[2]
    leaf_count = (i1[i1.size - 1] if i1.size > 0 else 0) // far_block
    eta, omega = surface_elevation(points[:n], t, a, d1, d2, y, weights[level, :y.size],
                                   lam, by_mode, wx, wphi, wa, unit, weights2,
                                   (blocks[0], blocks[1], i1, blocks[3], blocks[4], blocks[7]),
                                   (leaf_nu, leaf_count, far_block), cheb_y)
    gap = np.empty(n)
    for i in range(n):
        gap[i] = omega[i] - eta[i]
    worst_behind = _first_argmin(gap, 0, n_behind) if n_behind > 0 else -1
    worst_ahead = _first_argmin(gap, n_behind, n) if n > n_behind else -1
    return points[:n], gap, worst_behind, worst_ahead


@compiled()
def _run_check(t, a, d1, d2, x, phi, big_a, count, blocks, constants, far_block, check):
    """``free_surface.contact_check`` inside a run: ``(violation, smallest gap ahead)``.

    ``contact_gaps`` on the wake ending at ``d1`` as ``free_surface.wake_arrays`` gives it
    (the committed buffers; a node at ``d1`` with the last node's values appended in the
    spare slot when ``d1`` lies ahead of it, a rear phase that has not truncated; the last
    node moved to ``d1`` for the call when it lies within the node tolerance).
    ``violation``: a side's smallest gap below ``-CHECK_TOLERANCE`` (the driver then repeats
    the check with its bookkeeping); the gap ahead is ``inf`` without that side.
    """
    end, nodes = x[count - 1], count
    if end != d1:
        if np.searchsorted(x[:count], d1 - constants[-1]) == count:
            x[count], phi[count], big_a[count] = d1, phi[count - 1], big_a[count - 1]
            nodes = count + 1
        else:
            x[count - 1] = d1
    _points, gap, worst_behind, worst_ahead = contact_gaps(
        t, a, d1, d2, x[:nodes], phi[:nodes], big_a[:nodes], blocks, constants, far_block,
        check)
    x[count - 1] = end
    tolerance = check[3]
    violation = worst_behind >= 0 and gap[worst_behind] < -tolerance
    gap_ahead = math.inf
    if worst_ahead >= 0:
        gap_ahead = gap[worst_ahead]
        violation = violation or gap_ahead < -tolerance
    return violation, gap_ahead


@compiled()
def _record_sample(record, index, t_n, d1_n, d2_n, dd1_n, out, a_n, ad_n, regime):
    """``samples.SampleRecorder.add`` of a result array (columns ``SampleRecorder.FIELDS``)."""
    scalars, rec_a, rec_ad, rec_add, regimes = record[0], record[1], record[2], record[3], \
        record[4]
    m = a_n.size
    row = scalars[index]
    row[0], row[1], row[2], row[3], row[4], row[5] = t_n, d1_n, d2_n, out[7], out[8], out[6]
    row[6], row[7], row[8], row[9], row[10], row[11] = out[2], dd1_n, out[1], out[9], \
        out[10], out[14]
    rec_a[index] = a_n
    rec_ad[index] = ad_n
    rec_add[index] = out[17:17 + m]
    regimes[index] = regime


@compiled(nogil=True)
def kutta_run(t, a, ad, add, d1, d2, dd2, regime, rate, history, limits, rules, ventilation,
              tol, leaf_rule, check, wet, memo, wake, blocks, constants, status, record):
    """Consecutive plain steps of a Kutta phase: the loop of ``driver.integrate``, compiled.

    A plain step is one in which nothing but the step happens: its step size is the
    ``min(step, start_growth t, 0.1 (d2 - d1)/d2')`` of the driver with no landing within two
    steps, no small closing wetted region and ``d2' <= D2_RATE_LARGE`` (no turning point near);
    the step (``etd.etd_kutta_step``, ETDRK4 from the wet mass ``wet`` of the state's
    evaluation, decomposed once per start in ``memo``, ``etd._frozen``; halved while the
    regime changes as in ``events.advance``, the next step then bounded by the shorter one
    as by the driver's bracket) stays in
    ``regime`` (0 trailing edge, 1 Brillouin-Villat),
    passes ``check_evaluation``, stops nothing (``alpha``, the plate exit, the leading edge,
    ``t_end``, the step limit), is not followed by a landing and is not the step at which
    the driver checks the free surface before the leading edge (``limits[9]``). For
    each plain step this does what the driver does (the wake node committed, ``rate``, the
    Brillouin-Villat history of ``Stepper.remember``, one output sample written to
    ``record``, ``Wake.compress`` by ``_compress``: the blocks come back with ``compressed``
    True if they changed; the free-surface check when ``next_check`` is reached, by
    ``_run_check``: without a violation the run goes on with the next check time and the
    check's time and gap ahead for the driver's interpolation of a later contact, with one
    it returns after that step, ``checked`` True, and the driver makes the check again and
    acts on it) and goes on. The first step
    that is not plain is returned unapplied as ``pending`` (its regime code, ``d1``, result
    array, ``a``, ``a'``, ``d2``, ``dt`` and the step size first attempted; a switch located
    to ``dt_nominal / EVENT_REFINEMENT`` comes back so): the driver carries it out with the
    Python code
    (``events.advance(..., first=pending)``), so that every event, switch and stop has one
    implementation. Returns before a step (nothing pending) when the step size is not plain or
    the buffers are full.

    ``limits = [step, start_growth, target, next_check, t_end, steps_left, first_target,
    bracket, the regime's largest step, the dry length of the edge check]`` (``step`` the
    nominal one, which sets the events' resolution ``step / EVENT_REFINEMENT``;
    ``Stepper.step_cap``; the last ``_plain_after``'s),
    ``rules = (d2 fraction, EXIT_LENGTH, D2_RATE_LARGE, MIN_STEP, EVENT_REFINEMENT,
    LANDING_TOL, FAR_BLOCK, CORRECTOR_POINTS, leading-edge fraction, alpha fraction,
    END_LANDING, d2 advance)`` (the stepper's: ``Stepper.d2_step_fraction``,
    ``Stepper.d2_advance``, ``_step_bounds``); ``check`` as
    ``_run_check`` takes it;
    ``record = (scalars, a, a', a'', regimes, index)`` with the ``samples.SampleRecorder``
    columns. Returns the run's state, the blocks, the bracket, ``(next_check, t and gap
    ahead of the last check, checked)`` and the pending step.
    """
    x, phi, big_a, count, compress = wake
    steps_left = int(limits[5])
    far_block, keep = rules[6], rules[7]
    node_tol = constants[-1]
    index = record[5]
    m = a.size
    hist = np.empty((keep, 2))
    k = history.shape[0]
    hist[:k] = history
    done = 0
    last = np.empty(0)
    previous_dd2 = dt_previous = math.nan
    pending = compressed = False
    p_code, p_d1, p_dt, p_attempted = -1, math.nan, math.nan, math.nan
    p_out, p_a, p_ad, p_d2 = last, a, ad, d2
    bracket = limits[7]                     # driver.integrate's bracket (NaN: None)
    dt_event = limits[0] / rules[4]
    next_check, last_check_t, last_check_gap, checked = limits[3], math.nan, math.nan, False
    while done < steps_left and index < record[0].shape[0] and count + 2 < x.size:
        dt = _plain_step_size(t, d1, d2, dd2, rate, a[1], ad[1], limits, rules)
        if math.isnan(dt):
            break
        if not math.isnan(bracket):
            dt = min(dt, bracket)
        attempted = dt
        while True:                         # events.advance: halve while the regime changes
            code, d1_n, out, a_n, ad_n, d2_n = etd_kutta_step(
                t, a, ad, add, d1, d2, dd2, wet, memo, dt, rate, hist[:k], ventilation,
                regime if dt > dt_event else -1, tol,
                (x, phi, big_a, count, compress), blocks, constants, status)
            if status[0] != OK or code == regime or not dt > dt_event:
                break
            dt *= 0.5
        plain = status[0] == OK and code == regime
        t_n = t + dt
        appended = False
        if plain:
            appended = d1_n > x[count - 1] + node_tol
            count_n = count + 1 if appended else count
            plain = _plain_after(t_n, d1_n, d2_n, a_n[1], (d1_n - d1) / dt - out[1], out, m,
                                 done, limits, rules)
        if not plain:
            pending = True
            p_code, p_d1, p_out, p_a, p_ad, p_d2, p_dt = code, d1_n, out, a_n, ad_n, d2_n, dt
            p_attempted = attempted
            break
        bracket = dt if dt < attempted else math.nan
        # Stepper.commit_kutta (compress has nothing to do), rate, Stepper.remember
        if appended:
            x[count], phi[count], big_a[count] = d1_n, out[11], out[12]
        else:
            phi[count - 1], big_a[count - 1] = out[11], out[12]
        count = count_n
        rate = (d1_n - d1) / dt
        previous_dd2, dt_previous = dd2, dt
        if regime == BRILLOUIN_VILLAT_CODE:
            if k == keep:
                for r in range(keep - 1):
                    hist[r, 0], hist[r, 1] = hist[r + 1, 0], hist[r + 1, 1]
                k -= 1
            hist[k, 0], hist[k, 1] = t_n, d1_n
            k += 1
        else:
            k = 0
        _record_sample(record, index, t_n, d1_n, d2_n, math.nan, out, a_n, ad_n, regime)
        index += 1
        t, a, ad, add, d1, d2, dd2 = t_n, a_n, ad_n, out[17:17 + m], d1_n, d2_n, out[1]
        wet = out[out.size - m * m:].reshape((m, m))      # eq. (31)'s, for the next step
        last = out
        done += 1
        if compress and _compress_due(x, count, d1, blocks[0], blocks[1], blocks[2],
                                      blocks[7], far_block):
            # Stepper.commit_kutta's Wake.compress (tested first: fewer arrays passed)
            changed, blocks = _compress(x, phi, big_a, count, d1, blocks, far_block, leaf_rule)
            compressed = compressed or changed
        if t >= next_check:               # the driver's check of eq. (11) and the dry plate
            violation, gap_ahead = _run_check(t, a, d1, d2, x, phi, big_a, count, blocks,
                                              constants, far_block, check)
            if violation:
                checked = True            # the driver makes this check again and acts on it
                break
            next_check = t + check[4]
            last_check_t, last_check_gap = t, gap_ahead
    return (done, index, count, hist[:k].copy(), last, t, a, ad, d1, d2, rate, previous_dd2,
            dt_previous, compressed, blocks, bracket, next_check, last_check_t, last_check_gap,
            checked, pending, p_code, p_d1, p_out, p_a, p_ad, p_d2, p_dt, p_attempted)


@compiled(nogil=True)
def rear_run(t, a, ad, add, d1, d2, dd1, dd2, rate, kind, limits, rules, check, wet, memo,
             wake, blocks, constants, status, record):
    """Consecutive plain steps of the rear Wagner phase (``kutta_run`` for ``etd_rear_step``).

    Plain as in ``kutta_run``, and: ``d1`` stays ahead of the trailing edge and ``d1' =
    K(d1)/S1 <= 0`` (no return to a Kutta phase), ``c1 >= 0`` (no suction episode, eq. 12)
    and the truncation of the wake at the new ``d1`` (``Wake.truncate``: the end node
    interpolated) leaves the far blocks whole. A step that reaches the trailing edge or turns
    ``d1'`` positive is halved as by ``events.advance`` (not when ``d1' > 0`` already at its
    start: the creep of ``events.try_kutta``) or has a stage outside ``0 < d1 < d2`` (a fold of eq.
    17 within the step, ``docs/rear_fold.md``), and the next steps are bounded by the driver's
    bracket as in ``kutta_run``, and makes the free-surface checks as ``kutta_run``. ``kind``
    is ``REAR_CODE`` (the driver does not call this in a pinned phase); ``rate`` is the
    driver's (``d1'`` of the last step).
    Returns ``(done, index, count, out, t, a, a', d1, d2, rate, previous d2', dt, bracket,
    next_check, t and gap ahead of the last check, checked, pending, out, a, a', d1, d2, dt,
    dt attempted)``.
    """
    x, phi, big_a, count, compress = wake
    i1 = blocks[2]
    index = record[5]
    m = a.size
    done = 0
    last = np.empty(0)
    previous_dd2 = dt_previous = math.nan
    pending = False
    p_dt = p_attempted = math.nan
    p_out, p_a, p_ad, p_d1, p_d2 = last, a, ad, d1, d2
    bracket = limits[7]                     # driver.integrate's bracket (NaN: None)
    dt_event = limits[0] / rules[4]
    far_block = rules[6]
    next_check, last_check_t, last_check_gap, checked = limits[3], math.nan, math.nan, False
    while done < int(limits[5]) and index < record[0].shape[0] and count + 2 < x.size:
        dt = _plain_step_size(t, d1, d2, dd2, rate, a[1], ad[1], limits, rules)
        if math.isnan(dt):
            break
        if not math.isnan(bracket):
            dt = min(dt, bracket)
        attempted = dt
        while True:                         # events.advance: halve while the regime changes
            out, a_n, ad_n, d1_n, d2_n = etd_rear_step(
                t, a, ad, add, d1, d2, dd1, dd2, wet, memo, dt, kind,
                (x, phi, big_a, count, compress), blocks, constants, status)
            if status[0] == OUT_OF_DOMAIN and dt > dt_event:
                status[0] = OK              # events.advance: a stage left 0 < d1 < d2
                dt *= 0.5
                continue
            if status[0] != OK:
                break
            # the regime of the step's end ('to_edge', 'try_kutta'; 'creep' is not halved)
            switch = not d1_n > t + dt or (out[15] > 0.0 and not dd1 > 0.0)
            if not switch or not dt > dt_event:
                break
            dt *= 0.5
        t_n = t + dt
        plain = status[0] == OK and d1_n > t_n
        if plain:
            plain = (out[15] <= 0.0 and out[9] >= 0.0
                     and _plain_after(t_n, d1_n, d2_n, a_n[1], out[0] - out[1], out, m, done,
                                      limits, rules))
        truncate = False
        if plain:
            truncate = d1_n < x[count - 1]
            if truncate:
                # Wake.truncate(d1_n): the end node interpolated, later nodes dropped
                keep = np.searchsorted(x[:count], d1_n)
                count_n = keep - 1 if keep > 0 and d1_n - x[keep - 1] <= 1e-14 else keep
                plain = not (i1.size > 0 and i1[i1.size - 1] > count_n - 1)
        if not plain:
            pending = True
            p_out, p_a, p_ad, p_d1, p_d2, p_dt = out, a_n, ad_n, d1_n, d2_n, dt
            p_attempted = attempted
            break
        bracket = dt if dt < attempted else math.nan
        if truncate:
            phi_end = np.interp(d1_n, x[:count], phi[:count])
            a_end = np.interp(d1_n, x[:count], big_a[:count])
            x[count_n], phi[count_n], big_a[count_n] = d1_n, phi_end, a_end
            count = count_n + 1
        previous_dd2, dt_previous = dd2, dt
        _record_sample(record, index, t_n, d1_n, d2_n, out[0], out, a_n, ad_n,
                       WAGNER_REAR_CODE)
        index += 1
        t, a, ad, add, d1, d2, dd1, dd2 = t_n, a_n, ad_n, out[17:17 + m], d1_n, d2_n, out[0], \
            out[1]
        wet = out[out.size - m * m:].reshape((m, m))
        rate = dd1                                  # the driver's rate = d1' in this phase
        last = out
        done += 1
        if t >= next_check:               # the driver's check (kutta_run)
            violation, gap_ahead = _run_check(t, a, d1, d2, x, phi, big_a, count, blocks,
                                              constants, far_block, check)
            if violation:
                checked = True
                break
            next_check = t + check[4]
            last_check_t, last_check_gap = t, gap_ahead
    return (done, index, count, last, t, a, ad, d1, d2, rate, previous_dd2, dt_previous,
            bracket, next_check, last_check_t, last_check_gap, checked, pending, p_out, p_a,
            p_ad, p_d1, p_d2, p_dt, p_attempted)
