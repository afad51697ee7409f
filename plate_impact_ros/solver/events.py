"""One accepted step of ``driver.integrate``: its size, the regime switch it meets, its commit.

``step_size`` bounds a step (``kernel._step_bounds``, the compiled runs' bounds too, and a
closing wetted region). ``advance`` halves a step while its regime changes, down to the
events' resolution (``dt_nominal / event_refinement``), and then carries out the switch: the
rear Wagner condition from the step's start (eq. 17), the separation point reaching the
trailing edge, or the Kutta retry of ``try_kutta`` (Kutta + E = 0 ahead of ``d1``, the
paper's jump; the "creep" rule where no root exists, ``docs/rear_fold.md``). The compiled
runs (``kernel.kutta_run``, ``rear_run``) halve their plain steps the same way and hand the
first other step here unapplied. ``commit`` applies an accepted step to the stepper; the
stops a step ends the impact with are ``stops.py``'s.
"""

from plate_impact_ros.solver import kernel, records
from plate_impact_ros.solver.checks import REAR_RATE_FOLD
from plate_impact_ros.solver.failures import check_evaluation, NumericalFailure
from plate_impact_ros.solver.hydro import StateOutOfDomain
from plate_impact_ros.solver.integrator import (BRILLOUIN_VILLAT, CLOSING_FRACTION, NODE_TOL,
                                                TRAILING_EDGE, WAGNER_REAR)


def advance(stepper, t, ev, regime, dt, step, rate, first=None):
    """Take one accepted step from ``t``; halve ``dt`` while a regime switch is unlocated.

    ``first``: the result of the attempt at ``dt``, already computed by ``kernel.kutta_run``
    (after its halvings) or ``kernel.rear_run``.
    Returns ``(ev_new, regime_new, dt_used)``.
    """
    dt_event = step / stepper.event_refinement
    while True:
        if regime == WAGNER_REAR:
            if first is None:
                try:
                    ev_new = stepper.rear_step(t, ev, dt)
                except StateOutOfDomain:
                    if not dt > dt_event:
                        raise
                    # a stage left 0 < d1 < d2: d1' grows to a fold of eq. (17) within the
                    # step (docs/rear_fold.md); a shorter one, to the event resolution
                    dt *= 0.5
                    continue
            else:
                ev_new = stepper.rear_result(t, dt, *first[:-2])
            first = None
            regime_new = WAGNER_REAR
            t1 = t + dt
            if ev_new.d1 <= t1:
                regime_new = 'to_edge'
            elif ev_new.rate_free > 0.0:
                # d1' turns positive: an event; already creeping or pinned (d1' > 0 with no
                # root ahead, model.md open question): retry the Kutta phase at every step
                regime_new = 'try_kutta' if ev.rate_free <= 0.0 else 'creep'
            elif ev_new.s1 < 0.0:
                # S1 turns negative with K > 0 (d1' stays negative): suction at the rear point
                # (c1 = K^2 / (pi delta S1) < 0, eq. 12); K and S1 pass through zero together
                # at a switch back to the Kutta phase (docs/rear_fold.md): an event, the retry
                regime_new = 'try_kutta' if not ev.s1 < 0.0 else 'creep'
        elif first is not None:
            regime_new, ev_new = stepper.kutta_result(t, dt, *first[:-2])
            first = None
        else:
            # an attempt longer than the event resolution is repeated shorter whatever its
            # regime if it leaves this one: kept to it, it stops at the first stage that does
            regime_new, ev_new = stepper.kutta_step(t, ev, dt, rate,
                                                    regime if dt > dt_event else None)
        if regime_new == 'creep':
            return try_kutta(stepper, t + dt, ev_new, dt)
        if regime_new == regime:
            return ev_new, regime_new, dt
        if dt > dt_event:
            dt *= 0.5
            continue
        # located to dt_event: carry out the switch
        t1 = t + dt
        if regime_new == 'mixed':
            regime_new, ev_new = stepper.kutta_step(t, ev, dt, rate)
            if regime_new == 'mixed':
                regime_new = BRILLOUIN_VILLAT if ev_new.d1 > t1 + 1e-14 else TRAILING_EDGE
            if regime_new != WAGNER_REAR:
                return ev_new, regime_new, dt
        if regime_new == WAGNER_REAR and regime != WAGNER_REAR:
            # the separation point stops: rear Wagner condition from t (wake ends at d1)
            ev_rear = stepper.rear_eval(t, ev.a, ev.ad, ev.d2, ev.d1)
            check_evaluation(ev_rear)
            ev, regime = ev_rear, WAGNER_REAR
            ev_new = stepper.rear_step(t, ev, dt)
            return ev_new, WAGNER_REAR, dt
        if regime_new == 'to_edge':
            stepper.wake.truncate(t1)
            kind, ev_k = stepper.resolve_kutta(t1, ev_new.a, ev_new.ad, ev_new.d2, t1)
            if ev_k is None:
                raise NumericalFailure(f'no consistent separation point at t = {t1:.6g}')
            return ev_k, kind, dt
        if regime_new == 'try_kutta':
            return try_kutta(stepper, t1, ev_new, dt)
        return ev_new, regime_new, dt


