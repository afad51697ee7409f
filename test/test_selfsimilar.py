"""Self-similar rigid plate (model.md Stage 2): closed form vs table and vs nested quadrature."""

import math

import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from plate_impact_ros.solver import self_similar

# model.md reference table: chi, c, B, a, K(d2)/t, P, F/t, E sqrt(t), M_te/t^2
TABLE = [
    (0.0, 1.1375056249, -0.1657963578, 0.3015296576, 0.3536565924, 0.9312471876,
     0.2011431816, -1.2556677682, 0.0207437392),
    (0.25, 1.5416005996, -0.5764313900, 0.8490918942, 1.4314083739, 1.2968997751,
     1.1033300038, -0.8811236355, 0.4481731437),
    (0.5, 1.8932960254, -0.9569642815, 1.2366554021, 2.6335100824, 1.7766759936,
     2.4930070860, -0.9398975937, 1.6702449910),
    (1.0, 2.5750185370, -1.7962064916, 1.9444295920, 5.7646963632, 3.0000000000,
     7.4220999979, -1.1952215757, 8.7674588103),
    (2.0, 3.9189516960, -3.8175892423, 3.3699975926, 15.1148607023, 6.4594758480,
     29.6172044925, -1.8904005240, 64.8383919643),
    (4.0, 6.5921922760, -9.0243100568, 6.5655637456, 46.3403102470, 17.3882884141,
     152.7421176398, -3.6765103402, 640.6224678688),
    (1.7188733854, 3.5421770595, -3.2054992537, 2.9601772201, 12.0659302046, 5.3514984853,
     21.3698305863, -1.6781953504, 40.7444198117),
    (2.5001794697, 4.5883631090, -4.9847912292, 4.1219935052, 21.3553089808, 8.6919532722,
     48.9929559543, -2.2942418397, 131.8533868106),
]


@pytest.mark.parametrize('row', TABLE, ids=lambda row: f'chi={row[0]}')
def test_closed_form_matches_reference_table(row):
    chi, *expected = row
    result = self_similar(chi)
    got = [result.c, result.B, result.a, result.k2_per_t, result.pressure_coefficient,
           result.force_per_t, result.e_sqrt_t, result.moment_per_t2]
    for value, reference in zip(got, expected):
        # the table has 10 decimals: 6e-11 absolute plus rounding of the chi column (1e-10)
        assert abs(value - reference) <= 2e-9 * max(1.0, abs(reference))


def _nested_quadrature(chi):
    """Independent evaluation of eqs. (17)-(19) at t = 1 with QUADPACK algebraic weights.

    omega = x - (1+chi) t, omega_t = -(1+chi); at t = 1: X = x, wake 0 < X < 1, plate
    1 < X < c. (19) gives B, (17) - t (19) gives a, (18) is the scalar equation for c.
    """
    def integrals(c):
        # int_0^1 sqrt((c-X)/(1-X)) f dX: weight (1-X)^{-1/2}
        def wake_plus(f):
            return quad(lambda x: math.sqrt(c - x) * f(x), 0.0, 1.0, weight='alg',
                        wvar=(0.0, -0.5), epsabs=1e-14, epsrel=1e-13)[0]

        def wake_minus(f):
            return quad(lambda x: f(x) / math.sqrt(c - x), 0.0, 1.0, weight='alg',
                        wvar=(0.0, 0.5), epsabs=1e-14, epsrel=1e-13)[0]

        def plate_minus(f):   # int_1^c sqrt((c-X)/(X-1)) f
            return quad(f, 1.0, c, weight='alg', wvar=(-0.5, 0.5), epsabs=1e-14,
                        epsrel=1e-13)[0]

        def plate_plus(f):    # int_1^c sqrt((X-1)/(c-X)) f
            return quad(f, 1.0, c, weight='alg', wvar=(0.5, -0.5), epsabs=1e-14,
                        epsrel=1e-13)[0]

        big_b = plate_minus(lambda x: -(1.0 + chi)) / wake_plus(lambda x: 1.0)
        a = plate_minus(lambda x: x) / wake_plus(lambda x: x)
        residual18 = wake_minus(lambda x: big_b + a * x) + plate_plus(
            lambda x: x - (1.0 + chi))
        return big_b, a, residual18, plate_plus

    c = brentq(lambda cc: integrals(cc)[2], 1.0 + 1e-6, 50.0, xtol=1e-13)
    big_b, a, _res, plate_plus = integrals(c)
    # K(d2)/t = -int_0^1 sqrt((1-X)/(c-X)) B - int_1^c sqrt((X-1)/(c-X)) omega_t
    wake = quad(lambda x: big_b / math.sqrt(c - x), 0.0, 1.0, weight='alg', wvar=(0.0, 0.5),
                epsabs=1e-14)[0]
    k2 = -wake + (1.0 + chi) * plate_plus(lambda x: 1.0)
    coefficient = c * k2 / (math.pi * (c - 1.0))
    force = coefficient * plate_plus(lambda x: 1.0)     # int_1^c P sqrt((X-1)/(c-X)) dX
    return c, big_b, a, force


@pytest.mark.parametrize('chi', [0.0, 0.5, 1.7188733854, 4.0])
def test_closed_form_matches_nested_quadrature(chi):
    c, big_b, a, force = _nested_quadrature(chi)
    result = self_similar(chi)
    # QUADPACK at epsrel 1e-13 and brentq xtol 1e-13: agreement to 1e-9 is conservative
    assert abs(result.c - c) < 1e-9
    assert abs(result.B - big_b) < 1e-9 * max(1.0, abs(big_b))
    assert abs(result.a - a) < 1e-9 * max(1.0, abs(a))
    assert abs(result.force_per_t - force) < 1e-8 * force


def test_pressure_coefficient_identity_and_validity():
    # c2 = ((chi-1) c + 3 (chi+1))/2 (model.md): P = 3 exactly at chi = 1
    assert abs(self_similar(1.0).pressure_coefficient - 3.0) < 1e-12
    result = self_similar(1.7188733854)
    assert abs(result.valid_until - 1.0 / (result.c - 1.0)) < 1e-15
    with pytest.raises(ValueError, match='chi'):
        self_similar(-1.0)
