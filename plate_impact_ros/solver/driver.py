"""``solve(problem, settings)``: run one impact from the self-similar start to a stop reason.

The loop around ``integrator.Stepper``: step-size selection, regime switches as located
events, stop reasons with interpolated stop times, pressure snapshots; the output samples
are kept and handed out by ``samples``.
It never raises for a numerical failure: ``stop_reason = 'numerical_failure'`` and
``message`` say what happened. Input errors raise ``SolverInputError`` before anything is
computed.
"""

import math
import time
from typing import NamedTuple

import numpy as np

from plate_impact_ros.solver import checks, free_surface, kernel, records
from plate_impact_ros.solver.events import advance
from plate_impact_ros.solver.failures import check_evaluation, NumericalFailure
from plate_impact_ros.solver.integrator import (
    END_LANDING, BRILLOUIN_VILLAT, CLOSING_FRACTION, CORRECTOR_POINTS, D2_STEP_FRACTION,
    EVENT_REFINEMENT, Stepper, TRAILING_EDGE, WAGNER_REAR)
from plate_impact_ros.solver.samples import (SampleRecorder, SampleStream, STREAM_STEPS,
                                             StreamError)
from plate_impact_ros.solver.solution import Solution
from plate_impact_ros.solver.wake import FAR_BLOCK

CHECK_INTERVAL = free_surface.CHECK_INTERVAL   # time between checks of eq. (11), dry plate
EDGE_CHECK = free_surface.CHECK_EDGE_LENGTH    # and at this dry length, before the edge
EXIT_LENGTH = 1e-3        # a wetted length below this that still shrinks: the plate exits
D2_RATE_LARGE = 20.0      # d2' above this and then non-finite/negative: Wagner turning point
D2_RATE_DIVERGED = 1e4
D2_POLE_FRACTION = 0.5    # near a turning point a step covers at most this part of the time
D2_POLE_RATIO = 2.0       # left to the pole of d2' (applied once the pole is this many steps away)
MIN_STEP = 1e-10
LANDING_TOL = 1e-12
KEEP_STEPS = 128          # the longest compiled run: a second pass's kept state is not far back
# the rules of this loop that kernel.kutta_run and kernel.rear_run apply to their plain steps
# (the first, the d2 fraction, and the fifth, the event refinement, are the stepper's; its
# leading-edge and alpha fractions and END_LANDING follow)
RUN_RULES = (D2_STEP_FRACTION, EXIT_LENGTH, D2_RATE_LARGE, MIN_STEP, EVENT_REFINEMENT,
             LANDING_TOL, FAR_BLOCK, CORRECTOR_POINTS)


class LoopState(NamedTuple):
    """``integrate``'s loop at the top of an iteration, to go back to (a step or a pass again).

    ``stepper``: ``Stepper.checkpoint()``; ``snapshots``, ``surfaces``, ``violations``: the
    lists' lengths; ``last_violation``: a copy of the last (an open episode grows in place).
    """

    stepper: tuple
    t: float
    ev: object
    previous: object
    regime: str
    rate: object
    previous_dd2: float
    dt_previous: float
    bracket: object
    steps: int
    targets: list
    snapshots: int
    surfaces: int
    next_check: float
    last_check: object
    edge_check: float
    violations: int
    last_violation: list


def _interpolate(t0, f0, t1, f1):
    if f1 == f0:
        return t1
    return t0 + (t1 - t0) * f0 / (f0 - f1)


def _pole_time(t0, rate0, t1, rate1):
    """Return the time where ``d2'`` extrapolates to infinity, or ``inf`` if it does not grow.

    At a Wagner turning point ``R2 -> 0`` linearly in time, ``d2' = K(d2)/R2`` grows like
    ``(t* - t)^(-1/2)`` (``d2(t)`` has a vertical tangent; the fitted exponent is in
    ``test_solver_robustness.py``), so ``1/d2'^2`` is extrapolated linearly from the last two
    samples to zero.
    """
    if not (rate1 > D2_RATE_LARGE and rate1 > rate0 > 0.0 and t1 > t0):
        return math.inf
    return _interpolate(t0, rate0 ** -2, t1, rate1 ** -2)


