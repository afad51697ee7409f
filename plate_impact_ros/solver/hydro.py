"""Hydrodynamics on the wetted interval for a given state: eqs. (13)-(21), (30)-(31).

For a state ``(t, a, a', d1, d2)`` and the wake splines this module evaluates (equation
numbers of the paper, reconstruction in ``model.md`` sections 1.2-1.7 and 3.2):

* the plate functions ``omega = sum a_k psi_k(x - t)`` and ``omega_x, omega_t, omega_tt``;
* in a Kutta phase (``d1`` a separation point with finite velocity, eqs. 10, 19), the new wake
  node at ``d1`` from (19) and (17) - t (19), solved as the marching step of the
  Abel-Volterra equations of the wake;
* ``K(d1)``, ``K(d2)`` (eq. 14 at the ends), the forward contact-point velocity
  ``d2' = K(d2) / R2`` (time derivative of eq. 18) and, in the rear Wagner phase, ``d1' =
  K(d1) / S1`` (time derivative of eq. 17);
* the pressure of eq. (15) (reconstructed: both singular terms with a plus sign, 1/pi on the
  regular term), whose dependence on ``a''`` is an added-mass matrix, so that eq. (31),
  ``(mu I + M_add) a'' = f0 - theta Lambda^4 a - mu kappa e_0``, is a linear solve (for a
  supported plate ``mu I`` is ``mu G`` plus the carrier's mass, the weight ``mu kappa G e_0``,
  and prescribed motion solves the elastic rows only: ``docs/supported_plate.md``);
* the modal forces ``f_k = int p psi_k`` (eq. 30), the force ``F = f_0`` and the moment about
  the trailing edge, and ``E(t)`` of eq. (21) with the corrected sign.
"""

import math

import numpy as np

from plate_impact_ros.solver import chebyshev, kernel
from plate_impact_ros.solver.chebyshev import LADDER, reach
from plate_impact_ros.solver.modes import ModeSet
from plate_impact_ros.solver.wake import WakeQuadrature

KUTTA = 'kutta'
REAR = 'rear'
PINNED = 'pinned'     # rear phase with d1 held fixed (rule 'pin' of the open question)
KIND_CODES = {KUTTA: kernel.KUTTA_CODE, REAR: kernel.REAR_CODE, PINNED: kernel.PINNED_CODE}
_NO_FAR = (np.zeros(0), np.zeros((4, 0)))


class StateOutOfDomain(ValueError):
    """A state outside ``0 < d1 < d2`` (the square roots of eqs. 13-21 are undefined)."""

    @classmethod
    def at(cls, kind, t, d1, d2):
        """Return the error of a ``kind`` evaluation at ``t`` with this ``d1``, ``d2``."""
        return cls(f'wetted interval outside 0 < d1 < d2 in a {kind} evaluation at '
                   f't = {t:.6g}: d1 = {d1:.6g}, d2 = {d2:.6g}, d2 - d1 = {d2 - d1:.3g}')


class Evaluation:
    """Everything computed at one state (see ``HydroModel.evaluate``)."""

    __slots__ = ('t', 'a', 'ad', 'add', 'd1', 'd2', 'dd1', 'dd2', 'k1', 'k2', 'r2', 's1',
                 'e', 'force', 'moment', 'modal', 'c1', 'c2', 'phi_new', 'a_new',
                 'residual17', 'residual18', 'omega_tt', 'kind', 'rate_free', 'wet_mass')

    def __init__(self, t=None, a=None, ad=None, add=None, d1=None, d2=None, dd1=None, dd2=None,
                 k1=None, k2=None, r2=None, s1=None, e=None, force=None, moment=None, modal=None,
                 c1=None, c2=None, phi_new=None, a_new=None, residual17=None, residual18=None,
                 omega_tt=None, kind=None, rate_free=None, wet_mass=None):
        """Store the values (explicit keywords: no per-call dict, ~1 us instead of 8)."""
        self.t = t
        self.a = a
        self.ad = ad
        self.add = add
        self.d1 = d1
        self.d2 = d2
        self.dd1 = dd1
        self.dd2 = dd2
        self.k1 = k1
        self.k2 = k2
        self.r2 = r2
        self.s1 = s1
        self.e = e
        self.force = force
        self.moment = moment
        self.modal = modal
        self.c1 = c1
        self.c2 = c2
        self.phi_new = phi_new
        self.a_new = a_new
        self.residual17 = residual17
        self.residual18 = residual18
        self.omega_tt = omega_tt
        self.kind = kind
        self.rate_free = rate_free
        self.wet_mass = wet_mass      # mass + M_add of eq. (31) (the etd4 integrator's)


