"""Definitions on a wrinkled surface, shared by both solvers: amplitude, spectrum, onset, period
doubling. Each solver hands over its top-surface points (reference x, current y); everything
measured from them is defined here, once.
"""
from __future__ import annotations

import numpy as np

#: Period doubling is declared when the half-frequency component reaches this fraction of the
#: dominant wrinkle's component (the alternating up-down pattern of every second wrinkle).
PERIOD_DOUBLING_RATIO = 0.1


def surface_amplitude(y) -> float:
    """Half the peak-to-valley height of the surface profile."""
    y = np.asarray(y, dtype=float)
    return 0.5 * float(y.max() - y.min())


def surface_spectrum(x_ref, y, L, n_samples=2048):
    """Fourier amplitudes |c_n| of y over one period L of the reference coordinate.

    The profile is resampled on a uniform periodic grid (linear interpolation), so that FEM nodes
    and lattice rows are treated alike. Returns an array indexed by wave count n (n = 0 dropped to 0).
    """
    x_ref = np.asarray(x_ref, dtype=float) % L
    order = np.argsort(x_ref)
    xs, ys = x_ref[order], np.asarray(y, dtype=float)[order]
    grid = np.arange(n_samples) * (L / n_samples)
    yy = np.interp(grid, xs, ys, period=L)
    c = np.abs(np.fft.rfft(yy - yy.mean())) * 2.0 / n_samples
    c[0] = 0.0
    return c


def dominant_wave_count(x_ref, y, L) -> int:
    return int(np.argmax(surface_spectrum(x_ref, y, L)))


def period_doubling_ratio(x_ref, y, L, n_waves) -> float:
    """|c_{n/2}| / |c_n| for the n-wave pattern. For odd n the cell cannot hold the doubled
    period, and the doubling it reaches (with a slip of phase somewhere) puts its content at
    the two wave counts next to n/2: the larger of |c_{(n-1)/2}| and |c_{(n+1)/2}| is used
    (paper-size pull-off cell, 25 waves: 0.0001 at strain 0.17, 0.205 at 0.18, 0.580 at 0.2)."""
    c = surface_spectrum(x_ref, y, L)
    half = c[n_waves // 2] if n_waves % 2 == 0 else max(c[n_waves // 2], c[n_waves // 2 + 1])
    return float(half / c[n_waves]) if c[n_waves] > 0 else 0.0


def onset_from_amplitude(strain, amplitude, seed_amplitude, window=0.01):
    """Onset strain from the growth of the amplitude (supercritical pitchfork: A^2 ~ e - e_c).

    A^2 is fitted linearly against strain over the first points whose amplitude exceeds ten
    times the seeded imperfection, within `window` of strain from the first of them, and
    extrapolated to A = 0. Returns (e_c, points used).
    """
    strain, amplitude = np.asarray(strain, float), np.asarray(amplitude, float)
    grown = np.flatnonzero(amplitude > 10.0 * seed_amplitude)
    if len(grown) == 0:
        raise ValueError("the amplitude never grew beyond ten times the imperfection: no onset")
    first = strain[grown[0]]
    use = grown[strain[grown] <= first + window]
    if len(use) < 3:
        raise ValueError(f"only {len(use)} strain points within {window} of the first grown "
                         "amplitude: refine the strain increments near onset")
    slope, intercept = np.polyfit(strain[use], amplitude[use] ** 2, 1)
    if slope <= 0:
        raise ValueError("amplitude squared does not grow with strain near onset")
    return float(-intercept / slope), int(len(use))