def solve(problem, settings, pressure_times=(), free_surface_times=(), on_samples=None):
    """Solve one impact (eqs. 30-31 with 17-19, 21, 23); return a ``Solution``.

    The solution ends at its stop. A free-surface contact ahead of d2, which the checks every
    ``CHECK_INTERVAL`` and the one before the leading edge (at the dry length ``EDGE_CHECK``)
    find after it, is located by a second pass of the run from a state it kept at or before
    the last check passed, checked at every step from that check
    (``integrate``'s ``locate``); the solution's ``evaluations`` and ``wall_time`` count both
    passes.

    Parameters
    ----------
    problem : ImpactProblem
        Physical input (SI).
    settings : SolverSettings
        Numerical settings.
    pressure_times : sequence of float
        Nondimensional times at which the pressure distribution is stored (the stepper
        lands on them exactly).
    free_surface_times : sequence of float
        Nondimensional times at which the free-surface elevation is output on a grid.
    on_samples : callable, optional
        Called with each ``SampleBlock`` of accepted samples while the solve runs: every
        sample once, in time order, as soon as it is final (a free-surface check after it
        passed), in blocks of at most
        ``STREAM_STEPS`` samples, the last one before ``solve`` returns. The solution is the
        same with or without it (the compiled runs return to the loop at other steps, so a
        second pass may start from another kept state: other evaluation counts). An
        exception it raises ends the solve as a ``numerical_failure`` naming it.

    Returns
    -------
    Solution
    """
    step = checks.check_inputs(problem, settings)
    for value in tuple(pressure_times) + tuple(free_surface_times):
        if not (math.isfinite(value) and 0.0 < value <= settings.t_end):
            raise checks.SolverInputError(
                f'output time {value} (pressure or free surface): valid range is '
                f'(0, solver.t_end = {settings.t_end}]')
    warnings = (checks.theory_warnings(problem) + checks.support_warnings(problem, settings)
                + checks.motion_warnings(problem, settings))
    return integrate(Stepper(problem, settings, step), pressure_times, warnings,
                     free_surface_times, on_samples, locate=True)