def _packed_rules(rules):
    """Return the rules as ``(table, operators, counts)`` for the compiled kernel.

    ``table[level] = (y, w_minus, w_plus)`` and ``operators[level]`` the weighted operator
    flattened (row-major), zero-padded to the largest node count; ``counts[level] = N``.
    """
    size = max(rule.count for rule in rules)
    table = np.zeros((len(rules), 3, size))
    operators = np.zeros((len(rules), size * size))
    for level, rule in enumerate(rules):
        n = rule.count
        table[level, :, :n] = (rule.y, rule.w_minus, rule.w_plus)
        operators[level, :n * n] = rule.weighted_operator.ravel()
    return table, operators, np.array([rule.count for rule in rules], dtype=np.int64)


def packed_constants(modes, rules, reach, quad, stiffness, gravity, mass):
    """Return the compiled kernel's constants as ``(packed, layout)``: one array and offsets.

    ``packed`` holds, one after the other, ``lam``, ``by_mode``, the rules' table and
    operators (``_packed_rules``), ``reach``, the wake quadrature's unit points and weights,
    the stiffness ``theta lambda^4``, the gravity term, the rules' node counts (exact in
    float64) and the mass matrix (``mu G`` plus the carrier's); ``layout`` (a tuple of ints:
    ``kernel.LAYOUT_FIELDS``) says where each starts and how large it is. One array instead
    of eleven: numba counts the references of every array passed down the kernel's calls,
    in and out, atomically (``docs/performance.md``).
    """
    table, operators, counts = _packed_rules(rules)
    parts = (modes.lam, modes.by_mode, table, operators, reach, quad.unit,
             quad.point_weights, stiffness, gravity, counts.astype(float), mass)
    starts = np.cumsum([0] + [part.size for part in parts])
    layout = (modes.lam.size, modes.by_mode.shape[2], table.shape[2], len(rules),
              quad.unit.size, stiffness.size) + tuple(int(start) for start in starts[1:-1])
    return np.concatenate([np.ravel(part) for part in parts]), layout


