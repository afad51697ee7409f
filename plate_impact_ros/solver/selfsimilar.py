"""Self-similar rigid plate at constant velocity with ``d1 = t`` (model.md Stage 2).

``omega = x - (1 + chi) t``; with ``X = x / t``: ``d2 = c t``, ``phibar_x = B`` on the wake,
``A(x) = a x``. With ``delta = c - 1`` eqs. (19), (17) - t (19) and (18) become

    B P0 = -(1 + chi) (pi/2) delta,   a P1 = pi delta (1/2 + delta/8),
    B Q0 + a Q1 = -pi delta (3 delta/8 - chi/2),

    P0 = sqrt(c) + delta asinh(delta^-1/2),   Q0 = sqrt(c) - delta asinh(delta^-1/2),
    P1 = P0 - I,  Q1 = Q0 - I + delta Q0,
    I = (2 + delta) sqrt(c)/4 - (delta^2/8) ln((2 + delta + 2 sqrt(c))/delta),

which eliminate to the closed form ``chi(c) = [Lam (c-3) + 3 sqrt(c) (c-1)] / [Lam (c+3) -
sqrt(c) (c-3)]``, ``Lam = (c-1) asinh((c-1)^-1/2)``. Then ``K(d2) = t [-B Q0 + (1+chi) pi
delta / 2]``, the pressure ``p = P sqrt((X-1)/(c-X))`` with ``P = c K(d2) / (pi delta t) =
((chi-1) c + 3 (chi+1))/2``, the force ``F = (pi/2) delta P t``, ``E = -c (K(d2)/t) /
(2 pi delta^{3/2}) t^{-1/2}`` (eq. 21, corrected sign) and the moment about the trailing edge
``(3 pi/8) P delta^2 t^2``. Valid while ``c t < t + 1``.
"""

from dataclasses import asdict, dataclass
import math

from scipy.optimize import brentq


@dataclass(frozen=True)
class SelfSimilar:
    """The self-similar rigid solution for one ``chi`` (all per unit t where stated)."""

    chi: float
    c: float                     # d2 / t
    B: float                     # phibar_x on the wake
    a: float                     # A(x) = a x
    k2_per_t: float              # K(d2) / t
    pressure_coefficient: float  # P in p = P sqrt((x - t)/(c t - x))
    force_per_t: float           # F / t
    e_sqrt_t: float              # E(t) sqrt(t)
    moment_per_t2: float         # moment about the trailing edge / t^2
    valid_until: float           # t < 1 / (c - 1): wetted region inside the plate

    def to_dict(self):
        """JSON-ready dict."""
        return asdict(self)


def chi_of_c(c):
    """Return the closed form ``chi(c)`` (eliminating B and a from eqs. 17-19)."""
    lam = (c - 1.0) * math.asinh((c - 1.0) ** -0.5)
    root = math.sqrt(c)
    return (lam * (c - 3.0) + 3.0 * root * (c - 1.0)) / (lam * (c + 3.0) - root * (c - 3.0))


def _integrals(c):
    delta = c - 1.0
    root = math.sqrt(c)
    arc = math.asinh(delta ** -0.5)
    p0 = root + delta * arc
    q0 = root - delta * arc
    i = (2.0 + delta) * root / 4.0 - delta ** 2 / 8.0 * math.log(
        (2.0 + delta + 2.0 * root) / delta)
    return p0, q0, p0 - i, q0 - i + delta * q0


def self_similar(chi):
    """Solve the self-similar rigid impact for ``chi = V / (eps U) >= 0``.

    Parameters
    ----------
    chi : float
        Nondimensional vertical speed.

    Returns
    -------
    SelfSimilar
    """
    chi = float(chi)
    if not math.isfinite(chi) or chi < 0.0 or chi > 1e3:
        raise ValueError(f'chi = {chi}: valid range is [0, 1000]')
    # chi(c) increases from chi(1+) < 0 through 0 (c = 1.1375...) to infinity.
    low, high = 1.0 + 1e-9, 2.0
    while chi_of_c(high) < chi:
        high = 1.0 + 2.0 * (high - 1.0)
    c = brentq(lambda cc: chi_of_c(cc) - chi, low, high, xtol=1e-15, rtol=1e-15)
    delta = c - 1.0
    p0, q0, p1, q1 = _integrals(c)
    big_b = -(1.0 + chi) * (math.pi / 2.0) * delta / p0
    a = math.pi * delta * (0.5 + delta / 8.0) / p1
    k2 = -big_b * q0 + (1.0 + chi) * math.pi * delta / 2.0
    coefficient = c * k2 / (math.pi * delta)
    return SelfSimilar(
        chi=chi, c=c, B=big_b, a=a, k2_per_t=k2, pressure_coefficient=coefficient,
        force_per_t=0.5 * math.pi * delta * coefficient,
        e_sqrt_t=-c * k2 / (2.0 * math.pi * delta ** 1.5),
        moment_per_t2=3.0 * math.pi / 8.0 * coefficient * delta ** 2,
        valid_until=1.0 / delta)
