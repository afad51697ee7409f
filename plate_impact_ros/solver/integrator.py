"""Time integration of the coupled impact: eqs. (30)-(31), (18)', (17)/(19) and (23).

State: ``t``, principal coordinates ``a`` and ``a'`` (M each), forward contact point ``d2``,
separation point ``d1`` and the regime; the wake splines grow by one node per step at the
separation point (model.md 3.3).

Scheme (``docs/integrator2.md``: exponential time integration, ETDRK4). The principal
coordinates obey eq. (31), ``M(t) a'' + K a = g``, with the stiffness ``K = theta Lambda^4``
(the dry modes' oscillators, stiff: the highest retained mode's period set the step of
Heun's method, the integrator this one replaced) and the mass ``M = mu G + M_add(d1, d2)``
(the plate's and the water's). Over a step from ``t_n`` the mass is frozen at ``M_f``, the
start's ``M_n`` or, in a Kutta phase, an earlier start's less than
``settings.frozen_mass_steps - 1/2`` nominal steps old (``kernel/etd.py``'s ``_frozen``); then

    M_f a'' + K a = r,     r = M_f a''(evaluated) + K a  (= g + (M_f - M(t)) a''),

and in the coordinates ``q`` of the generalised eigenproblem ``K V = M_f V Omega^2``,
``V^T M_f V = I`` (``a = V q``), the oscillators decouple, ``q_j'' + omega_j^2 q_j =
(V^T r)_j``: a linear part integrated exactly (its phi-functions) and a slowly varying
forcing ``r`` sampled at the stages of Cox & Matthews' ETDRK4. The contact points ``d2`` (and
``d1`` in the rear Wagner phase) have no linear part: their components are classical RK4.
The wake node of every stage is solved at the stage's separation point (a temporary node);
the node of the step's end is committed by the driver from the final evaluation, which is
the next step's first stage. The steps are ``kernel.etd_kutta_step`` and
``kernel.etd_rear_step`` (``kernel/etd.py``, the one source: compiled, or plain Python under
``NUMBA_DISABLE_JIT=1``); ``Stepper`` hands them the state and holds what every step needs
(the regimes, the stage evaluations, the commit of the wake node, the solves of ``E(d1) =
0`` by ``kernel.resolve_kutta``, the compiled runs and the step's bounds); it runs under
``driver.integrate`` (events, switches and stops).

Regimes (section 3.1 of the paper; ``model.md`` 3.4):

* ``trailing_edge``: ``d1 = t``, Kutta condition (19); ``E(t)`` of eq. (21) is tracked.
* ``brillouin_villat``: ``d1 > t`` from ``E(t) = 0`` (eq. 23), Kutta (19) and (17) giving the
  new wake node at ``d1``; entered when ``E`` at the trailing edge becomes positive.
* ``wagner_rear``: ``d1' = K(d1)/S1`` (time derivative of eq. 17), the wake frozen and
  truncated at ``d1``; entered when no Brillouin-Villat root lies ahead of the last wake node
  (the separation point would have to move backwards, ``d1' < 0``).

Step size: ``dt = min(dt_nominal, start_growth * t, ...)`` (geometric start from the self-similar
state at ``t_start``), landing exactly on requested snapshot times and on ``t_end``. A step in
which the regime changes is repeated with half the step until the step is below
``dt_nominal / event_refinement`` (``SolverSettings``, default ``EVENT_REFINEMENT``), which
locates the switch time to that accuracy; after an
accepted shorter step the driver bounds the next step by it (bisection on the bracket).

Stops (in ``driver``): ``alpha < 0`` (``a_1 < 0``), ``d2 >= t + 1`` (wetted region reaches
the leading edge), the free surface touching the dry plate ahead of ``d2``
(``free_surface_contact``), the wetted region closing (``plate_exit``: the plate leaves the
water, possible for small V as the paper notes; also where no separation point is left on a
wetted length below ``driver.EXIT_LENGTH``), the forward contact point ceasing to
advance (``entry_end``: ``d2'`` through zero, located as a regime switch; the exit that
begins there is not modelled), ``t_end``, or a diagnosed numerical failure; the stop time
is interpolated linearly between the last two steps (extrapolated for the closing region;
for ``entry_end`` the zero of ``d2'`` within the located step past the last state; at a
Wagner turning point ``1/d2'^2`` is extrapolated to zero, ``stops.pole_time``).
"""

