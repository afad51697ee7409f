"""Hydrodynamics (eqs. 13-21, 30-31) at generic states against independent quadrature."""

import math

import numpy as np
import pytest
from scipy.integrate import quad, quad_vec

from plate_impact_ros.solver.hydro import HydroModel, KUTTA, REAR
from plate_impact_ros.solver.wake import WakeQuadrature

T0 = 0.3
MODES = 4
# a generic (non-physical) motion: a(t) = A0 + A1 t + A2 t^2 + A3 t^3
COEF = np.array([[0.4, 0.28, 0.03, -0.02],
                 [-1.1, 0.2, 0.05, 0.04],
                 [0.6, -0.5, 0.3, 0.1],
                 [-0.4, 0.3, -0.2, 0.05]])


def motion(t):
    powers = np.array([1.0, t, t * t, t ** 3])
    d_powers = np.array([0.0, 1.0, 2 * t, 3 * t * t])
    dd_powers = np.array([0.0, 0.0, 2.0, 6 * t])
    return powers @ COEF, d_powers @ COEF, dd_powers @ COEF


def d1_of(t):
    return 0.2 + 0.6 * t + 0.1 * t * t, 0.6 + 0.2 * t


def d2_of(t):
    return 0.45 + 1.3 * t, 1.3


def phibar_x(x):          # linear: represented exactly by the wake spline
    return -1.1 + 0.5 * x


def phibar(x):
    return -1.1 * x + 0.25 * x * x


@pytest.fixture(scope='module')
def model():
    return HydroModel(0.16, 0.23552, 0.28, MODES, nodes=48, wake_points=8)


def wake_nodes(d1):
    x = np.append(np.linspace(0.0, d1, 23)[:-1] ** 1.3 / d1 ** 0.3, d1)
    return x, phibar_x(x)


def k_function(model, t):
    """K(x) of eq. (14) by QUADPACK, as a function of phi with x = m + r cos(phi).

    Plate part: xi = m + r cos(psi) turns PV int G omega_t / (xi - x) into
    r PV int_0^pi sin^2(psi) omega_t / (cos psi - cos phi) d psi, computed with the Cauchy
    weight in psi (smooth numerator). Wake part: xi = d1 - v^2 removes the end singularity.
    """
    a, ad, _add = motion(t)
    d1, d2 = d1_of(t)[0], d2_of(t)[0]
    m, r = 0.5 * (d1 + d2), 0.5 * (d2 - d1)

    def omega_t(x):
        p0, p1 = model.modes.values(np.array([x - t]), derivatives=1)
        return float(p0[0] @ ad - p1[0] @ a)

    def k_of(phi):
        x = m + r * math.cos(phi)

        def numerator(psi):
            gap = psi - phi
            ratio = (gap / (math.cos(psi) - math.cos(phi)) if abs(gap) > 1e-9
                     else -1.0 / math.sin(phi))
            return r * math.sin(psi) ** 2 * omega_t(m + r * math.cos(psi)) * ratio

        plate = quad(numerator, 0.0, math.pi, weight='cauchy', wvar=phi,
                     epsabs=1e-13, epsrel=1e-12, limit=200)[0]
        wake = quad(lambda v: 2.0 * v * v * math.sqrt(d2 - d1 + v * v)
                    * phibar_x(d1 - v * v) / (d1 - v * v - x), 0.0, math.sqrt(d1),
                    epsabs=1e-13, epsrel=1e-12, limit=200)[0]
        return wake + plate

    return k_of, m, r


def potential_integrals(model, t):
    """(int phi dx, int phi x dx, phi(d2)) over the wetted part from eqs. (13)-(14)."""
    d1 = d1_of(t)[0]
    d2 = d2_of(t)[0]
    k_of, m, r = k_function(model, t)

    def integrand(phi):
        x = m + r * math.cos(phi)
        return k_of(phi) / math.pi * np.array([1.0, x - d1, 0.5 * (x * x - d1 * d1)])

    jump, first_part, second_part = quad_vec(integrand, 0.0, math.pi, epsabs=1e-12,
                                             epsrel=1e-11)[0]
    phi_d2 = phibar(d1) + jump
    # int phi g = phi(d2) Gint(d2) - int phi_x Gint, Gint(x) = int_{d1}^x g
    first = phi_d2 * (d2 - d1) - first_part
    second = phi_d2 * 0.5 * (d2 ** 2 - d1 ** 2) - second_part
    return first, second, phi_d2


