#!/usr/bin/env python3
"""Issue 14's codec-damage recovery, one try: AAC's noise around the strong direct path repeats
with the frame phase. With 4800-sample periods and 1024-sample AAC frames, 16 periods are exactly
75 frames, so chirps n and n + 16 see the same frame alignment and (the direct path being the
same every chirp) nearly the same codec noise. This script subtracts from each chirp's period the
mean of the other chirps of its class (n mod 16) and images the result, against the WAV's image.

Research, not a test (needs numpy, scipy and ffmpeg with its native AAC encoder).
Usage: python3 scripts/codec/frame_phase_removal.py [--aim target/release/aim]
  [--scene fixtures/scenes/rectangle_interference.toml] [--rates 256 128]
"""
import argparse
import json
import os
import subprocess
import tempfile

import numpy as np
from scipy.io import wavfile


def run(*cmd):
    subprocess.run(cmd, check=True, capture_output=True)


def image(aim, wav, work, tag, extra=()):
    npy, rep = os.path.join(work, tag + ".npy"), os.path.join(work, tag + ".json")
    run(aim, "process", wav, "--npy", npy, "--report", rep, *extra)
    return np.load(npy).ravel(), json.load(open(rep))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--aim", default="target/release/aim")
    ap.add_argument("--scene", default="fixtures/scenes/rectangle_interference.toml")
    ap.add_argument("--rates", nargs="+", default=["256", "128"])
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="aim-codec-")
    wav = os.path.join(work, "trace.wav")
    run(a.aim, "simulate", a.scene, "-o", wav)
    ref, _ = image(a.aim, wav, work, "wav")
    side = json.load(open(wav[:-4] + ".json"))
    acq = side["acquisition"]
    fs, n_ch = acq["sample_rate"], acq["n_chirps"]
    p = int(round(acq["period_s"] * fs))
    k = 16 if (16 * p) % 1024 == 0 else None
    print(f"{a.scene}: image correlation with the WAV's image (numpy corrcoef), and the report's truth similarity")
    print("| AAC kbit/s | decoded | decoded, frame-phase mean removed |")
    print("|---|---|---|")
    for r in a.rates:
        m4a = os.path.join(work, f"t{r}.m4a")
        run("ffmpeg", "-y", "-loglevel", "error", "-i", wav, "-c:a", "aac", "-b:a", f"{r}k", m4a)
        json.dump(side, open(m4a[:-4] + ".json", "w"))
        dec, rep = image(a.aim, m4a, work, f"dec{r}")
        start = rep["sync"]["start_s"]
        pcm = os.path.join(work, f"t{r}.dec.wav")
        run("ffmpeg", "-y", "-loglevel", "error", "-i", m4a, "-c:a", "pcm_f32le", pcm)
        _, x = wavfile.read(pcm)
        x = x.astype(np.float64)
        x = x if x.ndim == 1 else x[:, 0]
        s0 = int(round(start * fs)) - 16
        segs = np.array([x[s0 + n * p:s0 + (n + 1) * p] for n in range(n_ch)])
        y = x.copy()
        for n in range(n_ch):
            mates = [m for m in range(n % k, n_ch, k) if m != n]
            y[s0 + n * p:s0 + (n + 1) * p] = segs[n] - segs[mates].mean(axis=0)
        fix = os.path.join(work, f"t{r}.fix.wav")
        wavfile.write(fix, int(fs), y.astype(np.float32))
        s2 = json.loads(json.dumps(side))
        s2["acquisition"].pop("start_s", None)
        json.dump(s2, open(fix[:-4] + ".json", "w"))
        # The direct path went with the mean: the start is the decoded file's, found by sync there.
        fixed, frep = image(a.aim, fix, work, f"fix{r}", ("--start-s", str(start)))
        c = lambda v: np.corrcoef(ref, v)[0, 1]
        print(f"| {r} | {c(dec):.3f} (similarity {rep['truth']['similarity']:.3f}) | "
              f"{c(fixed):.3f} (similarity {frep['truth']['similarity']:.3f}) |")


if __name__ == "__main__":
    main()