import math

import numpy as np

from plate_impact_ros.solver import free_surface, kernel
from plate_impact_ros.solver.checks import contact_advance, trailing_edge_step
from plate_impact_ros.solver.failures import raise_failure
from plate_impact_ros.solver.hydro import HydroModel, KIND_CODES, KUTTA, PINNED, REAR
from plate_impact_ros.solver.modes import SQRT3
from plate_impact_ros.solver.nondim import SolverSettings
from plate_impact_ros.solver.selfsimilar import self_similar
from plate_impact_ros.solver.wake import CHEB_Y, FAR_BLOCK, LEAF_RULE, Wake

TRAILING_EDGE = 'trailing_edge'
BRILLOUIN_VILLAT = 'brillouin_villat'
WAGNER_REAR = 'wagner_rear'
ABANDONED = 'abandoned'   # a step attempt that left the regime it had to keep (its keep)

NODE_TOL = 1e-13          # two wake nodes closer than this are the same node
EVENT_REFINEMENT = SolverSettings.event_refinement   # the default location: dt_nominal / 64
END_LANDING = 64          # an approach to an end (alpha = 0, the edge) lands 1/64 of dt/64 short
# the d2 bound of the step (Heun's method had 0.1): d2 is integrated by RK4 here; the
# paper's case errs the same at 2.88e-3 (docs/integrator2.md)
D2_STEP_FRACTION = 0.4
CLOSING_FRACTION = 0.1    # largest shrink of a small closing wetted region per step (driver)
LEADING_EDGE_FRACTION = 0.1    # largest step before the leading edge is wetted (_step_bounds)
ALPHA_FRACTION = 0.5           # largest step of the time left until alpha = 0 (_step_bounds)
ROOT_TOL = 1e-9           # tolerance on u = sqrt(d1 - d1_low): d1 error < 1e-10 << dt^2
SECANT_ITERATIONS = 8
CORRECTOR_POINTS = 4      # accepted roots kept for the stages' first guesses
ACCEPT_STEP = 1e-8        # accept the secant iterate after a correction smaller than this
INTERPOLATE_TOL = 1e-8     # (u2 - u0)(u2 - u1) / u^2 below this: interpolate at the root u2


