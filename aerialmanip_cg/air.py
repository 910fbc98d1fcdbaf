"""The air as a velocity field: a mean wind, Dryden turbulence and discrete gusts (docs/air.md).

Dryden turbulence, MIL-F-8785C and MIL-HDBK-1797, with Taylor's frozen-turbulence hypothesis at
the mean speed V: the components along the mean wind (u), across it, horizontal (v), and vertical
(w) have the one-sided spectra, omega in rad/s, each integrating to sigma^2 over [0, inf):

    Phi_u(omega) = su^2 (2 Lu / (pi V)) / (1 + (Lu omega / V)^2)
    Phi_v(omega) = sv^2 (Lv / (pi V)) (1 + 3 (Lv omega / V)^2) / (1 + (Lv omega / V)^2)^2,  Phi_w alike.

Each is the output of a forming filter driven by unit white noise: u an Ornstein-Uhlenbeck
process with time constant tau = Lu / V; v and w the filter sigma sqrt(tau) (1 + sqrt(3) tau s) /
(1 + tau s)^2. They are discretized exactly on the step h: the state's transition e^(A h) and the
covariance of what the noise adds over a step, P - e^(A h) P e^(A^T h), P the stationary
covariance, so the samples have the continuous process's covariance at every lag kh, whatever h.

The low-altitude intensities and scales (10 ft <= h <= 1000 ft, h the altitude in feet):
    sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4,
    L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2 (ft),
with W20, the wind speed at 20 ft, 15, 30 and 45 knots for light, moderate and severe turbulence.
(MIL-HDBK-1797 writes the same spectra with half these L_v and L_w and 2 L_v, 2 L_w in them.)

A run's air (rows): the air's velocity at the vehicle at each step, held over the step by the
driver (the forming filters are discretized on that step, so the held samples are exact).

A discrete gust (MIL-F-8785C's 1-cosine) of amplitude A and duration d from t0, horizontal along
its direction: A / 2 (1 - cos(2 pi (t - t0) / d)) for t0 <= t <= t0 + d, zero elsewhere.
"""

import math
from dataclasses import dataclass

import numpy as np

from aerialmanip_cg import _core

FOOT = 0.3048  # m
KNOT = 1852.0 / 3600.0  # m/s
W20_KNOTS = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
SEVERITY_W20 = {name: knots * KNOT for name, knots in W20_KNOTS.items()}  # m/s
LOW_ALTITUDE_FT = (10.0, 1000.0)
LOW_ALTITUDE_M = (LOW_ALTITUDE_FT[0] * FOOT, LOW_ALTITUDE_FT[1] * FOOT)


def low_altitude(w20: float, altitude: float) -> tuple[np.ndarray, np.ndarray]:
    """(sigma [su, sv, sw] in m/s, length [Lu, Lv, Lw] in m) of MIL-HDBK-1797's low-altitude model
    at altitude (m) for the wind speed w20 (m/s) at 20 ft (SEVERITY_W20 names three); ValueError
    outside its range of altitudes."""
    h = altitude / FOOT
    lo, hi = LOW_ALTITUDE_M
    if not lo <= altitude <= hi:
        raise ValueError(f"altitude {altitude:g} m is outside the low-altitude model's {lo:.2f} m to {hi:.1f} m")
    sigma_w = 0.1 * w20
    scale = 0.177 + 0.000823 * h
    sigma_h = sigma_w / scale**0.4
    length_h = h / scale**1.2 * FOOT
    return np.array([sigma_h, sigma_h, sigma_w]), np.array([length_h, length_h, h * FOOT])


@dataclass(frozen=True)
class FormingFilter:
    """One component's exact discrete forming filter: x_{k+1} = F x_k + G e_k (e_k standard normal,
    G G^T the step's noise covariance), the velocity c . x_k; x_0 drawn from the stationary law."""

    F: np.ndarray
    G: np.ndarray
    c: np.ndarray
    P: np.ndarray  # the stationary covariance of x

    @staticmethod
    def longitudinal(sigma: float, length: float, speed: float, h: float) -> "FormingFilter":
        """Phi_u: the Ornstein-Uhlenbeck process of variance sigma^2 and time constant L / V."""
        a = math.exp(-h * speed / length)
        P = np.array([[sigma**2]])
        return FormingFilter(np.array([[a]]), np.array([[sigma * math.sqrt(1.0 - a * a)]]), np.array([1.0]), P)

    @staticmethod
    def transverse(sigma: float, length: float, speed: float, h: float) -> "FormingFilter":
        """Phi_v (and Phi_w): sigma sqrt(tau) (1 + sqrt(3) tau s) / (1 + tau s)^2 on unit white noise,
        tau = L / V, in the state (x, x') of (tau s + 1)^2 x = noise: x' = A x + B noise with
        A = [[0, 1], [-a^2, -2 a]], B = (0, b), a = 1/tau, b = 1/tau^2. Its stationary covariance,
        from A P + P A^T + B B^T = 0, is P = diag(b^2 / (4 a^3), b^2 / (4 a)); e^(A h) of the
        double pole -a is e^(-a h) [[1 + a h, h], [-a^2 h, 1 - a h]]. All in closed form: a
        verdict builds these once a run."""
        tau = length / speed
        a, b = 1.0 / tau, 1.0 / tau**2
        P = np.diag([b * b / (4 * a**3), b * b / (4 * a)])
        r = h / tau
        F = math.exp(-r) * np.array([[1.0 + r, h], [-r / tau, 1.0 - r]])
        Q = P - F @ P @ F.T
        # The Cholesky factor of the 2 x 2 Q, written out (Q's last digits may make it semidefinite).
        g11 = math.sqrt(max(Q[0, 0], 0.0))
        g21 = Q[1, 0] / g11 if g11 > 0 else 0.0
        G = np.array([[g11, 0.0], [g21, math.sqrt(max(Q[1, 1] - g21 * g21, 0.0))]])
        c = sigma * math.sqrt(tau) * np.array([1.0, math.sqrt(3.0) * tau])
        return FormingFilter(F, G, c, P)

    def stationary_state(self, z: np.ndarray) -> np.ndarray:
        """A state of the stationary law from standard normal z (P is diagonal)."""
        return np.sqrt(np.diag(self.P)) * z


