#!/usr/bin/env python3
"""Checks aim's room model (crates/aim-sim/src/room) against pyroomacoustics' image-source method.

Research, not a CI test (needs numpy and pyroomacoustics: pip install pyroomacoustics).
For each RT60 the walls' absorption comes from pra.inverse_sabine; both models get that same
absorption, the same shoebox, speaker and mic (5 mm apart), no air absorption. Compared:
the early reflections' arrival times (every image under 20 ms), the energy decay (Schroeder T20,
T30) and the energy level per 50 ms band (dB, aim over pra), both responses band-passed to the
chirp's 10-22 kHz.

Usage: python3 scripts/room/check_pra.py [--rt60 0.3 0.5 0.8] [--max-order 40]
(run from the repository; it builds and runs `cargo run --release -p aim-lab --bin room_ir`).
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

try:
    import pyroomacoustics as pra
except ImportError:
    sys.exit("error: pyroomacoustics is not installed (pip install pyroomacoustics)")

SIZE = [4.0, 5.0, 2.7]
DEVICE = [2.0, 1.5, 1.2]
MIC = [2.005, 1.5, 1.2]
FS = 48000
C = 343.0


def in_band(h, f0=10000.0, f1=22000.0):
    """h band-passed to the chirp's band: both models' positive impulses carry a low-frequency
    excess that grows with the arrival density (pra's full order is far denser than aim's thinned
    tail), outside any band aim images."""
    n = 1 << int(np.ceil(np.log2(2 * len(h))))
    H = np.fft.rfft(h, n)
    f = np.fft.rfftfreq(n, 1 / FS)
    H[(f < f0) | (f > f1)] = 0
    return np.fft.irfft(H, n)[: len(h)]


def schroeder(h):
    e = np.cumsum((h**2)[::-1])[::-1]
    return 10 * np.log10(np.maximum(e / e[0], 1e-300))


def rt_fit(edc, hi, lo):
    i = np.where((edc <= hi) & (edc >= lo))[0]
    if len(i) < 10:
        return float("nan")
    slope = np.polyfit(i / FS, edc[i], 1)[0]
    return -60.0 / slope


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rt60", type=float, nargs="+", default=[0.3, 0.5, 0.8])
    ap.add_argument("--max-order", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--bin", help="a built room_ir binary (default: cargo run)")
    a = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    rows = []
    for rt in a.rt60:
        e_abs, order = pra.inverse_sabine(rt, SIZE, c=C)
        order = min(order, a.max_order)
        pra.constants.set("c", C)
        room = pra.ShoeBox(SIZE, fs=FS, materials=pra.Material(e_abs), max_order=order,
                           air_absorption=False)
        room.add_source(DEVICE)
        room.add_microphone(MIC)
        room.compute_rir()
        h_pra = np.asarray(room.rir[0][0], dtype=float)
        # pra delays every arrival by half its fractional-delay filter; drop that and the direct path.
        lag = (pra.constants.get("frac_delay_length") - 1) // 2
        h_pra = h_pra[lag:]
        h_pra[:100] = 0.0
        # The longest path pra's order reaches in every direction: beyond it pra's response thins out.
        # (an image of order N lies at least N / max(1 / L_min, sum(1 / L) / sqrt 3) away).
        k = max(1 / min(SIZE), sum(1 / v for v in SIZE) / np.sqrt(3))
        reach = order / k / C
        length = min(len(h_pra) / FS, 1.2 * rt)
        with tempfile.TemporaryDirectory() as td:
            pre = os.path.join(td, "aim")
            cmd = [a.bin] if a.bin else ["cargo", "run", "--release", "-q", "-p", "aim-lab",
                                          "--bin", "room_ir", "--"]
            out = subprocess.run(
                cmd + ["size=%g,%g,%g" % tuple(SIZE), "device=%g,%g,%g" % tuple(DEVICE),
                 "mic=0.005,0", f"absorption={e_abs}", f"length={length}", f"fs={FS}",
                 f"c={C}", f"seed={a.seed}", f"out={pre}"],
                cwd=root, check=True, capture_output=True, text=True).stdout.strip()
            h_aim = np.loadtxt(pre + ".ir.txt")
            early = np.loadtxt(pre + ".early.txt", ndmin=2)
        n = min(len(h_aim), len(h_pra), int(length * FS))
        h_aim, h_pra_n = in_band(h_aim[:n]), in_band(h_pra[:n])
        # Early arrival times: pra's image sources (order >= 1) under 20 ms against aim's list.
        src = room.sources[0]
        d = np.linalg.norm(src.images - np.array(MIC)[:, None], axis=0)
        t_pra = np.sort(d[(src.orders > 0) & (d / C < 0.020)] / C)
        t_aim = np.sort(early[:, 0])
        same_count = len(t_pra) == len(t_aim)
        dt = np.max(np.abs(t_pra - t_aim)) if same_count else float("nan")
        # Energy per 50 ms band, dB aim over pra, over the bands pra's order covers.
        bands = []
        for b0 in np.arange(0.0, min(reach, length) - 0.05 + 1e-9, 0.05):
            i0, i1 = int(b0 * FS), int((b0 + 0.05) * FS)
            bands.append(10 * np.log10(np.sum(h_aim[i0:i1] ** 2) / np.sum(h_pra_n[i0:i1] ** 2)))
        e_aim, e_pra = schroeder(h_aim), schroeder(h_pra_n)
        # Decay rate over what pra's order reaches: a line through the 10 ms energies from 30 ms
        # to the reach, as an RT60 (Schroeder's integral needs the response to its end).
        def env_rt(h):
            t = np.arange(0.03, min(reach, length) - 0.01 + 1e-9, 0.01)
            db = [10 * np.log10(np.sum(h[int(x * FS):int((x + 0.01) * FS)] ** 2)) for x in t]
            return -60.0 / np.polyfit(t, db, 1)[0]
        rows.append(dict(
            rt=rt, alpha=e_abs, order=order, reach=reach, n_early=(len(t_aim), len(t_pra)), dt=dt,
            t20=(rt_fit(e_aim, -5, -25), rt_fit(e_pra, -5, -25)),
            t30=(rt_fit(e_aim, -5, -35), rt_fit(e_pra, -5, -35)),
            bands=bands, aim=out, env=(env_rt(h_aim), env_rt(h_pra_n))))
    print("| RT60 (Sabine) | alpha | pra order (reach) | early images < 20 ms aim / pra | "
          "max arrival diff | T20 aim / pra | T30 aim / pra | decay to reach aim / pra | Eyring | energy per 50 ms (10-22 kHz), aim - pra dB |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        eyring = float(r["aim"].split()[3])
        print(f"| {r['rt']:.1f} s | {r['alpha']:.3f} | {r['order']} ({r['reach'] * 1e3:.0f} ms) "
              f"| {r['n_early'][0]} / {r['n_early'][1]} | {r['dt'] * 1e9:.2f} ns "
              f"| {r['t20'][0]:.3f} / {r['t20'][1]:.3f} s | {r['t30'][0]:.3f} / {r['t30'][1]:.3f} s "
              f"| {r['env'][0]:.3f} / {r['env'][1]:.3f} s | {eyring:.3f} s | {' '.join('%+.1f' % b for b in r['bands'])} |")


if __name__ == "__main__":
    main()
