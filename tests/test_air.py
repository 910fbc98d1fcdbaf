"""The air of issue 34 against the standards: the generated turbulence's variance and power spectral
density (Welch) against the Dryden spectra of MIL-F-8785C written out here, the 1-cosine gust's
shape, and the low-altitude intensities and scales of MIL-HDBK-1797."""

import math

import numpy as np
import pytest
from scipy import signal

from aerialmanip_cg import air

V, H = 5.0, 0.05  # mean speed (m/s), sample step (s)
N = 2**19  # 26,214 s of turbulence


def phi_u(omega, sigma, length):
    return sigma**2 * (2 * length / (math.pi * V)) / (1 + (length * omega / V) ** 2)


def phi_v(omega, sigma, length):
    x = (length * omega / V) ** 2
    return sigma**2 * (length / (math.pi * V)) * (1 + 3 * x) / (1 + x) ** 2


@pytest.mark.parametrize("component, spectrum", [(0, phi_u), (1, phi_v), (2, phi_v)])
def test_the_turbulence_has_the_dryden_spectrum_and_variance(component, spectrum):
    """u, v and w of air.turbulence, with the mean wind along x, against MIL-F-8785C's spectra."""
    sigma, length = 1.3, 10.0  # tau = L / V = 2 s
    sigmas = np.eye(3)[component] * sigma
    x = air.turbulence(sigmas, np.full(3, length), V, 0.0, H, N, np.random.default_rng(7))[:, component]
    tau = length / V
    # The sample variance of a process correlated over about tau: relative spread sqrt(2 tau / T).
    spread = math.sqrt(2 * 2 * tau / (N * H))
    assert abs(x.var() / sigma**2 - 1) < 5 * spread
    f, s = signal.welch(x, fs=1 / H, nperseg=2**13)
    omega, psd = 2 * math.pi * f, s / (2 * math.pi)  # per Hz -> per rad/s, one-sided
    segments = 2 * N // 2**13 - 1  # Hann windows, half overlapping
    for lo, hi in zip(np.geomspace(0.05, 5.0, 9)[:-1], np.geomspace(0.05, 5.0, 9)[1:], strict=True):
        band = (omega >= lo) & (omega < hi)
        ratio = psd[band] / spectrum(omega[band], sigma, length)
        # Each Welch estimate is chi-square with about 2 x 0.9 x segments degrees of freedom.
        error = math.sqrt(1 / (0.9 * segments) / band.sum())
        assert abs(ratio.mean() - 1) < 5 * error + 0.01, (lo, hi, ratio.mean())


def test_the_spectra_integrate_to_sigma_squared_and_the_filter_keeps_it():
    """The stationary covariance of each forming filter puts sigma^2 in its output, as the Dryden
    spectra integrate to sigma^2."""
    from scipy.integrate import quad

    for spectrum, component in ((phi_u, "longitudinal"), (phi_v, "transverse")):
        total, _ = quad(lambda w, sp=spectrum: sp(w, 2.0, 30.0), 0, math.inf)
        assert total == pytest.approx(4.0, rel=1e-8)
        forming = getattr(air.FormingFilter, component)(2.0, 30.0, V, H)
        assert forming.c @ forming.P @ forming.c == pytest.approx(4.0, rel=1e-12)


def test_the_turbulence_frame_follows_the_mean_wind():
    """u along the mean direction, v across it (horizontal), w vertical."""
    sigma, length = np.array([1.0, 0.0, 0.0]), np.array([10.0, 10.0, 10.0])
    along = air.turbulence(sigma, length, V, math.pi / 2, H, 2000, np.random.default_rng(1))
    assert np.abs(along[:, 0]).max() < 1e-12 and np.abs(along[:, 2]).max() == 0.0 and along[:, 1].std() > 0.5


def test_the_gust_is_one_minus_cosine():
    g = air.Gust(start=2.0, duration=1.5, amplitude=4.0, direction=math.pi / 3)
    t = np.array([0.0, 2.0, 2.375, 2.75, 3.125, 3.5, 5.0])
    speed = np.linalg.norm(g.at(t), axis=1)
    assert speed == pytest.approx([0.0, 0.0, 4 * (1 - math.cos(math.pi / 2)) / 2, 4.0, 2.0, 0.0, 0.0], abs=1e-12)
    v = g.at(np.array([2.75]))[0]
    assert v == pytest.approx([4 * math.cos(math.pi / 3), 4 * math.sin(math.pi / 3), 0.0])


def test_low_altitude_intensities_and_scales():
    """At 30 m (98.4 ft), moderate: W20 = 30 kt, sigma_w = 3 kt; the horizontal ones and the scales
    by the handbook's formulas in feet."""
    sigma, length = air.low_altitude(air.SEVERITY_W20["moderate"], 30.0)
    h = 30.0 / 0.3048
    sw = 3.0 * 1852 / 3600
    assert sigma[2] == pytest.approx(sw)
    assert sigma[0] == sigma[1] == pytest.approx(sw / (0.177 + 0.000823 * h) ** 0.4)
    assert length[0] == length[1] == pytest.approx(h / (0.177 + 0.000823 * h) ** 1.2 * 0.3048)
    assert length[2] == pytest.approx(30.0)
    assert air.low_altitude(air.SEVERITY_W20["severe"], 30.0)[0][2] == pytest.approx(1.5 * sw)
    assert air.SEVERITY_W20["light"] == pytest.approx(15 * 1852 / 3600)
    with pytest.raises(ValueError, match="outside the low-altitude model"):
        air.low_altitude(air.SEVERITY_W20["light"], 1000.0)
