"""One accepted step of ``driver.integrate``, with the regime switch it meets located.

``advance`` halves a step while its regime changes, down to the events' resolution
(``dt_nominal / event_refinement``), and then carries out the switch: the rear Wagner
condition from the step's start (eq. 17), the separation point reaching the trailing edge,
or the Kutta retry of ``try_kutta`` (Kutta + E = 0 ahead of ``d1``, the paper's jump; the
"creep" rule where no root exists, ``docs/rear_fold.md``). The compiled runs
(``kernel.kutta_run``, ``rear_run``) halve their plain steps the same way and hand the
first other step here unapplied.
"""

from plate_impact_ros.solver.failures import check_evaluation, NumericalFailure
from plate_impact_ros.solver.hydro import StateOutOfDomain
from plate_impact_ros.solver.integrator import BRILLOUIN_VILLAT, TRAILING_EDGE, WAGNER_REAR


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
    _kind, ev_k = stepper.brillouin_villat_root(
        t1, ev_rear.a, ev_rear.ad, ev_rear.d2, ev_rear.d1, None)
    if ev_k is not None:
        stepper.pinned = False
        return ev_k, BRILLOUIN_VILLAT, dt
    stepper.wake = saved
    if stepper.rear_rule == 'pin' and not stepper.pinned:
        stepper.pinned = True     # from here d1 is held fixed (evaluated at the step end)
        ev_rear = stepper.rear_eval(ev_rear.t, ev_rear.a, ev_rear.ad, ev_rear.d2, ev_rear.d1)
    return ev_rear, WAGNER_REAR, dt
