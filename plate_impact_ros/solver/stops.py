"""How a step ends the impact: the driver's stop decisions, each with its time and message.

``end_stop``: the stops of a step's end state (``kernel._end_of_impact``: ``alpha < 0``, the
leading edge wetted, the wetted region closing). ``pole_time`` and ``turning_point_stop``: a
Wagner turning point, ``d2' -> inf`` (``free_surface_contact``). ``front_stops``,
``front_stop_on_trend`` and ``entry_end``: the forward contact point ceasing to advance.
``detachment_exit``: no separation point on the last wetted length (``plate_exit``).
``driver.Integration`` takes the steps and acts on them; the thresholds it owns (and tests
change), ``driver.D2_RATE_LARGE``, ``D2_RATE_DIVERGED`` and ``EXIT_LENGTH``, are passed in.
The messages are ``records``'.
"""

import math

from plate_impact_ros.solver import kernel, records

FRONT_STOP_TREND = 4.0    # d2' falls to zero within this many last steps' falls


def end_stop(stepper, previous, ev, dt, rules):
    """Return ``(stop_reason, stop_time, message)`` if the step to ``ev`` ends the impact.

    ``kernel._end_of_impact``'s stops (the compiled runs leave a step that ends the impact
    to the driver): ``alpha_negative`` and ``leading_edge_wetted`` interpolated between the two
    states (the caller drops the step past them), ``plate_exit`` extrapolated to a closed
    wetted region. None otherwise.
    """
    t = ev.t
    shrink = (ev.dd1 if ev.dd1 is not None else (ev.d1 - previous.d1) / dt) - ev.dd2
    end = kernel._end_of_impact(t, ev.d1, ev.d2, ev.a[1], shrink, stepper.step_nominal, rules)
    if end == kernel.ALPHA_END:
        stop_time = interpolate(previous.t, previous.a[1], t, ev.a[1])
        return ('alpha_negative', stop_time,
                f'mean angle alpha became negative at t = {stop_time:.5f}')
    if end == kernel.EXIT_END:
        stop_time = t + (ev.d2 - ev.d1) / shrink
        return ('plate_exit', stop_time,
                f'the wetted region closes (d2 - d1 = {ev.d2 - ev.d1:.2e} shrinking at '
                f'{shrink:.3g}): the plate leaves the water at t = {stop_time:.5f}')
    if end == kernel.EDGE_END:
        stop_time = interpolate(previous.t, previous.d2 - previous.t - 1.0, t,
                                ev.d2 - t - 1.0)
        return ('leading_edge_wetted', stop_time,
                f'wetted region reached the leading edge at t = {stop_time:.5f}')
    return None


def interpolate(t0, f0, t1, f1):
    """Return where the line through ``(t0, f0)`` and ``(t1, f1)`` is zero (``t1`` if flat)."""
    if f1 == f0:
        return t1
    return t0 + (t1 - t0) * f0 / (f0 - f1)


def pole_time(t0, rate0, t1, rate1, rate_large):
    """Return the time where ``d2'`` extrapolates to infinity, or ``inf`` if it does not grow.

    At a Wagner turning point ``R2 -> 0`` linearly in time, ``d2' = K(d2)/R2`` grows like
    ``(t* - t)^(-1/2)`` (``d2(t)`` has a vertical tangent; the fitted exponent is in
    ``test_solver_robustness.py``), so ``1/d2'^2`` is extrapolated linearly from the last two
    samples to zero, once ``d2'`` is above ``rate_large`` and growing.
    """
    if not (rate1 > rate_large and rate1 > rate0 > 0.0 and t1 > t0):
        return math.inf
    return interpolate(t0, rate0 ** -2, t1, rate1 ** -2)


def turning_point_stop(t, ev, ev_new, dt, pole, rate_large, rate_diverged):
    """Return the ``free_surface_contact`` stop of a step across a Wagner turning point, or None.

    ``R2 -> 0``: ``d2'`` diverges, the free surface meets the dry plate ahead of ``d2`` over a
    finite length at once. A step from ``d2' > rate_large`` across the pole ends with ``d2'``
    negative or beyond ``rate_diverged``, or with ``d2`` moved backwards (the stage past the
    pole had ``d2' < 0``). The stop is at ``pole`` (``pole_time`` from the state before the
    step) if it lies within the step, else at the step's end or start.
    """
    if not (ev.dd2 > rate_large and (not 0.0 < ev_new.dd2 < rate_diverged
                                     or ev_new.d2 <= ev.d2)):
        return None
    stop_time = pole
    if not t <= stop_time <= t + dt:
        stop_time = t + dt if ev_new.d2 <= ev.d2 else t
    return 'free_surface_contact', stop_time, records.turning_point_message(ev, t, stop_time)


def front_stops(ev, ev_new, regime, regime_new, rate_large):
    """Return whether a step from ``ev`` to ``ev_new`` has its forward contact point stop.

    ``d2'`` falls from a moderate positive value (at most ``rate_large``: not a turning
    point's pole) to zero or below at the step's end, within one regime. Wagner's condition
    at the forward contact point (eq. 18 differentiated, model.md 1.5) describes an
    advancing contact point only: at ``d2' = 0`` the water entry ends (``entry_end``).
    """
    return (regime_new == regime and 0.0 < ev.dd2 <= rate_large
            and math.isfinite(ev_new.dd2) and ev_new.dd2 <= 0.0)


def front_stop_on_trend(ev, dt, previous_dd2, dt_previous):
    """Return whether ``d2'``'s fall to zero within ``dt`` continues the last step's trend.

    The step before fell at ``(previous_dd2 - d2') / dt_previous``; at that rate ``d2'``
    reaches zero within ``FRONT_STOP_TREND dt``. A fall that the trend does not predict (a
    long step's ``d2' < 0`` just after a jump of ``d1``: 3.94 deg, 40.3, 1.92 m/s, M = 3,
    ventilated, at the events' resolution 1 of the step) is not a stop but an unresolved
    step: ``failures.check_evaluation`` names it.
    """
    fall = (previous_dd2 - ev.dd2) / dt_previous
    return math.isfinite(fall) and ev.dd2 <= FRONT_STOP_TREND * fall * dt


def entry_end(t, ev, ev_new, dt):
    """Return the ``entry_end`` stop of the located step from ``ev`` at ``t`` to ``ev_new``.

    The stop time is the zero of ``d2'``, linear between the two states.
    """
    stop_time = interpolate(t, ev.dd2, t + dt, ev_new.dd2)
    return 'entry_end', stop_time, records.front_stop_message(ev, t, stop_time)


def detachment_exit(t, ev, last, failure, exit_length):
    """Return the ``plate_exit`` stop of a search without a separation point, or None.

    ``failure`` (``failures.NoSeparationPoint``) came from a step from ``ev`` at ``t``, the
    last state (no sample after it: ``last``, the last recorded time); on a wetted length
    below ``exit_length`` the water leaves it at once and the plate leaves the water, at
    the failed stage's time. Elsewhere None: the failure stands.
    """
    if ev.d2 - ev.d1 < exit_length and not last > t and failure.t >= t:
        return 'plate_exit', failure.t, records.detachment_message(ev, t, failure)
    return None