def integrate(stepper, pressure_times=(), warnings=(), free_surface_times=(),
              on_samples=None, dense_after=math.inf, locate=False):
    """Run a prepared ``Stepper`` from the self-similar start; return the ``Solution``.

    ``solve`` is the public entry; tests use this directly with a modified stepper (for
    instance a prescribed, very heavy plate). The free surface is checked every
    ``CHECK_INTERVAL``, once more at the first step whose dry length ahead is at most
    ``EDGE_CHECK`` (outside that schedule), and from ``dense_after`` at every step (no
    compiled runs then).
    A contact ahead of d2 found at a check, or at the last state of a stop no check found,
    lies between that check and the last one passed: with ``locate`` (``solve``) the run goes
    back to a state it kept at or before that check and runs on from there checked at every
    step, the same steps (a second pass; ``dense_after`` is then that check). Without, the
    solution's ``contact_after`` is that check's time (else None) and it ends at the stop.
    """
    problem, settings, step = stepper.problem, stepper.settings, stepper.step_nominal
    clock = time.perf_counter()
    recorder = SampleRecorder(settings.modes)
    stream = SampleStream(on_samples, stepper.model, problem.groups(), recorder)
    snapshots = []
    pressure_set = set(float(v) for v in pressure_times if v > settings.t_start)
    surface_set = set(float(v) for v in free_surface_times if v > settings.t_start)
    targets = sorted(pressure_set | surface_set)
    targets.append(settings.t_end)
    surfaces, violations = [], []
    next_check = min(CHECK_INTERVAL, dense_after)
    last_check = None         # (t, smallest gap ahead of d2) at the previous check
    edge_check = EDGE_CHECK   # the dry length of the check before the edge (-inf: made)
    stop_reason, message, stop_time = None, '', math.nan
    checked_contact = False   # the stop is a contact ahead found at a check
    checkpoint = None         # the state before the last step checked at its end (dense)
    landing = None            # (time, message, findings) of a contact inside that step
    resume = None             # the first pass's state at a loop start before its last check
    newer = None              # ... and at its first loop start after that check
    rewind = None             # a kept state the loop goes back to (a step or a pass again)
    try:
        t, ev, _similar = stepper.start_state()
        check_evaluation(ev)
    except NumericalFailure as failure:
        return Solution(problem, settings, stepper.model, recorder.arrays(),
                        'numerical_failure', str(failure), settings.t_start, warnings, [])
    regime = TRAILING_EDGE
    recorder.add(ev, regime)
    previous = ev             # the state before the last accepted step's
    rate = None
    steps = 0
    previous_dd2, dt_previous = ev.dd2, settings.t_start
    bracket = None            # step bound while a located switch lies just ahead
    run = stepper.plain_run
    # this loop's rules as the compiled runs take them, with the stepper's own fractions
    rules = ((stepper.d2_step_fraction,) + RUN_RULES[1:4] + (stepper.event_refinement,)
             + RUN_RULES[5:] + (stepper.leading_edge_fraction, stepper.alpha_fraction,
                                END_LANDING))

    def contact(ev, t):
        """Check eq. (11) behind d1 and the dry plate ahead of d2 at ``t``.

        Returns ``(stop_time, message)`` of a ``free_surface_contact`` stop, or None. The
        kernel's runs make the same check (``kernel._run_check``) and hand a step whose check
        finds a violation to this one.
        """
        nonlocal next_check, last_check
        next_check = t + (0.0 if t >= dense_after else CHECK_INTERVAL)
        found, smallest = free_surface.contact_check(stepper, ev)
        violations.extend(found)
        ahead = [item for item in found if item['where'] == 'ahead']
        if ahead:             # eq. (11) violations behind d1 are reported, not stopped on
            first = ahead[0]
            # contact time: the smallest gap ahead interpolated to zero since the previous
            # check (at it if its gap was already at or below zero, within the tolerance)
            stop_time = t
            if last_check is not None:
                stop_time = (_interpolate(last_check[0], last_check[1], t, first['gap'])
                             if last_check[1] > 0.0 else last_check[0])
            return stop_time, (f'free surface touches the dry plate ahead of the wetted part '
                               f'at t = {stop_time:.5f} (checked at t = {t:.5f}: x = '
                               f'{first["x"]:.4f}, gap {first["gap"]:.2e})')
        last_check = (t, smallest.get('ahead', math.inf))
        return None

    def final_until():
        """Return the time up to which the samples are final: the last check passed.

        A contact found at a check is located between it and the check before, and the
        samples after the contact are dropped; those before the last check passed stay.
        """
        return -math.inf if last_check is None else last_check[0]

    while True:                # passes: the first; again from a kept state, checked densely
        try:
            while True:
                if rewind is not None:
                    (_state, t, ev, previous, regime, rate, previous_dd2, dt_previous, bracket,
                     steps, targets, _snapshots, _surfaces, next_check, last_check, edge_check,
                     _violations, _last) = rewind
                    next_check = min(next_check, dense_after)   # a check passed there: dense
                    stepper.restore(rewind.stepper)
                    recorder.truncate(t)
                    del snapshots[rewind.snapshots:], surfaces[rewind.surfaces:]
                    # the episodes as they stood (an open one may have been extended)
                    violations[rewind.violations - len(rewind.last_violation):] = (
                        rewind.last_violation)
                    rewind = None
                    if landing is not None:
                        targets = sorted(targets + [landing[0]])
                first_pass = dense_after == math.inf
                if first_pass and newer is not None and newer.t <= (
                        settings.t_start if last_check is None else last_check[0]):
                    resume, newer = newer, None
                if (t >= dense_after and landing is None) or (first_pass and newer is None):
                    state = LoopState(stepper.checkpoint(), t, ev, previous, regime, rate,
                                      previous_dd2, dt_previous, bracket, steps, list(targets),
                                      len(snapshots), len(surfaces), next_check, last_check,
                                      edge_check, len(violations),
                                      [dict(item) for item in violations[-1:]])
                    if first_pass:
                        newer = state
                    else:
                        checkpoint = state
                target = next(v for v in targets if v > t + LANDING_TOL)
                first = None
                if (run and not stepper.pinned and not (violations and violations[-1].get('open'))
                        and t < dense_after - LANDING_TOL):
                    # the plain steps compiled (kernel.kutta_run, kernel.rear_run); the first
                    # step that is not plain comes back unapplied and is carried out below
                    # blocks of STREAM_STEPS at most; without on_samples runs of KEEP_STEPS
                    recorder.run_room = stream.room() if on_samples is not None else KEEP_STEPS
                    limits = np.array([step, stepper.start_growth, target, next_check,
                                       min(settings.t_end, dense_after),
                                       settings.max_steps - steps,
                                       targets[0] if targets[:-1] else math.nan,
                                       math.nan if bracket is None else bracket,
                                       stepper.step_cap(regime), edge_check])
                    if regime == WAGNER_REAR:
                        done, ev, rate, dd2_run, dt_run, bracket, ran, first = stepper.rear_run(
                            t, ev, rate, limits, recorder, rules)
                    else:
                        done, ev, rate, dd2_run, dt_run, bracket, ran, first = stepper.kutta_run(
                            t, ev, regime, rate, limits, recorder, rules)
                    if done:
                        steps += done
                        t = ev.t
                        previous_dd2, dt_previous = dd2_run, dt_run
                        next_check = ran[0]           # the run's checks without a violation
                        if not math.isnan(ran[1]):
                            last_check = (ran[1], ran[2])
                        stream.push(until=final_until())     # the run's samples up to its check
                        if ran[3]:    # its last step's check found one: made again here
                            stop = contact(ev, t)
                            if stop is not None:
                                stop_reason = 'free_surface_contact'
                                stop_time, message = stop
                                checked_contact = True
                                break
                            continue
                        if first is None:
                            continue      # stopped before a step: run again or step below
                dt = _step_size(stepper, t, ev, regime, rate, rules)
                pole = _pole_time(t - dt_previous, previous_dd2, t, ev.dd2)
                if pole - t < step / stepper.event_refinement:
                    # the pole of d2' is located to the resolution of a regime switch
                    stop_reason, stop_time = 'free_surface_contact', pole
                    message = records.turning_point_message(ev, t, pole)
                    break
                if pole - t < D2_POLE_RATIO * dt:
                    # resolve the approach to the turning point instead of stepping over it
                    dt = min(dt, D2_POLE_FRACTION * (pole - t))
                if dt < MIN_STEP:
                    raise NumericalFailure(f'time step {dt:.2e} below {MIN_STEP:g} at t = {t:.6g}')
                remaining = target - t
                pieces = math.ceil(remaining / dt - 1e-9)
                if pieces <= 2:
                    dt = remaining / max(pieces, 1)
                if bracket is not None:
                    # a regime switch was found within the last accepted (halved) step's length
                    # ahead: bisect on that bracket instead of overshooting from the nominal step
                    dt = min(dt, bracket)
                attempted = dt
                if first is not None:
                    # the run attempted this step size and halved it to first[-2] while the regime
                    # changed (a mismatch is not expected: then the step is taken from scratch)
                    dt, first = (first[-2], first) if first[-1] == dt else (dt, None)
                ev_new, regime_new, dt = advance(stepper, t, ev, regime, dt, step, rate, first)
                bracket = dt if (dt < attempted and regime_new == regime) else None
                if ev.dd2 > D2_RATE_LARGE and (not 0.0 < ev_new.dd2 < D2_RATE_DIVERGED
                                               or ev_new.d2 <= ev.d2):
                    # Wagner turning point (R2 -> 0): d2' diverges, the free surface meets the
                    # dry plate ahead of d2 over a finite length at once. A step across the pole
                    # ends with d2' negative, huge, or d2 moved backwards (the stage past the pole
                    # had d2' < 0).
                    stop_reason = 'free_surface_contact'
                    stop_time = _pole_time(t - dt_previous, previous_dd2, t, ev.dd2)
                    if not t <= stop_time <= t + dt:
                        stop_time = t + dt if ev_new.d2 <= ev.d2 else t
                    message = records.turning_point_message(ev, t, stop_time)
                    break
                check_evaluation(ev_new)
                previous_dd2, dt_previous = ev.dd2, dt
                t_new = ev_new.t
                steps += 1
                ev_new, rate = _commit(stepper, t, ev, regime, ev_new, regime_new, dt, violations)
                recorder.add(ev_new, regime_new)
                previous, ev, t, regime = ev, ev_new, t_new, regime_new
                stop = _end_stop(stepper, previous, ev, dt, rules)
                if stop is not None:
                    stop_reason, stop_time, message = stop
                    if stop_reason != 'plate_exit':
                        recorder.pop()      # the step past alpha = 0 or the edge is dropped
                    break
                if targets[:-1] and abs(t - targets[0]) <= LANDING_TOL * 10:
                    if targets[0] in pressure_set:
                        snapshots.append(records.snapshot(stepper.model, ev))
                    if targets[0] in surface_set:
                        surfaces.append(free_surface.profile(stepper, ev))
                    targets.pop(0)
                records.record_rear_episodes(violations, ev, regime == WAGNER_REAR,
                                             stepper.pinned)
                if landing is not None and abs(t - landing[0]) <= LANDING_TOL * 10:
                    # the contact found inside a step, landed on by that step taken again: the
                    # samples end with the state at the stop; the check's findings are kept
                    stop_reason, stop_time, message = 'free_surface_contact', t, landing[1]
                    violations.extend(landing[2])
                    checked_contact = True
                    break
                edge = t + 1.0 - ev.d2 <= edge_check
                if t >= next_check or edge:
                    found = len(violations)
                    scheduled = next_check
                    stop = contact(ev, t)
                    if edge:
                        # the check before the edge (free_surface.CHECK_EDGE_LENGTH), once,
                        # outside the others' schedule
                        edge_check = -math.inf
                        if t < scheduled:
                            next_check = scheduled
                    if stop is not None:
                        if (checkpoint is not None and landing is None
                                and checkpoint.t + LANDING_TOL < stop[0] < t - LANDING_TOL):
                            # checked at every step: the contact lies inside the step just
                            # taken. Take it again from its start, landing on the contact (the
                            # loads rise into it; the step's last sample lies up to a step before)
                            landing = stop + (violations[found:],)
                            rewind = checkpoint
                            continue
                        stop_reason = 'free_surface_contact'
                        stop_time, message = stop
                        checked_contact = True
                        break
                if t >= settings.t_end - LANDING_TOL:
                    stop_reason, stop_time = 't_end', t
                    message = f'end time t_end = {settings.t_end} reached'
                    break
                if steps >= settings.max_steps:
                    raise NumericalFailure(
                        f'step limit {settings.max_steps} reached at t = {t:.6g}')
                stream.push(STREAM_STEPS, final_until())   # up to the last check: final
        except StreamError as failure:
            stop_reason, stop_time, message = 'numerical_failure', t, str(failure)
        except Exception as failure:  # noqa: B902 - contract: solve never raises once started
            stop_reason, stop_time = 'numerical_failure', t
            message = _failure_message(failure, t, ev, regime)
        contact_after = None
        # the last state kept (alpha < 0 drops the step past it) of a stop that no check
        # found, a Wagner turning point's pole included (located on 1/d2'^2, it can lie well
        # after a contact ahead of d2, e.g. at the leading edge, that a check would have
        # found). Not the leading edge's stop: the state before its step is as close to the
        # edge as the approach lands it, where the gap ahead closes with the dry length; the
        # check at EDGE_CHECK's dry length covers the approach instead (docs/validation.md)
        kept = previous if stop_reason == 'alpha_negative' else ev
        unchecked = stop_reason in ('alpha_negative', 'plate_exit', 't_end') or (
            stop_reason == 'free_surface_contact' and not checked_contact)   # a pole
        if dense_after == math.inf and (checked_contact or (
                unchecked and records.contact_ahead(stepper, kept))):
            # between the last check passed and this one (or the stop); the samples after
            # that check are not handed out
            contact_after = settings.t_start if last_check is None else last_check[0]
            if newer is not None and newer.t <= contact_after:
                resume = newer
            if locate and resume is not None:
                # the second pass: from the state kept at or before that check, the same
                # steps, checked at every step from the check on, which locate the contact
                dense_after, rewind, resume, newer = contact_after, resume, None, None
                stop_reason, message, stop_time, contact_after = None, '', math.nan, None
                checked_contact = False
                continue
        break
    for item in violations:
        item.pop('open', None)
    last = recorder.scalars[recorder.count - 1, 0]
    if stop_reason == 'numerical_failure' and last > t:
        # a compiled run that failed after accepting steps: they are kept, the stop is the last
        stop_time = last
        message += f' (the run from there accepted steps to t = {last:.6g})'
    if (dense_after < math.inf and stop_reason == 'plate_exit' and last_check is not None
            and last_check[0] < t):
        # checked at every step, but the plate's exit comes before the check of its own step
        stop = contact(ev, t)
        if stop is not None:
            stop_reason = 'free_surface_contact'
            stop_time, message = stop
    if stop_reason == 'free_surface_contact':
        # the solution ends at its stop: a free-surface contact found at a check lies between
        # two checks, and the samples, switches and outputs after it are not the model's
        recorder.truncate(stop_time)
        stepper.switches[:] = [item for item in stepper.switches if item['t'] <= stop_time]
        snapshots = [item for item in snapshots if item['t'] <= stop_time]
        surfaces = [item for item in surfaces if item['t'] <= stop_time]
    try:
        if contact_after is None:
            stream.push()
    except StreamError as failure:
        if stop_reason != 'numerical_failure':
            stop_reason, stop_time, message = 'numerical_failure', t, str(failure)
    extras = {'wall_time': time.perf_counter() - clock, 'steps': steps,
              'evaluations': stepper.model.evaluations, 'wake_nodes': stepper.wake.count,
              'step_nominal': step, 'switches': stepper.switches,
              'free_surface': surfaces, 'violations': violations,
              'contact_after': contact_after}
    samples = recorder.arrays()
    extras.update(records.ventilation_outputs(samples, stepper.switches))
    solution = Solution(problem, settings, stepper.model, samples, stop_reason, message,
                        stop_time, warnings, snapshots, extras)
    solution.warnings.extend(checks.result_warnings(solution))
    return solution