def _block_diagonal(blocks: list[np.ndarray]) -> np.ndarray:
    n = sum(b.shape[0] for b in blocks)
    out, k = np.zeros((n, n)), 0
    for b in blocks:
        out[k : k + b.shape[0], k : k + b.shape[0]] = b
        k += b.shape[0]
    return out


def forming_filters(sigma: np.ndarray, length: np.ndarray, speed: float, h: float) -> list[FormingFilter]:
    """The filters of u, v and w on the step h; ValueError when the mean speed is not positive or a
    filter is not finite (a scale so small or an intensity so large that its numbers overflow)."""
    if not speed > 0:
        raise ValueError(f"Dryden turbulence needs a positive mean speed (Taylor's hypothesis), got {speed!r}")
    forms = (FormingFilter.longitudinal, FormingFilter.transverse, FormingFilter.transverse)
    with np.errstate(all="ignore"):
        filters = [form(sigma[k], length[k], speed, h) for k, form in enumerate(forms)]
    for name, f in zip("uvw", filters, strict=True):
        if not all(np.all(np.isfinite(m)) for m in (f.F, f.G, f.c, f.P)):
            raise ValueError(
                f"the {name} component's forming filter is not finite (sigma {sigma['uvw'.index(name)]:g} m/s, "
                f"length {length['uvw'.index(name)]:g} m at {speed:g} m/s, step {h:g} s)"
            )
    return filters


def turbulence(
    sigma: np.ndarray, length: np.ndarray, speed: float, direction: float, h: float, n: int, rng: np.random.Generator
) -> np.ndarray:
    """(n, 3) turbulence velocities (m/s, inertial frame, z up), one row every h: u along the mean
    wind's direction (rad, the direction the air moves toward), v across it, horizontal, w vertical.
    The three forming filters run as one system of five states; a component of zero sigma is zero.
    One standard normal row a step for the five, after one for the initial states: a longer run of
    the same seed extends a shorter one's air."""
    filters = forming_filters(sigma, length, speed, h)
    start = rng.standard_normal(5)
    noise = rng.standard_normal((n, 5))
    x, column = np.empty(5), 0
    for f in filters:
        m = len(f.c)
        x[column : column + m] = f.stationary_state(start[column : column + m])
        column += m
    states = np.empty((n, 5))
    F, G = _block_diagonal([f.F for f in filters]), _block_diagonal([f.G for f in filters])
    _core.linear_recursion(F, G, x, noise, states)
    # The outputs (u, v, w) of the states, turned from the mean wind's axes into the inertial ones.
    c, s = math.cos(direction), math.sin(direction)
    turn = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    output = np.zeros((5, 3))
    output[0, 0], output[1:3, 1], output[3:5, 2] = filters[0].c[0], filters[1].c, filters[2].c
    return states @ (output @ turn)


def horizontal(speed: float, direction: float) -> np.ndarray:
    """The horizontal velocity of a speed along a direction (rad from x toward y)."""
    return np.array([speed * math.cos(direction), speed * math.sin(direction), 0.0])


@dataclass(frozen=True)
class Gust:
    """A 1-cosine gust: start (s), duration (s), amplitude (m/s), horizontal direction (rad)."""

    start: float
    duration: float
    amplitude: float
    direction: float

    def at(self, t: np.ndarray) -> np.ndarray:
        """The gust's air velocity (m/s, inertial) at the increasing times t, (len(t), 3)."""
        out = np.zeros((np.size(t), 3))
        self.add_to(out, np.asarray(t, dtype=float))
        return out

    def add_to(self, air: np.ndarray, t: np.ndarray) -> None:
        """air (a row per time of the increasing t) plus the gust, computed over its interval only."""
        first = np.searchsorted(t, self.start, side="left")
        last = np.searchsorted(t, self.start + self.duration, side="right")
        phase = (t[first:last] - self.start) / self.duration
        speed = self.amplitude / 2.0 * (1.0 - np.cos(2.0 * np.pi * phase))
        air[first:last] += speed[:, None] * horizontal(1.0, self.direction)


def rows(
    mean_speed: float,
    mean_direction: float,
    turbulence_scales: tuple[np.ndarray, np.ndarray] | None,
    gusts: "tuple[Gust, ...]",
    h: float,
    n: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """A run's air, (n, 3), m/s, inertial: row k at t = k h, the mean wind, the turbulence of
    (sigma, length) drawn from rng (none when None) and the gusts."""
    t = np.arange(n) * h
    air = np.repeat(horizontal(mean_speed, mean_direction)[None], n, axis=0)
    if turbulence_scales is not None:
        air += turbulence(*turbulence_scales, mean_speed, mean_direction, h, n, rng)
    for gust in gusts:
        gust.add_to(air, t)
    return air
