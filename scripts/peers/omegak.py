"""numpy/scipy omega-k (range migration) peer, the standard four steps: FFT along the aperture,
reference-function multiply at the scene centre (bulk focus), Stolt interpolation from 2k to a
uniform k_y grid, inverse transform. The last step evaluates the inverse 2-D DFT on the output
pixel grid directly (two matrix products), which is the inverse FFT plus the resampling onto the
window in one exact step.

Usage: omegak.py TRACE.wav --npy OUT.npy  (prints {"imaging_ms": ...})
"""
import numpy as np
from scipy.interpolate import interp1d

from common import grid, positions, run

PAD_X = 4  # zero padding of the aperture FFT


def omegak(S, f, acq):
    c = acq["sound_speed"]
    x = positions(acq)
    dx = x[1] - x[0]
    n_x = PAD_X * (1 << int(np.ceil(np.log2(len(x)))))
    k = 2 * np.pi * f / c
    # 1. Aperture FFT: kx spectrum, phase referenced to the first position x[0].
    F = np.fft.fft(S, n_x, axis=0)
    kx = 2 * np.pi * np.fft.fftfreq(n_x, dx)
    # 2. Reference function at the scene centre range yc: the bulk of the range migration.
    yc = acq["range_m"]
    ky2 = 4 * k[None, :] ** 2 - kx[:, None] ** 2
    ok = ky2 > 0
    ky = np.sqrt(np.where(ok, ky2, 0.0))
    F = np.where(ok, F * np.exp(1j * ky * yc), 0)
    # 3. Stolt: resample each kx row from its ky(k) samples onto one uniform ky grid.
    ky_u = np.linspace(2 * k[0], 2 * k[-1], len(k))
    G = np.zeros((n_x, len(ky_u)), complex)
    for i in range(n_x):
        sel = ok[i]
        if sel.sum() < 2:
            continue
        G[i] = interp1d(ky[i, sel], F[i, sel], bounds_error=False, fill_value=0.0)(ky_u)
    # 4. Inverse 2-D DFT evaluated on the pixel grid.
    xs, ys = grid(acq)
    Ey = np.exp(1j * np.outer(ky_u, ys - yc))  # ky x rows
    Ex = np.exp(1j * np.outer(kx, xs - x[0]))  # kx x cols
    return (G @ Ey).T @ Ex


if __name__ == "__main__":
    run(omegak)