def _failure_message(failure, t, ev, regime):
    """Return the message of a ``numerical_failure`` in the step from ``ev`` at ``t``.

    A ``NumericalFailure`` says what failed; an arithmetic or linear-algebra error is named
    by its type; anything else is an internal error. Each names the state stepped from.
    """
    state = records.state_text(t, ev, regime)
    if isinstance(failure, NumericalFailure):
        return f'{failure} (step from {state})'
    if isinstance(failure, (FloatingPointError, np.linalg.LinAlgError, ZeroDivisionError,
                            ValueError)):
        return f'{type(failure).__name__} in the step from {state}: {failure}'
    return f'internal error ({type(failure).__name__}) in the step from {state}: {failure}'


def _step_size(stepper, t, ev, regime, rate, rules):
    """Return the size of the next step from ``ev`` by the stepper's bounds.

    ``kernel._step_bounds`` (the regime's largest step, the start's growth, the forward
    contact point moving at most a fraction of the wetted length, the approaches to the
    leading edge and to alpha = 0; the compiled runs' bounds too), and a small wetted region
    that closes shrinking by at most ``CLOSING_FRACTION`` (a step the runs leave to this loop).
    """
    dt = kernel._step_bounds(t, ev.d1, ev.d2, ev.dd2, ev.a[1], ev.ad[1], stepper.step_cap(regime),
                             stepper.start_growth, stepper.step_nominal, rules)
    closing = (rate if rate is not None else 1.0) - ev.dd2
    if ev.d2 - ev.d1 < rules[1] and closing > 0.0:             # EXIT_LENGTH, as the runs'
        dt = min(dt, CLOSING_FRACTION * (ev.d2 - ev.d1) / closing)
    return dt


