"""numpy back-projection peer: for every chirp, the range-compressed echo oversampled 16x by a
zero-padded inverse FFT, read at each pixel's two-way delay by linear interpolation, its carrier
restored, summed over chirps (the standard time-domain algorithm, vectorised over pixels).

Usage: backprojection.py TRACE.wav --npy OUT.npy  (prints {"imaging_ms": ...})
"""
import numpy as np

from common import grid, positions, run

UP = 16


def backproject(S, f, acq):
    c = acq["sound_speed"]
    off = acq.get("mic_offset_m", [0.0, 0.0])
    n_chirps, n_freq = S.shape
    kc = n_freq // 2
    fc, df = f[kc], f[1] - f[0]
    n_fft = 1 << int(np.ceil(np.log2(n_freq * UP)))
    dtau = 1.0 / (n_fft * df)
    # Baseband about fc, bins wrapped so that frequency f[kc] is bin 0.
    G = np.zeros((n_chirps, n_fft), complex)
    G[:, (np.arange(n_freq) - kc) % n_fft] = S
    g = np.fft.ifft(G, axis=1) * n_fft
    xs, ys = grid(acq)
    X, Y = np.meshgrid(xs, ys)
    img = np.zeros(X.shape, complex)
    taus = np.arange(n_fft) * dtau
    for n, p in enumerate(positions(acq)):
        tau = (np.hypot(X - p, Y) + np.hypot(X - p - off[0], Y - off[1])) / c
        v = np.interp(tau, taus, g[n].real, right=0) + 1j * np.interp(tau, taus, g[n].imag, right=0)
        img += v * np.exp(2j * np.pi * fc * tau)
    return img


if __name__ == "__main__":
    run(backproject)
