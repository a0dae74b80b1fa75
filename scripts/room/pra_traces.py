#!/usr/bin/env python3
"""Issue 18's target on pyroomacoustics' room model: the five shapes imaged from traces whose room
response comes from pra, not from aim's own `[room]`.

Research, not a CI test (needs numpy and pyroomacoustics: pip install pyroomacoustics; 0.10.1 here).
For each RT60 (Sabine, pra.inverse_sabine: pra's own convention) and each chirp position of the
swipe (aim's nominal positions, the device at --device in the 4 x 5 x 2.7 m shoebox), pra's
image-source method gives the speaker-to-mic response (mic 5 mm above the speaker, --max-order (40:
every direction reached to 246 ms), air absorption on, as the issue's own trial). The direct path
is taken out of it (pra's order-0 response subtracted; aim's `[interference.direct]` renders the
direct path), the rest is convolved with that chirp's sweep (the waveform schedule), scaled as aim
calibrates its room (speaker amplitude at 1 m = the direct path's amplitude x its 5 mm; pra
0.10.1's arrivals are beta^k / r, as check_pra.py found) and added to the trace `aim simulate`
renders for the same scene without a room (the object's echoes and the direct path, 90 dB over a
unit point at 5 mm). The sum is written as float32 WAV with the sidecar (start_s removed: sync
finds the train) and imaged by `aim process`; the similarity is the report's truth.similarity.

Columns: free field (no direct path, start given), direct path alone (sync), each room (sync).

Usage: python3 scripts/room/pra_traces.py [--rt60 0.3 0.5 0.8] [--waveform up] [--period-ms 100]
  [--device 1.8 1.4 1.0] [--seed 1] [--max-order 40] [--aim target/release/aim]
(run from the repository with `aim` built: cargo build --release).
"""
import argparse
import json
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
SHAPES = ["rectangle", "triangle", "diamond", "circle", "hollow_rectangle"]
C = 343.0
DIRECT_M = 0.005


def chirp(fs, down, f0=10000.0, f1=22000.0, T=0.010, tp=0.0005):
    """aim_dsp::chirp::Chirp sampled from t = 0; the down sweep is the up sweep reversed."""
    n = int(np.ceil(T * fs)) + 1
    t = np.arange(n) / fs
    if down:
        t = T - t
    k = (f1 - f0) / T
    env = np.ones(n)
    a = t < tp
    env[a] = 0.5 * (1 - np.cos(np.pi * t[a] / tp))
    b = t > T - tp
    env[b] = 0.5 * (1 - np.cos(np.pi * (T - t[b]) / tp))
    env[(t < 0) | (t > T)] = 0.0
    return env * np.cos(2 * np.pi * (f0 * t + 0.5 * k * t * t))


def room_parts(rt60, device, positions, fs, order, cache):
    """pra's response of every chirp position with the direct path cut, time 0 = emission."""
    key = os.path.join(cache, f"pra2_{rt60}_{'_'.join(map(str, device))}_{order}_{len(positions)}_{fs}.npy")
    if os.path.exists(key):
        return list(np.load(key))
    e_abs, _ = pra.inverse_sabine(rt60, SIZE, c=C)
    pra.constants.set("c", C)
    lag = (pra.constants.get("frac_delay_length") - 1) // 2
    out = []
    for p in positions:
        src = [device[0] + p, device[1], device[2]]
        mic = [src[0], src[1], src[2] + DIRECT_M]
        rir = []
        for o in (order, 0):
            room = pra.ShoeBox(SIZE, fs=fs, materials=pra.Material(e_abs), max_order=o,
                               air_absorption=True)
            room.add_source(src)
            room.add_microphone(mic)
            room.compute_rir()
            rir.append(np.asarray(room.rir[0][0], dtype=float)[lag:])
        # The direct path removed by subtracting pra's order-0 response: air absorption's band
        # filters ring for longer than the direct path's own sinc, so cutting the first ms of the
        # response leaves a direct-path residue at the reflections' level (found: the same loss
        # at every RT60 with a 300 ms period).
        h = rir[0].copy()
        h[: len(rir[1])] -= rir[1][: len(h)]
        out.append(h)
    n = max(len(h) for h in out)
    out = [np.pad(h, (0, n - len(h))) for h in out]
    np.save(key, np.array(out))
    return out


def code_sign(n):
    """The `coded` schedule's sign of chirp n, written from its definition (aim_dsp::chirp): bit n
    of the maximal-length sequence of x^7 + x^6 + 1 from the all-ones 7-bit state, +1 for 0."""
    state, bit = 0x7F, 0
    for _ in range(n % 127 + 1):
        bit = state & 1
        state = (state >> 1) | (((state ^ (state >> 1)) & 1) << 6)
    return 1.0 if bit == 0 else -1.0


def scene_text(shape_toml, seed, period_ms, waveform, direct):
    lines = []
    for line in open(shape_toml).read().splitlines():
        if line.startswith("seed"):
            line = f"seed = {seed}"
        lines.append(line)
        if line.strip() == "[acquisition]":
            lines.append(f"period_ms = {period_ms}")
            lines.append(f'waveform = "{waveform}"')
    if direct:
        lines += ["", "[interference.direct]", "level_db = 90.0", f"distance_m = {DIRECT_M}"]
    lines += ["", "[output]", 'format = "float32"']
    return "\n".join(lines) + "\n"