def solver_loads(model, t):
    a, ad, add = motion(t)
    (d1, dd1), (d2, dd2) = d1_of(t), d2_of(t)
    x, phi = wake_nodes(d1)
    return model.prescribed_loads(t, a, ad, add, d1, d2, dd1, dd2, x, phi)


def test_force_identity_at_generic_state(model):
    """F = int p dx (eq. 15) equals -d/dt int phi dx - d1' phibar(d1) (model.md 1.7)."""
    h = 2e-3
    stencil = [(-2, 1.0 / 12), (-1, -8.0 / 12), (1, 8.0 / 12), (2, -1.0 / 12)]
    values = {k: potential_integrals(model, T0 + k * h) for k, _w in stencil}
    d_first = sum(w * values[k][0] for k, w in stencil) / h
    d_second = sum(w * values[k][1] for k, w in stencil) / h
    d1, dd1 = d1_of(T0)
    force_identity = -d_first - dd1 * phibar(d1)
    moment_identity = -d_second - dd1 * phibar(d1) * d1        # int p x dx
    loads = solver_loads(model, T0)
    force = loads['force']
    moment_origin = 0.5 * (loads['modal'][1] / math.sqrt(3.0) + force) + T0 * force
    # 4th-order FD with h = 2e-3 (error ~ h^4 d5/dt5 ~ 1e-10) and QUADPACK at 1e-11:
    # the two routes agree to 1e-7 relative or better; a sign or factor error is O(1).
    assert abs(force - force_identity) < 1e-7 * max(1.0, abs(force))
    assert abs(moment_origin - moment_identity) < 1e-7 * max(1.0, abs(moment_origin))
    assert abs(force) > 0.1        # a non-trivial state


def test_zero_circulation(model):
    # phi(d2) = phibar(d1) + int phi_x = 0 holds for the solution with h -> 0 (model.md 1.2)
    assert abs(potential_integrals(model, T0)[2]) < 1e-9


def test_pressure_pointwise_against_time_derivative_of_potential(model):
    """p(x) of eq. (15) equals -phi_t at fixed x (phi from eqs. 13-14 by quadrature)."""
    loads = solver_loads(model, T0)

    def phi_at(x, t):
        k_of, m, r = k_function(model, t)
        angle = math.acos((x - m) / r)
        # phi(x) = phibar(d1) + int_{d1}^x K / (pi G) dxi, dxi / G = -d(angle)
        return phibar(d1_of(t)[0]) + quad(k_of, angle, math.pi, epsabs=1e-12,
                                          epsrel=1e-11, limit=200)[0] / math.pi

    h = 2e-3
    d1, d2 = d1_of(T0)[0], d2_of(T0)[0]
    r = 0.5 * (d2 - d1)
    rule = model.rule_of(loads['omega_tt'])
    for x in (d1 + 0.3 * (d2 - d1), d1 + 0.7 * (d2 - d1)):
        phi_t = (phi_at(x, T0 - 2 * h) - 8 * phi_at(x, T0 - h) + 8 * phi_at(x, T0 + h)
                 - phi_at(x, T0 + 2 * h)) / (12 * h)
        y = (x - 0.5 * (d1 + d2)) / r
        p = (loads['c2'] * math.sqrt((x - d1) / (d2 - x))
             + loads['c1'] * math.sqrt((d2 - x) / (x - d1))
             + rule.regular_pressure_at(loads['omega_tt'], r, np.array([y]))[0])
        # FD error ~ 1e-9, quadrature noise / h ~ 1e-8: 1e-6 absolute on p = O(1)
        assert abs(p + phi_t) < 1e-6 * max(1.0, abs(p))


def test_e_formula_matches_pressure_near_separation(model):
    """Eq. (21), corrected sign: p = -2 E (x - d1)^{1/2} + O((x - d1)^{3/2}) with K(d1)=0."""
    a, ad, _add = motion(T0)
    d1, d2 = d1_of(T0)[0], d2_of(T0)[0]
    x, phi = wake_nodes(d1)
    big_a = 0.3 * x
    ev = model.evaluate(T0, a, ad, d1, d2, x, phi.copy(), big_a.copy(), KUTTA)
    gaps = np.array([1e-6, 2e-6])
    p = model.pressure(ev, d1 + gaps)
    ratio = p / np.sqrt(gaps)
    extrapolated = 2 * ratio[0] - ratio[1]          # removes the O(gap) term
    assert abs(extrapolated + 2.0 * ev.e) < 1e-6 * max(1.0, abs(ev.e))
    # the Kutta node makes K(d1) = 0: the evaluated K from the same weights vanishes
    check = model.evaluate(T0, a, ad, d1, d2, x, ev_phi(x, phi, ev), big_a, REAR)
    assert abs(check.k1) < 1e-12


