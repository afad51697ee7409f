"""Exponential time integration of the coupled impact (``docs/integrator2.md``): ETDRK4.

The principal coordinates obey eq. (31), ``M(t) a'' + K a = g``, with the stiffness ``K =
theta Lambda^4`` (the dry modes' oscillators, stiff: the highest retained mode's period set
the step of Heun's method, the integrator this one replaced) and the mass ``M = mu G +
M_add(d1, d2)`` (the plate's and the water's). Over a step from ``t_n`` the mass is frozen
at ``M_n``; then

    M_n a'' + K a = r,     r = M_n a''(evaluated) + K a  (= g + (M_n - M(t)) a''),

and in the coordinates ``q`` of the generalised eigenproblem ``K V = M_n V Omega^2``,
``V^T M_n V = I`` (``a = V q``), the oscillators decouple, ``q_j'' + omega_j^2 q_j =
(V^T r)_j``: a linear part integrated exactly (its phi-functions) and a slowly varying
forcing ``r`` sampled at the stages of Cox & Matthews' ETDRK4. The contact points ``d2`` (and
``d1`` in the rear Wagner phase) have no linear part: their components are classical RK4.
The wake node of every stage is solved at the stage's separation point as in
``integrator.Stepper`` (a temporary node); the node of the step's end is committed by the
driver from the final evaluation, which is the next step's first stage.

The steps are ``kernel.etd_kutta_step`` and ``kernel.etd_rear_step`` (``kernel/etd.py``, the
one source: compiled, or plain Python under ``NUMBA_DISABLE_JIT=1``); this class hands them
the state and runs under ``driver.integrate`` (its events, switches and stops).
"""

import math

import numpy as np

from plate_impact_ros.solver import kernel
from plate_impact_ros.solver.hydro import KIND_CODES, KUTTA, PINNED, REAR
from plate_impact_ros.solver.integrator import STEP_CODES, STEP_TOLERANCES, Stepper

# the d2 bound of the step (Heun's method had 0.1; the start's, SolverSettings.start_growth
# 0.3, had 0.05): d2 is integrated by RK4 here; the paper's case errs the same at 2.88e-3
# (docs/integrator2.md)
D2_STEP_FRACTION = 0.4
LEADING_EDGE_FRACTION = 0.1    # largest step before the leading edge is wetted (step_bound)
ALPHA_FRACTION = 0.5           # largest step of the time left until alpha = 0 (step_bound)


class ExponentialStepper(Stepper):
    """``Stepper`` with ETDRK4 steps in every regime (``kernel/etd.py``).

    ``driver.integrate`` calls ``kutta_step`` and ``rear_step`` below, and its compiled plain
    runs (``kernel.kutta_run``, ``rear_run``) take the same steps.
    """

    def __init__(self, problem, settings, step):
        super().__init__(problem, settings, step)
        self.d2_step_fraction = D2_STEP_FRACTION
        # the pressure near the leading edge drives the modes where they are largest
        # (psi_k(1) = +-2): the last steps before that stop carry the peak stress of a
        # non-ventilated impact (Stepper.step_bound, docs/integrator2.md)
        self.leading_edge_fraction = LEADING_EDGE_FRACTION
        self.alpha_fraction = ALPHA_FRACTION

    def kutta_step(self, t, ev, dt, guess_rate, keep=None):
        """ETDRK4 step in a Kutta phase; the contract of ``Stepper.kutta_step``.

        Each stage solves its regime and, in a Brillouin-Villat phase, ``E(d1) = 0`` from a
        guess: the root of an earlier stage at the same time, else the polynomial through
        the phase's last accepted roots and this step's (error ``O(h^3)`` and better).
        """
        rate = math.nan if guess_rate is None else guess_rate
        code, d1, out, a, ad, d2 = self.call_compiled(
            kernel.etd_kutta_step, KUTTA, t, ev.a, ev.ad, ev.add, ev.d1, ev.d2, ev.dd2,
            np.ascontiguousarray(ev.wet_mass), dt, rate, self._history_array(),
            self.ventilation, -1 if keep is None else STEP_CODES[keep], STEP_TOLERANCES)
        return self.kutta_result(t, dt, code, d1, out, a, ad, d2)

    def rear_step(self, t, ev, dt):
        """ETDRK4 step in the rear Wagner phase (``d1`` by RK4 with ``d1' = K(d1)/S1``)."""
        kind = PINNED if self.pinned else REAR
        out, a, ad, d1, d2 = self.call_compiled(
            kernel.etd_rear_step, kind, t, ev.a, ev.ad, ev.add, ev.d1, ev.d2, ev.dd1, ev.dd2,
            np.ascontiguousarray(ev.wet_mass), dt, KIND_CODES[kind])
        return self.rear_result(t, dt, out, a, ad, d1, d2)
