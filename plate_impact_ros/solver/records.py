"""What a solve records beside its samples, and how it words its stops (``driver.integrate``).

The pressure snapshots at the output times, the episodes of conditions the model does not
exclude (a negative rear singular pressure, eq. 12; a pinned rear phase), the ventilation
outputs (the paper's ``t0``, the largest wetted length), the check of a last state for a
contact ahead of ``d2`` and the texts of the stop and failure messages.
"""

import math

import numpy as np

from plate_impact_ros.solver import free_surface
from plate_impact_ros.solver.failures import NumericalFailure
from plate_impact_ros.solver.integrator import TRAILING_EDGE

SNAPSHOT_POINTS = 101


def snapshot(model, ev):
    """Return the pressure on ``SNAPSHOT_POINTS`` Chebyshev points of the wetted part at ``ev``."""
    y = np.cos(np.pi * (np.arange(SNAPSHOT_POINTS)[::-1] + 0.5) / SNAPSHOT_POINTS)
    x = 0.5 * (ev.d1 + ev.d2) + 0.5 * (ev.d2 - ev.d1) * y
    return {'t': ev.t, 'x': x, 's': x - ev.t, 'p': model.pressure(ev, x), 'd1': ev.d1,
            'd2': ev.d2}


def record_suction(violations, ev):
    """Record a negative rear singular pressure (eq. 12 violated) as one episode.

    Consecutive steps extend the episode (``t_end``) and keep its worst ``value`` (the
    coefficient ``d1' K(d1) / (pi delta)``) and ``relative`` (to the forward coefficient).
    """
    relative = ev.c1 / ev.c2 if ev.c2 else math.nan
    last = violations[-1] if violations else None
    if last and last['where'] == 'separation_pressure' and last.get('open'):
        last['t_end'] = ev.t
        if ev.c1 < last['value']:
            last.update(value=float(ev.c1), relative=float(relative), x=float(ev.d1))
        return
    violations.append({'t': ev.t, 't_end': ev.t, 'x': float(ev.d1), 'value': float(ev.c1),
                       'relative': float(relative), 'where': 'separation_pressure',
                       'open': True})


def record_pinned(violations, ev):
    """Record a pinned rear phase (rule 'pin') as one episode with its worst eq. (17) residual."""
    last = violations[-1] if violations else None
    residual = abs(float(ev.residual17))
    if last and last['where'] == 'rear_pinned' and last.get('open'):
        last['t_end'] = ev.t
        last['value'] = max(last['value'], residual)
        return
    violations.append({'t': ev.t, 't_end': ev.t, 'x': float(ev.d1), 'value': residual,
                       'where': 'rear_pinned', 'open': True})


def record_rear_episodes(violations, ev, rear, pinned):
    """Record an accepted step's episodes: eq. (12) in the rear phase; close an ended one.

    ``rear``: the step is in the rear Wagner phase; ``pinned``: its rear point is pinned
    (``record_pinned`` recorded it). A negative rear coefficient ``c1`` opens or extends a
    suction episode (``record_suction``); an open episode ends at a step that is neither.
    """
    if rear and ev.c1 < 0.0:
        record_suction(violations, ev)
    if violations and violations[-1].get('open') and not (rear and (ev.c1 < 0.0 or pinned)):
        violations[-1]['open'] = False


def state_text(t, ev, regime):
    """Describe the last accepted state for a failure message."""
    return (f't = {t:.6g}, regime {regime}, d1 = {ev.d1:.6g}, d2 = {ev.d2:.6g}, '
            f'd2 - d1 = {ev.d2 - ev.d1:.3g}, d2\' = {ev.dd2:.4g}')


def contact_ahead(stepper, ev):
    """Return True if the free surface meets the dry plate ahead of ``d2`` at ``ev``.

    The check of a run's last state kept after a stop at ``alpha < 0``, the plate's exit,
    ``t_end`` or a Wagner turning point's pole: a contact between the last check and the stop
    shows there. (Not at the leading edge: ``driver.integrate``.)
    """
    try:
        found, _smallest = free_surface.contact_check(stepper, ev)
    except (FloatingPointError, ValueError, ZeroDivisionError):
        return False
    return any(item['where'] == 'ahead' for item in found)


#: how the message of a stop at a Wagner turning point's pole begins (checks.turning_point_note)
TURNING_POINT_STOP = 'forward contact point velocity diverges'


def turning_point_message(ev, t, stop_time):
    """Message of a ``free_surface_contact`` stop at a Wagner turning point."""
    return (f'{TURNING_POINT_STOP} (d2\' = {ev.dd2:.3g} at t = {t:.6g}, '
            f'd2 = {ev.d2:.5f}, c2 = {ev.d2 - t:.4f}, wetted length {ev.d2 - ev.d1:.4f}, dry '
            f'length ahead {1.0 - (ev.d2 - t):.4f}): the '
            f'free surface meets the dry plate ahead of d2 at t = {stop_time:.5f} (1/d2\'^2 '
            f'extrapolated to 0)')


def front_stop_message(ev, t, stop_time):
    """Message of an ``entry_end`` stop: the forward contact point stops advancing."""
    return (f'the forward contact point stops advancing (d2\' = {ev.dd2:.3g} at t = {t:.6g} '
            f'falls to 0 at t = {stop_time:.5f}; d2 = {ev.d2:.5f}, wetted length '
            f'{ev.d2 - ev.d1:.4f}): the water entry ends; Wagner\'s condition at the forward '
            f'contact point holds while it advances, and the exit that begins here is not '
            f'modelled')


def detachment_message(ev, t, failure):
    """Message of a ``plate_exit`` stop where no separation point is left on the wetted length."""
    return (f'no separation point on the last wetted length ({ev.d2 - ev.d1:.2e} at t = {t:.6g}, '
            f'd2 = {ev.d2:.6f}): E > 0 from {failure.low:.6f} to d2 at t = {failure.t:.6g}, so '
            f'the water leaves it at once and the plate leaves the water')


def ventilation_outputs(samples, switches):
    """Return ``t0_separation`` and ``wetted_length_max``.

    ``t0_separation`` is the last departure from the trailing edge (the paper's t0), NaN if
    the separation point never left it for good.
    """
    regimes = samples['regime']
    t0 = math.nan
    departures = [s['t'] for s in switches if s['from'] == TRAILING_EDGE]
    if departures and regimes and regimes[-1] != TRAILING_EDGE:
        returns = [s['t'] for s in switches if s['to'] == TRAILING_EDGE]
        if not returns or departures[-1] > returns[-1]:
            t0 = float(departures[-1])
    wetted = samples['d2'] - samples['d1']
    return {'t0_separation': t0,
            'wetted_length_max': float(wetted.max()) if wetted.size else math.nan}


def failure_message(failure, t, ev, regime):
    """Return the message of a ``numerical_failure`` in the step from ``ev`` at ``t``.

    A ``NumericalFailure`` says what failed; an arithmetic or linear-algebra error is named
    by its type; anything else is an internal error. Each names the state stepped from.
    """
    state = state_text(t, ev, regime)
    if isinstance(failure, NumericalFailure):
        return f'{failure} (step from {state})'
    if isinstance(failure, (FloatingPointError, np.linalg.LinAlgError, ZeroDivisionError,
                            ValueError)):
        return f'{type(failure).__name__} in the step from {state}: {failure}'
    return f'internal error ({type(failure).__name__}) in the step from {state}: {failure}'