def ev_phi(x, phi, ev):
    out = phi.copy()
    out[-1] = ev.phi_new
    return out


def test_added_mass_matrix(model):
    d1, d2 = 0.35, 0.9
    m_add = model.added_mass(0.3, d1, d2)
    r = 0.5 * (d2 - d1)
    assert abs(m_add[0, 0] - math.pi * r * r / 2.0) < 1e-13
    # symmetric (exact operator is self-adjoint; the quadrature keeps it to rounding)
    assert np.abs(m_add - m_add.T).max() < 1e-12 * np.abs(m_add).max()
    assert np.linalg.eigvalsh(0.5 * (m_add + m_add.T)).min() > -1e-13


def test_contact_point_derivatives_against_finite_differences(model):
    """R2 = dR/dd2 and S1 = dS/dd1 (model.md 1.5) vs central differences of (18), (17)."""
    a, ad, _add = motion(T0)
    d1, d2 = d1_of(T0)[0], d2_of(T0)[0]
    x = np.linspace(0.0, 0.5, 26)       # frozen spline beyond d1, truncated at d1
    phi = -1.1 + 0.5 * x + 0.3 * np.cos(3 * x)
    big_a = 0.2 * x + 0.1 * np.sin(4 * x)

    def rear(d1_value, d2_value):
        keep = x < d1_value
        xs = np.append(x[keep], d1_value)
        return model.evaluate(T0, a, ad, d1_value, d2_value, xs,
                              np.append(phi[keep], np.interp(d1_value, x, phi)),
                              np.append(big_a[keep], np.interp(d1_value, x, big_a)), REAR)

    h = 1e-5
    base = rear(d1, d2)
    fd_r2 = (rear(d1, d2 + h).residual18 - rear(d1, d2 - h).residual18) / (2 * h)
    fd_s1 = (rear(d1 + h, d2).residual17 - rear(d1 - h, d2).residual17) / (2 * h)
    # central differences: error ~ h^2 ~ 1e-10 times third derivatives; rounding 1e-16/h
    assert abs(fd_r2 - base.r2) < 1e-7 * max(1.0, abs(base.r2))
    assert abs(fd_s1 - base.s1) < 1e-7 * max(1.0, abs(base.s1))


@pytest.mark.parametrize('a_exp, b_exp', [(-0.5, 0.5), (0.5, -0.5), (0.5, -1.5), (-0.5, -0.5)])
def test_wake_hat_weights_against_quadpack(a_exp, b_exp):
    d1, d2 = 0.37, 0.81
    x = np.array([0.0, 0.05, 0.12, 0.2, 0.29, 0.33, 0.36, 0.37])
    f = -1.1 + 0.5 * x + 0.3 * np.cos(3 * x)
    quad_rule = WakeQuadrature(8)
    tau, base_minus, base_plus, gap = quad_rule.prepare(x, d1, d2)
    base = base_minus if a_exp < 0 else base_plus
    weights = quad_rule.hat(tau, base * gap ** b_exp)
    got = weights @ f
    reference = 0.0
    for j in range(len(x) - 1):
        def spline(xi, j=j):
            return np.interp(xi, x, f) * (d2 - xi) ** b_exp
        if j == len(x) - 2:     # the segment ending at d1 carries the end singularity
            reference += quad(spline, x[j], x[j + 1], weight='alg', wvar=(0.0, a_exp),
                              epsabs=1e-15, epsrel=1e-13)[0]
        else:
            reference += quad(lambda xi: spline(xi) * (d1 - xi) ** a_exp, x[j], x[j + 1],
                              epsabs=1e-15, epsrel=1e-13)[0]
    # 8-point Gauss in v = sqrt(d1 - xi) on each segment: exact to ~1e-14 relative
    assert abs(got - reference) < 1e-12 * abs(reference)