class HydroModel:
    """Coupled plate-fluid right-hand side for one problem and mode count.

    Parameters
    ----------
    mu, theta, kappa : float
        Nondimensional groups of eq. (1).
    modes : int
        Number ``M`` of retained modes.
    nodes : int
        Chebyshev nodes ``N`` on the wetted interval; 0: adaptive, the fewest of
        ``chebyshev.LADDER`` that resolve the modes on the wetted half-length ``r``
        (``rule_for``).
    wake_points : int
        Gauss points per wake segment.

    ``evaluate`` runs the compiled kernel (``kernel/evaluation.py``, the one implementation
    of eqs. 13-21 and 31; plain Python under ``NUMBA_DISABLE_JIT=1``).
    """

    def __init__(self, mu, theta, kappa, modes, nodes=32, wake_points=4,
                 supports='free', carrier=(0.0, 0.0), prescribed=False):
        self.mu, self.theta, self.kappa = mu, theta, kappa
        self.modes = ModeSet(modes, supports)
        # eq. (31) generalised (docs/supported_plate.md): the plate's mass mu G (G the Gram
        # matrix of the modes: I for free ends), the carrier's mass and pitch inertia on the
        # rigid coordinates, the weight mu kappa (1, psi_k); with prescribed motion the rigid
        # coordinates' accelerations are zero and only the elastic block is solved
        self.mass = mu * self.modes.gram
        self.mass[0, 0] += carrier[0]
        self.mass[1, 1] += carrier[1]
        self.first = 2 if prescribed else 0       # the first coordinate the system solves
        self.lam_max = float(self.modes.lam.max()) if self.modes.lam.size else 0.0
        # a fixed N fills the ladder's places (the kernels see the same argument types)
        counts = LADDER if not nodes else (nodes,) * len(LADDER)
        self.rules = tuple(chebyshev.rule(count) for count in counts)
        # largest lambda_max r of each rule (the last one takes every larger r)
        self.reach = np.array([reach(count) if not nodes else math.inf
                               for count in counts[:-1]] + [math.inf])
        self.quad = WakeQuadrature(wake_points)
        self.stiffness = theta * self.modes.lambdas ** 4
        self.gravity = mu * kappa * self.modes.gram[0]
        # the plate part of the free-surface checks: (pi/N)(1 - y^2) of each rule, padded
        # (free_surface: rule.w_root * rule.root; kernel._run_check)
        self.check_weights = np.zeros((len(self.rules), max(r.count for r in self.rules)))
        for level, rule in enumerate(self.rules):
            self.check_weights[level, :rule.count] = rule.w_root * rule.root
        self.evaluations = 0      # calls of ``evaluate`` (cost accounting for the benchmark)
        if not kernel.AVAILABLE:
            raise ImportError('the solver needs numba (pip install numba; '
                              'NUMBA_DISABLE_JIT=1 runs its kernels as Python)')
        # constants of the compiled kernel: one array and its layout (``kernel._unpack``
        # makes the views), lambda_max and mu
        self._constants = packed_constants(self.modes, self.rules, self.reach, self.quad,
                                           self.stiffness, self.gravity, self.mass) + (
            self.lam_max, float(self.first))

    def rule_for(self, r):
        """Return the Chebyshev rule for the wetted half-length ``r``.

        The fixed rule, or (``nodes = 0``) the first of the ladder whose ``reach`` covers
        ``lambda_max r`` (``chebyshev.reach``: the modes' first neglected Chebyshev
        coefficient below ``chebyshev.COEFFICIENT_BOUND``).
        """
        x = self.lam_max * r
        for rule, limit in zip(self.rules, self.reach):
            if x <= limit:
                return rule
        return self.rules[-1]

    def rule_of(self, omega_tt):
        """Return the rule of an evaluation (by its number of nodes)."""
        for rule in self.rules:
            if rule.count == len(omega_tt):
                return rule
        raise ValueError(f'no rule with {len(omega_tt)} nodes')

    # ------------------------------------------------------------------------------------
    def plate_functions(self, t, a, ad, d1, d2):
        """Return ``(x, P, P1, P2, omega, omega_x, omega_t, omega_tt0)`` at the nodes.

        ``omega_tt0`` is ``omega_tt`` without the ``a''`` part (``P @ a''`` is added later).
        """
        m, r = 0.5 * (d1 + d2), 0.5 * (d2 - d1)
        rule = self.rule_for(r)
        x = m + r * rule.y
        values = self.modes.values(x - t)
        omega, omega_x, p2_a = values @ a
        p0_ad, p1_ad = values[:2] @ ad
        omega_t = p0_ad - omega_x
        omega_tt0 = p2_a - 2.0 * p1_ad
        return x, values[0], values[1], values[2], omega, omega_x, omega_t, omega_tt0

    def evaluate(self, t, a, ad, d1, d2, wx, wphi, wa, kind=KUTTA, far=None):
        """Evaluate the coupled right-hand side at one state (``kernel.evaluate_compiled``).

        Parameters
        ----------
        t : float
            Time.
        a, ad : arrays (M,)
            Principal coordinates and their time derivatives.
        d1, d2 : float
            Separation point and forward contact point.
        wx, wphi, wa : arrays
            Wake nodes (ascending, first 0, last at ``d1``) with ``phibar_x`` and ``A``. In a
            Kutta phase the values at the last node are unknown: they are solved from (19)
            and (17) - t (19) and written into ``wphi[-1]``, ``wa[-1]``. In the rear Wagner
            phase the arrays are the frozen wake truncated at ``d1``.
        kind : str
            ``'kutta'``, ``'rear'`` (``d1' = K(d1)/S1``) or ``'pinned'`` (rear phase with
            ``d1`` held fixed: ``d1' = 0``, no rear singular pressure term).
        far : tuple, optional
            ``Wake.far_field(d1)``: ``(i_near, xq, nu, phi0, a0)``. The wake before node
            ``i_near`` is then integrated with the compressed far blocks (``wake.py``) and
            only the nodes from ``i_near`` on with the product integration.

        Returns
        -------
        Evaluation
        """
        self.evaluations += 1
        if not 0.0 < d1 < d2:
            # a stage of a step past a singular event (the driver stops on the events)
            raise StateOutOfDomain.at(kind, t, d1, d2)
        if far is None:
            has_far, xq, nu, phi0, a0 = False, _NO_FAR[0], _NO_FAR[1], 0.0, 0.0
        else:
            i_near, xq, nu, phi0, a0 = far
            has_far = True
            wx, wphi, wa = wx[i_near:], wphi[i_near:], wa[i_near:]
        code = KIND_CODES[kind]
        rule = self.rule_for(0.5 * (d2 - d1))
        out = kernel.evaluate_compiled(t, a, ad, d1, d2, wx, wphi, wa, code, has_far, xq, nu,
                                       phi0, a0, self.modes.lam, self.modes.by_mode, rule.y,
                                       rule.w_minus, rule.w_plus, rule.weighted_operator,
                                       self.quad.unit, self.quad.point_weights, self.mass,
                                       float(self.first), self.stiffness, self.gravity)
        return self.evaluation_from(out, t, a, ad, d1, d2, kind)

    def evaluation_from(self, out, t, a, ad, d1, d2, kind):
        """Return the ``Evaluation`` of a result array of the compiled kernel."""
        (dd1, dd2, k1, k2, r2, s1, e, force, moment, c1, c2, phi_new, a_new, residual17,
         residual18, rate_free, ok) = out[:kernel.SCALARS].tolist()
        if not ok:
            raise np.linalg.LinAlgError('eq. (31): singular mass matrix')
        m = self.modes.count
        add = out[kernel.SCALARS:kernel.SCALARS + m]
        modal = out[kernel.SCALARS + m:kernel.SCALARS + 2 * m]
        omega_tt = out[kernel.SCALARS + 2 * m:out.size - m * m]
        wet_mass = out[out.size - m * m:].reshape(m, m)
        if kind == KUTTA:
            dd1 = rate_free = None
        else:
            phi_new = a_new = None
        return Evaluation(t, a, ad, add, d1, d2, dd1, dd2, k1, k2, r2, s1, e, force, moment,
                          modal, c1, c2, phi_new, a_new, residual17, residual18, omega_tt, kind,
                          rate_free, wet_mass)

    def prescribed_loads(self, t, a, ad, add, d1, d2, dd1, dd2, wx, wphi):
        """Pressure loads for a prescribed motion (``a''``, ``d1'``, ``d2'`` given).

        Used to verify eq. (15) independently of the contact-point conditions: ``K(d1)`` and
        ``K(d2)`` from eq. (14) with the given wake, the singular coefficients
        ``d1' K(d1) / (pi delta)`` and ``d2' K(d2) / (pi delta)`` and the regular part from
        ``omega_tt``.

        Returns
        -------
        dict
            ``force`` (``int p dx``), ``modal`` (``int p psi_k``), ``k1``, ``k2``, ``c1``,
            ``c2`` and ``omega_tt`` at the nodes.
        """
        quad = self.quad
        delta = d2 - d1
        r = 0.5 * delta
        rule = self.rule_for(r)
        _x, p0, _p1, _p2, _omega, _omega_x, omega_t, omega_tt0 = self.plate_functions(
            t, a, ad, d1, d2)
        tau, base_minus, base_plus, gap = quad.prepare(wx, d1, d2)
        root_gap = np.sqrt(gap)
        k1 = -(quad.hat(tau, base_minus * root_gap) @ wphi) + r * (rule.w_minus @ omega_t)
        k2 = -(quad.hat(tau, base_plus / root_gap) @ wphi) - r * (rule.w_plus @ omega_t)
        c1 = dd1 * k1 / (math.pi * delta)
        c2 = dd2 * k2 / (math.pi * delta)
        omega_tt = omega_tt0 + p0 @ add
        p_reg = r * (rule.pressure_operator @ omega_tt)
        density = r * (c2 * rule.w_plus + c1 * rule.w_minus + rule.w_root * p_reg)
        modal = p0.T @ density
        return {'force': modal[0], 'modal': modal, 'k1': k1, 'k2': k2, 'c1': c1, 'c2': c2,
                'omega_tt': omega_tt}

    def added_mass(self, t, d1, d2):
        """Return the added-mass matrix ``M_add`` of eq. (31) for the wetted interval."""
        r = 0.5 * (d2 - d1)
        rule = self.rule_for(r)
        x = 0.5 * (d1 + d2) + r * rule.y
        p0 = self.modes.values(x - t, derivatives=0)[0]
        weighted = (r * r) * (rule.w_root[:, None] * p0)
        return -(weighted.T @ (rule.pressure_operator @ p0))

    def pressure(self, ev, x):
        """Pressure of eq. (15) at points ``x`` in ``(d1, d2)`` for an evaluation ``ev``."""
        x = np.asarray(x, dtype=float)
        d1, d2 = ev.d1, ev.d2
        r = 0.5 * (d2 - d1)
        y = (x - 0.5 * (d1 + d2)) / r
        with np.errstate(divide='ignore', invalid='ignore'):
            singular = ev.c2 * np.sqrt((x - d1) / (d2 - x))
            if ev.c1:
                singular = singular + ev.c1 * np.sqrt((d2 - x) / (x - d1))
        return singular + self.rule_of(ev.omega_tt).regular_pressure_at(ev.omega_tt, r, y)