def _commit(stepper, t, ev, regime, ev_new, regime_new, dt, violations):
    """Commit an accepted step from ``ev`` to ``ev_new``; return ``(ev_new, rate)``.

    Records a regime switch (leaving a Kutta phase for the rear condition at the step's
    start), releases a pin whose rear condition moves ``d1`` backwards again, records a
    pinned step, commits the wake (the Kutta node, or the truncation at the rear point) and
    the Brillouin-Villat history; ``rate`` is ``d1'`` for the next step's bounds.
    """
    if regime_new != regime:
        t_switch = t if regime_new == WAGNER_REAR else ev_new.t
        stepper.switches.append({'t': t_switch, 'from': regime, 'to': regime_new,
                                 'resolution': dt})
    if stepper.pinned and regime_new == WAGNER_REAR and ev_new.rate_free <= 0.0:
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


def _end_stop(stepper, previous, ev, dt, rules):
    """Return ``(stop_reason, stop_time, message)`` if the step to ``ev`` ends the impact.

    ``kernel._end_of_impact``'s stops (the compiled runs leave a step that ends the impact
    to this loop): ``alpha_negative`` and ``leading_edge_wetted`` interpolated between the two
    states (the caller drops the step past them), ``plate_exit`` extrapolated to a closed
    wetted region. None otherwise.
    """
    t = ev.t
    shrink = (ev.dd1 if ev.dd1 is not None else (ev.d1 - previous.d1) / dt) - ev.dd2
    end = kernel._end_of_impact(t, ev.d1, ev.d2, ev.a[1], shrink, stepper.step_nominal, rules)
    if end == kernel.ALPHA_END:
        stop_time = _interpolate(previous.t, previous.a[1], t, ev.a[1])
        return ('alpha_negative', stop_time,
                f'mean angle alpha became negative at t = {stop_time:.5f}')
    if end == kernel.EXIT_END:
        stop_time = t + (ev.d2 - ev.d1) / shrink
        return ('plate_exit', stop_time,
                f'the wetted region closes (d2 - d1 = {ev.d2 - ev.d1:.2e} shrinking at '
                f'{shrink:.3g}): the plate leaves the water at t = {stop_time:.5f}')
    if end == kernel.EDGE_END:
        stop_time = _interpolate(previous.t, previous.d2 - previous.t - 1.0, t,
                                 ev.d2 - t - 1.0)
        return ('leading_edge_wetted', stop_time,
                f'wetted region reached the leading edge at t = {stop_time:.5f}')
    return None