def try_kutta(stepper, t1, ev_rear, dt):
    """At ``d1' > 0`` in the rear phase: Kutta + E = 0 ahead of ``d1`` (the paper's jump).

    Returns the Brillouin-Villat evaluation if a root exists ahead of ``d1``, otherwise the
    rear evaluation (the "creep" rule: the rear Wagner condition continues with ``d1' > 0``).
    """
    saved = stepper.wake.copy()
    stepper.wake.truncate(ev_rear.d1)
    low = ev_rear.d1
    if stepper.pinned:
        # the search's first trial (u_small^2, ~3e-14 ahead) would be the held node itself
        # (within NODE_TOL), and a Kutta evaluation solves and writes the last node's
        # values: eqs. (17) and (19) with the hold's residual of (17) on a segment as short
        # as the hold's first step (4e-11), values of -56 against 0.35 beside it, and d2' < 0
        # a step later. Searched from just ahead of it, the held node keeps the wake's
        # values and each trial has a node of its own (creep: docs/validation.md)
        low += 2.0 * NODE_TOL
    _kind, ev_k = stepper.brillouin_villat_root(
        t1, ev_rear.a, ev_rear.ad, ev_rear.d2, low, None)
    if ev_k is not None:
        stepper.pinned = False
        return ev_k, BRILLOUIN_VILLAT, dt
    stepper.wake = saved
    if stepper.rear_rule == 'pin' and not stepper.pinned:
        stepper.pinned = True     # from here d1 is held fixed (evaluated at the step end)
        ev_rear = stepper.rear_eval(ev_rear.t, ev_rear.a, ev_rear.ad, ev_rear.d2, ev_rear.d1)
    return ev_rear, WAGNER_REAR, dt


def step_size(stepper, t, ev, regime, rate, rules):
    """Return the size of the next step from ``ev`` by the stepper's bounds.

    ``kernel._step_bounds`` (the regime's largest step, the start's growth, the forward
    contact point moving at most a fraction of the wetted length, the approaches to the
    leading edge and to alpha = 0; the compiled runs' bounds too), and a small wetted region
    that closes shrinking by at most ``CLOSING_FRACTION`` (a step the runs leave to the driver).
    """
    dt = kernel._step_bounds(t, ev.d1, ev.d2, ev.dd2, ev.a[1], ev.ad[1], stepper.step_cap(regime),
                             stepper.start_growth, stepper.step_nominal, rules)
    closing = (rate if rate is not None else 1.0) - ev.dd2
    if ev.d2 - ev.d1 < rules[1] and closing > 0.0:             # EXIT_LENGTH, as the runs'
        dt = min(dt, CLOSING_FRACTION * (ev.d2 - ev.d1) / closing)
    return dt


def commit(stepper, t, ev, regime, ev_new, regime_new, dt, violations):
    """Commit an accepted step from ``ev`` to ``ev_new``; return ``(ev_new, rate)``.

    Records a regime switch (leaving a Kutta phase for the rear condition at the step's
    start), releases a pin whose rear condition moves ``d1`` backwards again at a rate below
    ``checks.REAR_RATE_FOLD``, records a pinned step, commits the wake (the Kutta node, or the
    truncation at the rear point) and the Brillouin-Villat history; ``rate`` is ``d1'`` for
    the next step's bounds.
    """
    if regime_new != regime:
        t_switch = t if regime_new == WAGNER_REAR else ev_new.t
        stepper.switches.append({'t': t_switch, 'from': regime, 'to': regime_new,
                                 'resolution': dt})
    if (stepper.pinned and regime_new == WAGNER_REAR
            and -REAR_RATE_FOLD <= ev_new.rate_free <= 0.0):
        # released onto a receding Wagner point, not onto a fold of eq. (17): where S1 has
        # just turned positive with K < 0, d1' = K/S1 is a pole (docs/rear_fold.md), and the
        # point stays held until the rate is below the folds' REAR_RATE_FOLD
        stepper.pinned = False
        ev_new = stepper.rear_eval(ev_new.t, ev_new.a, ev_new.ad, ev_new.d2, ev_new.d1)
    if stepper.pinned and regime_new == WAGNER_REAR:
        records.record_pinned(violations, ev_new)
    if regime_new in (TRAILING_EDGE, BRILLOUIN_VILLAT):
        stepper.commit_kutta(ev_new)
        rate = (ev_new.d1 - ev.d1) / dt
    else:
        if ev_new.d1 < stepper.wake.x[stepper.wake.count - 1]:
            stepper.wake.truncate(ev_new.d1)
        rate = ev_new.dd1
    stepper.remember(regime_new, ev_new, regime_new == regime)
    return ev_new, rate