def write_wav(path, x, fs):
    """32-bit float mono WAV."""
    import struct
    data = np.asarray(x, dtype="<f4").tobytes()
    hdr = b"RIFF" + struct.pack("<I", 36 + len(data)) + b"WAVE"
    hdr += b"fmt " + struct.pack("<IHHIIHH", 16, 3, 1, fs, fs * 4, 4, 32)
    hdr += b"data" + struct.pack("<I", len(data))
    with open(path + ".tmp", "wb") as f:
        f.write(hdr + data)
    os.replace(path + ".tmp", path)


def read_wav(path):
    import struct
    b = open(path, "rb").read()
    i = 12
    fmt, data = None, None
    while i + 8 <= len(b):
        cid, n = b[i:i + 4], struct.unpack("<I", b[i + 4:i + 8])[0]
        if cid == b"fmt ":
            fmt = struct.unpack("<HHIIHH", b[i + 8:i + 24])
        elif cid == b"data":
            data = b[i + 8:i + 8 + n]
        i += 8 + n + (n & 1)
    if fmt is None or data is None or fmt[0] not in (3, 0xFFFE) or fmt[5] != 32:
        sys.exit(f"error: {path}: expected a float32 WAV")
    return np.frombuffer(data, dtype="<f4").astype(float), fmt[2]


def process(aim, wav):
    """`aim process` with its defaults; the sidecar (start_s or not) says whether sync runs."""
    rep = wav + ".report.json"
    cmd = [aim, "process", wav, "--png", wav + ".png", "--report", rep, "--quiet"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return json.load(open(rep))["truth"]["similarity"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rt60", type=float, nargs="+", default=[0.3, 0.5, 0.8])
    ap.add_argument("--waveform", default="up")
    ap.add_argument("--period-ms", type=float, default=100.0)
    ap.add_argument("--device", type=float, nargs=3, default=[1.8, 1.4, 1.0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--max-order", type=int, default=40)
    ap.add_argument("--shapes", nargs="+", default=SHAPES)
    ap.add_argument("--aim", default="target/release/aim")
    ap.add_argument("--cache", default=os.path.join(tempfile.gettempdir(), "aim_pra_cache"))
    a = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    os.makedirs(a.cache, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="aim_pra_") as work:
        table(a, root, work)


def table(a, root, work):
    """Every shape's row, printed as it is done, and the mean."""
    rows = []
    for shape in a.shapes:
        toml = os.path.join(root, "fixtures/scenes", f"{shape}.toml")
        row = []
        for direct in (False, True):
            sp = os.path.join(work, f"{shape}_{int(direct)}.toml")
            open(sp, "w").write(scene_text(toml, a.seed, a.period_ms, a.waveform, direct))
            wav = os.path.join(work, f"{shape}_{int(direct)}.wav")
            subprocess.run([a.aim, "simulate", sp, "-o", wav], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            if direct:
                side = json.load(open(wav[:-4] + ".json"))
                start = side["acquisition"]["start_s"]
                side["acquisition"]["start_s"] = None
                json.dump(side, open(wav[:-4] + ".json", "w"))
            row.append(process(a.aim, wav))
        x, fs = read_wav(wav)
        acq = side["acquisition"]
        n, period, L = acq["n_chirps"], acq["period_s"], acq["aperture_m"]
        positions = [-0.5 * L + L * k / (n - 1) for k in range(n)]
        # aim's speaker amplitude: the direct path's (the trace's peak, 90 dB over every echo) at 5 mm.
        a1 = np.max(np.abs(x)) * DIRECT_M
        sweeps = [chirp(fs, False), chirp(fs, True)]
        for rt in a.rt60:
            parts = room_parts(rt, a.device, positions, fs, a.max_order, a.cache)
            y = x.copy()
            for k, h in enumerate(parts):
                down = a.waveform == "down" or (a.waveform == "updown" and k % 2 == 1)
                sign = code_sign(k) if a.waveform == "coded" else 1.0
                r = np.convolve(h, sweeps[int(down)]) * a1 * sign
                i0 = int(round((start + k * period) * fs))
                m = min(len(r), len(y) - i0)
                if m > 0:
                    y[i0:i0 + m] += r[:m]
            rw = os.path.join(work, f"{shape}_room{rt}.wav")
            write_wav(rw, y, fs)
            json.dump(side, open(rw[:-4] + ".json", "w"))
            row.append(process(a.aim, rw))
        rows.append((shape, row))
        print(f"| {shape} | " + " | ".join(f"{v:.3f}" for v in row) + " |", flush=True)
    mean = np.mean([r for _, r in rows], axis=0)
    print("| mean | " + " | ".join(f"**{v:.3f}**" for v in mean) + " |")
    print(f"(pyroomacoustics {pra.__version__}, order {a.max_order}, waveform {a.waveform}, "
          f"period {a.period_ms} ms, device {a.device}, seed {a.seed}; columns: free field, "
          f"direct alone, " + ", ".join(f"RT60 {t} s (Sabine)" for t in a.rt60) + ")")


if __name__ == "__main__":
    main()