class Stepper:
    """The state of one impact's integration and its ETDRK4 steps in every regime.

    ``driver.integrate`` calls ``kutta_step`` and ``rear_step``, and its compiled plain runs
    (``kernel.kutta_run``, ``rear_run``) take the same steps.
    """

    def __init__(self, problem, settings, step):
        self.problem = problem
        self.settings = settings
        self.step_nominal = step
        # the largest step until the first regime switch (step_cap)
        self.step_trailing_edge = trailing_edge_step(problem, settings, step)
        # the step's bounds besides step_nominal (driver.integrate): the geometric start
        # dt <= start_growth t and d2's advance <= d2_step_fraction (d2 - d1)
        self.start_growth = settings.start_growth
        self.d2_step_fraction = D2_STEP_FRACTION
        # and the advance of d2 - t <= contact_sweep / lambda_(M-1): the forward contact point
        # sweeps at most that phase of the highest retained elastic mode along the plate a
        # step (0: no bound)
        self.d2_advance = contact_advance(problem, settings)
        # the pressure near the leading edge drives the modes where they are largest
        # (psi_k(1) = +-2): the last steps before that stop carry the peak stress of a
        # non-ventilated impact (kernel._step_bounds, docs/integrator2.md)
        self.leading_edge_fraction = LEADING_EDGE_FRACTION
        self.alpha_fraction = ALPHA_FRACTION
        # a regime switch and a turning point are located to step_nominal / event_refinement
        self.event_refinement = int(settings.event_refinement)
        self.model = HydroModel(problem.mu, problem.theta, problem.kappa, settings.modes,
                                settings.chebyshev_nodes, settings.wake_gauss,
                                problem.supports, problem.carrier_groups, problem.prescribed)
        self.ventilation = settings.ventilation
        self.wake = Wake()
        self.switches = []
        self._slope = None        # dE/dd1 at the last Brillouin-Villat root (kernel._secant)
        self.rear_rule = settings.rear_rule
        self.pinned = False       # rule 'pin': d1 held fixed while d1' > 0 has no BV root
        self.history = []         # (t, d1) of the last accepted Brillouin-Villat samples
        self.compress = settings.wake_compression   # far wake in blocks (wake.py)
        # the plain steps taken by kernel.kutta_run and kernel.rear_run, the driver's loop
        # compiled (driver.integrate; tests set this False to compare)
        self.plain_run = True
        self.run_steps = 0        # steps taken by kernel.kutta_run and rear_run (tests)
        # the frozen wet mass and its decomposition (kernel/etd.py's _frozen), shared by the
        # steps and the runs: kept by the starts less than frozen_mass_steps - 1/2 nominal
        # steps later (the half: no tie at a whole number of steps)
        kept = settings.frozen_mass_steps
        self.memo = kernel.frozen_memo(self.model.modes.count,
                                       (kept - 0.5) * self.step_nominal if kept > 1 else 0.0)

    @property
    def decompositions(self):
        """The frozen wet masses decomposed so far (``kernel/etd.py``'s ``_frozen``)."""
        return int(self.memo[kernel.MEMO_DECOMPOSITIONS])

    # --- evaluations ---------------------------------------------------------------------
    def start_state(self):
        """Self-similar start at ``t_start`` (model.md 3.3) with free-fall corrections.

        The trailing edge descends at ``chi``; a pitch rate turns the plate about its centre at
        ``a_1' = problem.rotation_rate`` (``a_0' = -chi + sqrt(3) a_1'`` keeps the trailing
        edge's speed). Free motion falls under the plate's weight over ``t_start``; prescribed
        motion does not accelerate (``docs/supported_plate.md``).
        """
        problem, settings = self.problem, self.settings
        chi, kappa = problem.chi, 0.0 if problem.prescribed else problem.kappa
        ts = settings.t_start
        similar = self_similar(chi)
        a = self.model.modes.initial_coordinates()
        ad = np.zeros_like(a)
        a[0] -= chi * ts + 0.5 * kappa * ts * ts
        ad[0] = -chi - kappa * ts
        if problem.pitch_rate:
            ad[1] = problem.rotation_rate
            ad[0] += SQRT3 * ad[1]
            a[0] += SQRT3 * ad[1] * ts
            a[1] += ad[1] * ts
        self.wake.append(0.0, similar.B, 0.0)
        ev = self.kutta_eval(ts, a, ad, similar.c * ts, ts)
        self.commit_kutta(ev)
        return ts, ev, similar

    def kutta_eval(self, t, a, ad, d2, d1):
        """Evaluate with a Kutta node at ``d1`` (appended, or re-solving the last node)."""
        wake = self.wake
        last = wake.x[wake.count - 1]
        if d1 > last + NODE_TOL:
            x, phi, big_a = wake.view(1)
            x[-1] = d1
        else:
            x, phi, big_a = wake.view(0)
        far = wake.far_field(d1) if self.compress else None
        return self.model.evaluate(t, a, ad, d1, d2, x, phi, big_a, KUTTA, far)

    def commit_kutta(self, ev):
        """Commit the Kutta node of the final evaluation of a step (and compress the wake)."""
        wake = self.wake
        if ev.d1 > wake.x[wake.count - 1] + NODE_TOL:
            wake.append(ev.d1, ev.phi_new, ev.a_new)
        else:
            wake.set_last(ev.phi_new, ev.a_new)
        if self.compress:
            wake.compress(ev.d1)

    def resolve_kutta(self, t, a, ad, d2, guess=None):
        """Return ``(regime, ev)`` for a single Kutta stage of the driver at time ``t``.

        ``regime`` is ``trailing_edge`` or ``brillouin_villat`` with its evaluation, or
        ``wagner_rear`` (``ev = None``) if no Brillouin-Villat root lies ahead of the last
        wake node (``kernel.resolve_kutta``).
        """
        return self._resolve_compiled(t, a, ad, d2, guess, math.nan)

    def brillouin_villat_root(self, t, a, ad, d2, low, guess):
        """Solve ``E(d1) = 0`` (eq. 23) for ``d1`` in ``(low, d2)``, in ``u = sqrt(d1 - low)``.

        Returns ``(brillouin_villat, ev)``, or ``(wagner_rear, None)`` when ``E(low+) < 0``
        (``E`` decreases through its root, so there is no root ahead): ``kernel.resolve_kutta``
        from ``low`` (the doubling of ``u``, the bracket's scan, the secant).
        """
        return self._resolve_compiled(t, a, ad, d2, guess, low)

    def _resolve_compiled(self, t, a, ad, d2, guess, low):
        """Solve a stage by ``kernel.resolve_kutta``.

        ``resolve_kutta`` (``low`` NaN) or ``brillouin_villat_root``: the same evaluations,
        results and exceptions.
        """
        code, d1, out = self.call_compiled(
            kernel.resolve_kutta, KUTTA, t, a, ad, d2, math.nan if guess is None else guess,
            self.ventilation, low, STEP_TOLERANCES)
        if code == kernel.WAGNER_REAR_CODE:
            return WAGNER_REAR, None
        return STEP_REGIMES[code], self.model.evaluation_from(out, t, a, ad, d1, d2, KUTTA)

    def rear_eval(self, t, a, ad, d2, d1):
        """Evaluate the rear Wagner phase: frozen wake truncated at ``d1`` (ends extrapolated)."""
        wake = self.wake
        n = wake.count
        xs = wake.x[:n]
        keep = int(np.searchsorted(xs, d1 - NODE_TOL, side='left'))
        phi_end, a_end = wake.values_at(d1)
        far = wake.far_field(d1) if self.compress else None
        start = 0
        if far is not None:       # the far blocks end before d1: only the near part is copied
            start = far[0]
            far = (0,) + far[1:]
        x = np.append(xs[start:keep], d1)
        phi = np.append(wake.phi[start:keep], phi_end)
        big_a = np.append(wake.big_a[start:keep], a_end)
        kind = PINNED if self.pinned else REAR
        return self.model.evaluate(t, a, ad, d1, d2, x, phi, big_a, kind, far)

    # --- one step ------------------------------------------------------------------------
    def kutta_step(self, t, ev, dt, guess_rate, keep=None):
        """ETDRK4 step in a Kutta phase. Returns ``(regime, ev_new)`` or ``(wagner_rear, None)``.

        Each stage solves its regime and, in a Brillouin-Villat phase, ``E(d1) = 0`` from a
        guess: the root of an earlier stage at the same time, else the polynomial through
        the phase's last accepted roots and this step's (error ``O(h^3)`` and better).
        ``keep`` (a regime): the step is wanted only if it stays in it; ``(abandoned, None)``
        as soon as a stage shows that it does not (the driver's attempts longer than the event
        resolution, which are repeated shorter whatever their regime).
        """
        rate = math.nan if guess_rate is None else guess_rate
        code, d1, out, a, ad, d2 = self.call_compiled(
            kernel.etd_kutta_step, KUTTA, t, ev.a, ev.ad, ev.add, ev.d1, ev.d2, ev.dd2,
            np.ascontiguousarray(ev.wet_mass), self.memo, dt, rate, self._history_array(),
            self.ventilation, -1 if keep is None else STEP_CODES[keep], STEP_TOLERANCES)
        return self.kutta_result(t, dt, code, d1, out, a, ad, d2)

    def rear_step(self, t, ev, dt):
        """ETDRK4 step in the rear Wagner phase (``d1`` by RK4 with ``d1' = K(d1)/S1``)."""
        kind = PINNED if self.pinned else REAR
        out, a, ad, d1, d2 = self.call_compiled(
            kernel.etd_rear_step, kind, t, ev.a, ev.ad, ev.add, ev.d1, ev.d2, ev.dd1, ev.dd2,
            np.ascontiguousarray(ev.wet_mass), self.memo, dt, KIND_CODES[kind])
        return self.rear_result(t, dt, out, a, ad, d1, d2)

    def call_compiled(self, step, kind, *args):
        """Call a compiled step (``kernel.etd_kutta_step``, ``etd_rear_step``) with ``args``.

        ``_call``, then the exception of a failed step (``failures.raise_failure``).
        """
        result, status = self._call(step, args)
        raise_failure(status, kind)
        return result

    def _call(self, step, args, room=1, recorder=None):
        """Call a compiled step or run with ``args`` and this state; return its result, status.

        Appends the wake's buffers (with ``room`` free slots: the Kutta node, and the nodes of
        a run) and far blocks, the model's constants, the status array (failure, its values,
        the evaluations, the secant's last slope) and the ``recorder``'s buffers of a run;
        counts the evaluations and keeps the slope.
        """
        wake = self.wake
        wake.view(room)
        status = np.zeros(6)
        status[5] = math.nan if self._slope is None else self._slope
        record = () if recorder is None else (recorder.buffers(),)
        result = step(*args, (wake.x, wake.phi, wake.big_a, wake.count, self.compress),
                      wake.block_arrays(), self.run_constants, status, *record)
        self.model.evaluations += int(status[4])
        if not math.isnan(status[5]):
            self._slope = float(status[5])
        return result, status

    def _run(self, run, args, recorder):
        """Call ``kernel.kutta_run`` or ``kernel.rear_run``; keep the wake and samples it added."""
        recorder.reserve(RUN_STEPS)
        result, status = self._call(run, args, RUN_STEPS + 1, recorder)
        done, recorder.count, self.wake.count = result[:3]
        self.run_steps += done
        return result, status

    def kutta_result(self, t, dt, code, d1, out, a, ad, d2):
        """Return ``kutta_step``'s ``(regime, ev)`` of a compiled step's result."""
        if code == kernel.WAGNER_REAR_CODE:
            return WAGNER_REAR, None
        if code == kernel.ABANDONED_CODE:
            return ABANDONED, None
        ev_c = self.model.evaluation_from(out, t + dt, a, ad, d1, d2, KUTTA)
        return STEP_REGIMES[code], ev_c

    def rear_run(self, t, ev, rate, limits, recorder, rules):
        """Take the plain steps of the rear Wagner phase from ``ev`` by ``kernel.rear_run``.

        As ``kutta_run`` (the wake truncated at each new ``d1``); ``pending`` is ``(out, a,
        a', d1, d2, dt, dt attempted)``. Not in a pinned phase.
        """
        self.wake.view(RUN_STEPS + 1)    # the buffers (and leaf_nu) grown before the call
        (done, _index, _count, last, t, a, ad, d1, d2, rate, previous_dd2, dt_previous,
         bracket, next_check, check_t, check_gap, repeat, pending, *attempt), status = self._run(
            kernel.rear_run, (t, ev.a, ev.ad, ev.add, ev.d1, ev.d2, ev.dd1, ev.dd2,
                              math.nan if rate is None else rate, kernel.REAR_CODE, limits,
                              rules, self._check_args(),
                              np.ascontiguousarray(ev.wet_mass), self.memo), recorder)
        if done:
            self.history = []
            ev = self.model.evaluation_from(last, t, a, ad, d1, d2, REAR)
        raise_failure(status, REAR)
        return (done, ev, rate, previous_dd2, dt_previous, None if math.isnan(bracket) else
                bracket, (next_check, check_t, check_gap, repeat),
                tuple(attempt) if pending else None)

    def rear_result(self, t, dt, out, a, ad, d1, d2):
        """Return ``rear_step``'s evaluation of a compiled step's result."""
        return self.model.evaluation_from(out, t + dt, a, ad, d1, d2,
                                          PINNED if self.pinned else REAR)

    def _history_array(self):
        return np.array(self.history, dtype=float).reshape(-1, 2)

    def kutta_run(self, t, ev, regime, rate, limits, recorder, rules):
        """Take the plain steps of a Kutta phase from ``ev`` by ``kernel.kutta_run``.

        ``limits`` and ``rules`` as the kernel takes them (``driver.integrate``). Commits
        the wake nodes, keeps the Brillouin-Villat history, writes the samples into
        ``recorder`` and raises the Python step's exception for a failed step.

        Returns
        -------
        (done, ev, rate, previous_dd2, dt_previous, bracket, checks, pending)
            The number of steps taken, the last accepted evaluation and the driver's
            variables after it; ``checks = (next_check, t, smallest gap ahead, repeat)`` of
            the free-surface checks the run made (``t`` NaN: none; ``repeat``: the last
            step's check found a violation, for the driver to make again and act on); and
            the first step that was not plain (``None``: the run stopped before a step),
            unapplied: ``(code, d1, out, a, a', d2, dt, dt attempted)``.
        """
        self.wake.view(RUN_STEPS + 1)    # the buffers (and leaf_nu) grown before the call
        (done, _index, _count, history, last, t, a, ad, d1, d2, rate, previous_dd2, dt_previous,
         compressed, blocks, bracket, next_check, check_t, check_gap, repeat, pending,
         *attempt), status = self._run(
            kernel.kutta_run, (t, ev.a, ev.ad, ev.add, ev.d1, ev.d2, ev.dd2, STEP_CODES[regime],
                               math.nan if rate is None else rate, self._history_array(),
                               limits, rules, self.ventilation, STEP_TOLERANCES,
                               LEAF_RULE + (self.wake.leaf_nu,), self._check_args(),
                               np.ascontiguousarray(ev.wet_mass), self.memo), recorder)
        if done:
            self.history = [tuple(row) for row in history.tolist()]
            ev = self.model.evaluation_from(last, t, a, ad, d1, d2, KUTTA)
        if compressed:
            self.wake.set_blocks(blocks)  # the run's compressions (commit_kutta's)
        raise_failure(status, KUTTA)
        return (done, ev, rate, previous_dd2, dt_previous, None if math.isnan(bracket) else
                bracket, (next_check, check_t, check_gap, repeat),
                tuple(attempt) if pending else None)

    @property
    def run_constants(self):
        """The model's constants as the compiled calls take them, the node tolerance last.

        Derived at each call: a test may put another model in (``test_integrator.py``).
        """
        return self.model._constants + (NODE_TOL,)

    def _check_args(self):
        """Return the free-surface check's constants for ``kernel.contact_gaps``."""
        return (self.model.check_weights, free_surface.BEHIND, free_surface.AHEAD,
                free_surface.CHECK_TOLERANCE, free_surface.CHECK_INTERVAL, CHEB_Y,
                self.wake.leaf_nu)

    def contact_gaps(self, ev, wx, wphi, wa):
        """Return ``kernel.contact_gaps`` at ``ev``: the wake ``wx, wphi, wa`` ends at its ``d1``.

        ``free_surface.contact_check``'s points and gaps, with this wake's far blocks and the
        constants the compiled runs' checks take.
        """
        return kernel.contact_gaps(ev.t, ev.a, ev.d1, ev.d2, wx, wphi, wa,
                                   self.wake.block_arrays(), self.run_constants, FAR_BLOCK,
                                   self._check_args())

    def step_cap(self, regime):
        """Return the largest step: ``step_trailing_edge`` before the first switch.

        Until the first regime switch the flow leaves the plate at its trailing edge
        (``checks.trailing_edge_step``); from it on, the nominal step, which the episodes of
        early detachment and their events need (``docs/validation.md``, the grid).
        """
        if regime == TRAILING_EDGE and not self.switches:
            return self.step_trailing_edge
        return self.step_nominal

    def checkpoint(self):
        """Return what an accepted step changes in the stepper, for ``restore``.

        The wake (a copy), the Brillouin-Villat history and slope, the pin, the switches'
        count and the frozen mass's memo (a copy: with ``frozen_mass_steps > 1`` the steps
        after a restore keep what the first pass kept); the evaluation and decomposition
        counts are not restored (the work was done).
        """
        return (self.wake.copy(), list(self.history), self._slope, self.pinned,
                len(self.switches), self.memo.copy())

    def restore(self, state):
        """Put back the stepper of a ``checkpoint`` (the steps after it are undone)."""
        self.wake, self.history, self._slope, self.pinned, switches, memo = state
        del self.switches[switches:]
        decompositions = self.memo[kernel.MEMO_DECOMPOSITIONS]
        self.memo[:] = memo
        self.memo[kernel.MEMO_DECOMPOSITIONS] = decompositions

    def remember(self, regime, ev, continued):
        """Keep the accepted Brillouin-Villat samples of the current phase."""
        if regime != BRILLOUIN_VILLAT:
            self.history = []
            return
        if not continued:
            self.history = []
        self.history = self.history[-(CORRECTOR_POINTS - 1):] + [(ev.t, ev.d1)]


STEP_TOLERANCES = (ROOT_TOL, ACCEPT_STEP, SECANT_ITERATIONS, INTERPOLATE_TOL)
STEP_REGIMES = {kernel.TRAILING_EDGE_CODE: TRAILING_EDGE,
                kernel.BRILLOUIN_VILLAT_CODE: BRILLOUIN_VILLAT, kernel.MIXED_CODE: 'mixed'}
STEP_CODES = {TRAILING_EDGE: kernel.TRAILING_EDGE_CODE,
              BRILLOUIN_VILLAT: kernel.BRILLOUIN_VILLAT_CODE}
RUN_STEPS = 512           # most steps of one kernel.kutta_run or rear_run call (buffer room)
