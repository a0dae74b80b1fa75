"""Shared parts of the numpy peers: read the trace and its sidecar, range-compress by a matched
filter, and finish the image as `aim process` does (range gain, max 1, float32 .npy).

Written here from the textbook algorithms (no code taken from RITSAR or any other project). The
peers are a measurement of speed, not part of the tests; aim's own dechirp is not reused, so the
image check against `aim process --looks 1` is also an independent check of aim's chain.
"""
import json
import sys
import time
import wave
from pathlib import Path

import numpy as np

# The output grid of `aim process` (DESIGN.md: x -0.20..0.20 m, y range +- 0.125 m, 161 x 101).
COLS, ROWS = 161, 101


def args():
    """TRACE.wav --npy OUT.npy from the command line."""
    a = sys.argv[1:]
    if len(a) != 3 or a[1] != "--npy":
        sys.exit("usage: PEER.py TRACE.wav --npy OUT.npy")
    return Path(a[0]), Path(a[2])


def read_trace(path):
    """Samples (float64 in [-1, 1], channel 0), and the acquisition from the sidecar."""
    with wave.open(str(path), "rb") as w:
        n, fs, width, nch = w.getnframes(), w.getframerate(), w.getsampwidth(), w.getnchannels()
        raw = w.readframes(n)
    if width == 2:
        x = np.frombuffer(raw, dtype="<i2").astype(np.float64) / 32768.0
    elif width == 4:
        x = np.frombuffer(raw, dtype="<i4").astype(np.float64) / 2.0**31
    else:
        sys.exit(f"{path}: only 16- and 32-bit integer WAV here")
    x = x[::nch]
    acq = json.loads(path.with_suffix(".json").read_text())["acquisition"]
    acq["sample_rate"] = float(fs)
    return x, acq


def chirp(acq, t):
    """The transmitted chirp at times t (s): raised-cosine tapers, cosine phase from 0."""
    c = acq["chirp"]
    f0, f1, T, tp = c["f0"], c["f1"], c["duration_s"], c["taper_s"]
    k = (f1 - f0) / T
    env = np.ones_like(t)
    env[(t < 0) | (t > T)] = 0.0
    a, b = (t >= 0) & (t < tp), (t > T - tp) & (t <= T)
    env[a] = 0.5 * (1 - np.cos(np.pi * t[a] / tp))
    env[b] = 0.5 * (1 - np.cos(np.pi * (T - t[b]) / tp))
    return env * np.cos(2 * np.pi * (f0 * t + 0.5 * k * t * t))


def range_spectra(x, acq, max_path_m=1.5):
    """S(n, f) on f in [f0, f1] (phase -2 pi f R / c): each chirp's period correlated with the
    chirp in the frequency domain (amplitude weighted by |X|, not |X|^2). Returns S (chirps x freqs) and the frequencies."""
    fs, c = acq["sample_rate"], acq["chirp"]
    n_seg = int(np.ceil((c["duration_s"] + max_path_m / acq["sound_speed"]) * fs))
    n_fft = 1 << int(np.ceil(np.log2(n_seg)))
    t_n = acq["start_s"] + acq["period_s"] * np.arange(acq["n_chirps"])
    i_n = np.floor(t_n * fs).astype(int)
    m = np.arange(n_seg)
    # Each segment starts at a whole sample; its reference chirp is evaluated on the same grid, so
    # the fractional start cancels.
    seg = x[i_n[:, None] + m[None, :]]
    ref = chirp(acq, (i_n[:, None] + m[None, :]) / fs - t_n[:, None])
    f = np.fft.rfftfreq(n_fft, 1 / fs)
    band = (f >= c["f0"]) & (f <= c["f1"])
    X = np.fft.rfft(ref, n_fft)[:, band]
    # Weighted by |X| (the chirp's envelope mapped to frequency), as a dechirp weights it, rather
    # than the matched filter's |X|^2.
    S = np.fft.rfft(seg, n_fft)[:, band] * np.conj(X) / np.maximum(np.abs(X), 1e-3 * np.abs(X).max())
    return S, f[band]


def grid(acq):
    """Pixel centres of the output window."""
    r0 = acq["range_m"]
    return np.linspace(-0.20, 0.20, COLS), np.linspace(r0 - 0.125, r0 + 0.125, ROWS)


def positions(acq):
    """Nominal speaker positions along x, evenly spaced over the swipe."""
    L = acq["aperture_m"]
    return np.linspace(-L / 2, L / 2, acq["n_chirps"])


def finish(img, acq, out):
    """Magnitude, range gain (x^2 + y^2) / range^2, max 1, written as float32 .npy."""
    xs, ys = grid(acq)
    mag = np.abs(img) * (xs[None, :] ** 2 + ys[:, None] ** 2) / acq["range_m"] ** 2
    np.save(out, (mag / mag.max()).astype(np.float32))


def run(image_former):
    """Times the imaging (range compression + image formation) and prints it as one JSON line."""
    trace, out = args()
    x, acq = read_trace(trace)
    t = time.perf_counter()
    S, f = range_spectra(x, acq)
    img = image_former(S, f, acq)
    ms = (time.perf_counter() - t) * 1e3
    finish(img, acq, out)
    print(json.dumps({"imaging_ms": ms}))
