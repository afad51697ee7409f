"""What the plate transmits to its carrier, the support reactions and the energy balance.

``docs/supported_plate.md`` derives each of these; all are nondimensional here (forces in
``eps rho_F U^2 L`` per span, moments in ``eps rho_F U^2 L^2``, energies in ``eps^2 rho_F
U^2 L^2``) and turned into SI by ``Solution``.

* The load on the plate per length, ``q = p - mu zeta_tt - mu kappa`` (pressure, the plate's
  own inertia and weight), is what the carrier takes: ``F_T = int q ds = f_0 - mu (G a'')_0 -
  mu kappa`` and, about the trailing edge, ``M_T = int s q ds = (F_T + Q_1 / sqrt(3)) / 2``
  with ``Q_1 = f_1 - mu (G a'')_1`` (``s = (1 + psi_1 / sqrt(3)) / 2``).
* The bending moment ``m = theta zeta''`` at the supports is a modal sum; the shear ``v =
  theta zeta'''`` there follows from equilibrium (a modal sum of ``zeta'''`` converges
  badly): ``v(0) = m(1) - m(0) - F_T + M_T``, ``v(1) = v(0) + F_T``. The supports receive
  ``-v(0)`` and ``v(1)`` (positive upward), ``F_T`` in all.
* Energy: kinetic ``a'^T M a' / 2`` (``M = mu G`` plus the carrier's), strain ``theta sum
  lambda_k^4 a_k^2 / 2``, potential of the weight ``g . a``; the pressure's power ``a'^T f``
  and, with prescribed motion, the carrier's ``sum_r a_r' Q_r`` on the rigid coordinates.
  Their balance closes to the error of the time integration.
"""

import numpy as np

from plate_impact_ros.solver.modes import SQRT3


def modal_forces(model, a, a_ddot, force, moment):
    """Return the modal forces ``f_k = int p psi_k`` of every sample, (n, M).

    Rows solved by eq. (31) satisfy ``f = M a'' + theta Lambda^4 a + g`` exactly (the mass
    system is that equation); the prescribed rigid rows come from the force ``f_0`` and the
    moment about the trailing edge, ``f_1 = sqrt(3) (2 moment - f_0)``.
    """
    f = a_ddot @ model.mass.T + a * model.stiffness + model.gravity
    if model.first:
        f[:, 0] = force
        f[:, 1] = SQRT3 * (2.0 * moment - force)
    return f


def transmitted(model, a_ddot, force, moment):
    """Return ``(F_T, M_T)``: what the plate transmits to its carrier.

    The force and the moment about the trailing edge of the pressure minus the plate's own
    inertia and weight.
    """
    inertia = a_ddot @ (model.mu * model.modes.gram[:2]).T        # mu (G a'')_0, _1
    f1 = SQRT3 * (2.0 * moment - force)
    load = force - inertia[:, 0] - model.gravity[0]
    second = f1 - inertia[:, 1] - model.gravity[1]
    return load, 0.5 * (load + second / SQRT3)


def transmitted_si(load, moment, groups):
    """Return what the carrier receives per span [N/m, N m/m] from ``transmitted``."""
    return load * groups['force_scale'], moment * groups['moment_scale']


def support_moments(model, a):
    """Return the bending moments ``m = theta zeta''`` at the supports ``s = 0, 1``.

    The modal sums ``theta sum_k a_k psi_k''`` at the ends, shape ``a.shape[:-1] + (2,)``: of
    samples (n, M), or of any leading shape (the peak searches' intervals and times).
    """
    ends = model.modes.values(np.array([0.0, 1.0]))[2]              # psi_k'' at the ends
    return model.theta * (a @ ends.T)


def support_reactions(model, a, load, moment_t):
    """Return ``(m, shear)`` at the supports ``s = 0, 1``, each (n, 2).

    The bending moments ``theta zeta''`` (``support_moments``) and the forces the supports
    receive (positive upward), by equilibrium.
    """
    m = support_moments(model, a)
    v0 = m[:, 1] - m[:, 0] - load + moment_t
    return m, np.column_stack([-v0, v0 + load])


def energy(model, t, a, a_dot, a_ddot, f):
    """Return the energy balance as series: works, energies and the residual, each (n,).

    ``pressure_work`` and ``carrier_work`` integrate ``a'^T f`` and the carrier's power
    ``sum_r a_r' Q_r`` (prescribed rows ``r``: ``Q = (M a'')_r + g_r - f_r``, the generalised
    force that holds the rigid motion) by the trapezoidal rule; ``residual = kinetic + strain
    + potential - (their initial sum) - pressure_work - carrier_work``.
    """
    kinetic = 0.5 * ((a_dot @ model.mass) * a_dot).sum(axis=1)
    strain = 0.5 * ((a * a) @ model.stiffness)
    potential = a @ model.gravity
    power = (a_dot * f).sum(axis=1)
    first = model.first
    held = a_ddot @ model.mass[:first].T + model.gravity[:first] - f[:, :first]
    carrier_power = (a_dot[:, :first] * held).sum(axis=1)
    pressure_work = _trapezoid(t, power)
    carrier_work = _trapezoid(t, carrier_power)
    stored = kinetic + strain + potential
    residual = stored - stored[:1] - pressure_work - carrier_work     # empty without samples
    return {'kinetic_energy': kinetic, 'strain_energy': strain,
            'potential_energy': potential, 'pressure_work': pressure_work,
            'carrier_work': carrier_work, 'energy_residual': residual}


def _trapezoid(t, y):
    out = np.zeros_like(t)
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
    return out
