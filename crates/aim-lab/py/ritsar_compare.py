#!/usr/bin/env python3
"""aim image against RITSAR's own back-projection on the AFRL Gotcha sample (docs/real-data.md).

RITSAR (github.com/dm6718/RITSAR, MIT licence) is not part of this repository: give the path of a
checkout with --ritsar or the RITSAR_DIR environment variable. Its modules are Python 2 code; this
script loads them with their integer divisions (`npulses/2` and the like) made Python 3's `//`,
and changes nothing else. Needs numpy, scipy and matplotlib.

Both formers get the same input: RITSAR's backprojection applies |k_r| and a 20 dB Taylor window
over frequency and pulse inside; aim image is given the phase history with the same weights
applied (they are input weighting, not image formation). Both image the same grid: an x-y window
at z = 0 (RITSAR's img_plane dictionary built from that grid instead of its default rotated one).

Prints, per run: the correlation of the magnitudes (Pearson, and the uncentred cosine), the
brightest targets in both images (local maxima, metres), and the time of each former side by
side (RITSAR's backprojection call; aim's `image` lap from its report, and its whole process).

    python3 crates/aim-lab/py/ritsar_compare.py --ritsar /path/to/RITSAR \
        --aim target/release/aim --out /tmp/gotcha
"""
import argparse
import importlib.util
import json
import os
import re
import subprocess
import sys
import time
import types

import numpy as np

PY3_FIX = re.compile(r"\b(npulses|nsamples|x_pad|y_pad|nu|nv)/2\b")


def load_ritsar(root):
    """RITSAR's package from `root`, its Python 2 integer divisions made `//`."""
    pkg = types.ModuleType("ritsar")
    pkg.__path__ = [os.path.join(root, "ritsar")]
    sys.modules["ritsar"] = pkg
    mods = {}
    for name in ["signal", "phsTools", "phsRead", "imgTools"]:
        path = os.path.join(root, "ritsar", name + ".py")
        src = PY3_FIX.sub(r"\1//2", open(path).read())
        spec = importlib.util.spec_from_loader("ritsar." + name, loader=None)
        mod = importlib.util.module_from_spec(spec)
        mod.__file__ = path
        mod.__package__ = "ritsar"
        sys.modules["ritsar." + name] = mod
        setattr(pkg, name, mod)
        exec(compile(src, path, "exec"), mod.__dict__)
        mods[name] = mod
    return mods


def peaks(mag, n, sep):
    """The n brightest local maxima of `mag`, at least `sep` pixels apart: (row, col) list."""
    m = mag.copy()
    out = []
    for _ in range(n):
        r, c = np.unravel_index(np.argmax(m), m.shape)
        out.append((int(r), int(c)))
        m[max(r - sep, 0): r + sep + 1, max(c - sep, 0): c + sep + 1] = -np.inf
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ritsar", default=os.environ.get("RITSAR_DIR"), help="RITSAR checkout (or RITSAR_DIR)")
    ap.add_argument("--data", help="AFRL folder with HH/ [default: RITSAR's examples/data/AFRL/pass1]")
    ap.add_argument("--start-az", type=int, default=1)
    ap.add_argument("--n-az", type=int, default=3, help="one-degree files to join (RITSAR's demo: 3)")
    ap.add_argument("--aim", default="aim", help="the aim binary")
    ap.add_argument("--window", default="-40,40,-40,40", help="x0,x1,y0,y1 in m")
    ap.add_argument("--grid", default="320x320", help="COLSxROWS")
    ap.add_argument("--upsample", type=int, default=6, help="RITSAR's range-profile upsampling (its demo: 6)")
    ap.add_argument("--out", required=True, help="folder for the images, arrays and the summary")
    ap.add_argument("--reference-npy", help="also write RITSAR's magnitude (float32, max 1) here")
    a = ap.parse_args()
    if not a.ritsar or not os.path.isdir(os.path.join(a.ritsar, "ritsar")):
        sys.exit("error: give a RITSAR checkout with --ritsar or RITSAR_DIR (github.com/dm6718/RITSAR)")
    os.makedirs(a.out, exist_ok=True)
    data = a.data or os.path.join(a.ritsar, "examples", "data", "AFRL", "pass1")
    r = load_ritsar(a.ritsar)
    phs, platform = r["phsRead"].AFRL(data, "HH", a.start_az, n_az=a.n_az)
    x0, x1, y0, y1 = [float(v) for v in a.window.split(",")]
    cols, rows = [int(v) for v in a.grid.split("x")]
    xs, ys = np.linspace(x0, x1, cols), np.linspace(y0, y1, rows)
    uu, vv = np.meshgrid(xs, ys)
    img_plane = {
        "u": xs, "v": ys,
        "pixel_locs": np.vstack((uu.ravel(), vv.ravel(), np.zeros(uu.size))),
    }
    t = time.perf_counter()
    ref = r["imgTools"].backprojection(phs, platform, img_plane, taylor=20, upsample=a.upsample, prnt=False)
    t_ritsar = time.perf_counter() - t
    ref = np.abs(ref[::-1, :])  # RITSAR returns the far row first; aim's rows run y ascending
    ref /= ref.max()

    # The same input weighting RITSAR applies inside its backprojection.
    sig = r["signal"]
    nsamples, npulses = platform["nsamples"], platform["npulses"]
    win = np.outer(sig.taylor(npulses, 20), sig.taylor(nsamples, 20))
    ph = (phs * np.abs(platform["k_r"]) * win).astype(np.complex128)
    pos = np.asarray(platform["pos"], dtype=np.float64)
    files = {k: os.path.join(a.out, k + ".npy") for k in ["ph", "freqs", "pos", "ref", "aim"]}
    np.save(files["ph"], ph)
    np.save(files["freqs"], np.asarray(platform["freq"], dtype=np.float64))
    np.save(files["pos"], pos)
    np.save(files["ref"], np.linalg.norm(pos, axis=1))
    report = os.path.join(a.out, "aim-report.json")
    cmd = [a.aim, "image", files["ph"], "--freqs-hz", files["freqs"], "--positions-m", files["pos"],
           "--ref-range-m", files["ref"], "--speed-m-s", "299792458", "--phase-sign", "-",
           "--window", a.window, "--grid", a.grid, "--z-m", "0", "--npy", files["aim"],
           "--png", os.path.join(a.out, "aim.png"), "--db", "30", "--report", report]
    t = time.perf_counter()
    subprocess.run(cmd, check=True)
    t_aim_process = time.perf_counter() - t
    t_aim = json.load(open(report))["timings_ms"]["image"] / 1e3
    mine = np.load(files["aim"]).astype(np.float64)

    pearson = float(np.corrcoef(mine.ravel(), ref.ravel())[0, 1])
    cosine = float(np.dot(mine.ravel(), ref.ravel()) / np.linalg.norm(mine) / np.linalg.norm(ref))
    sep = max(2, cols // 40)
    pk_a, pk_r = peaks(mine, 5, sep), peaks(ref, 5, sep)
    at = lambda p: [round(float(xs[p[1]]), 2), round(float(ys[p[0]]), 2)]
    summary = {
        "data": f"Gotcha pass 1 HH, azimuth files {a.start_az}..{a.start_az + a.n_az - 1}, "
                f"{npulses} pulses x {nsamples} frequencies",
        "grid": {"window_m": [x0, x1, y0, y1], "cols": cols, "rows": rows},
        "correlation_pearson": round(pearson, 5),
        "correlation_cosine": round(cosine, 5),
        "brightest_aim_m": [at(p) for p in pk_a],
        "brightest_ritsar_m": [at(p) for p in pk_r],
        "brightest_same_pixel": [p in pk_r for p in pk_a],
        "time_s": {"ritsar_backprojection": round(t_ritsar, 3), "aim_image": round(t_aim, 3),
                   "aim_whole_process": round(t_aim_process, 3)},
    }
    print(json.dumps(summary, indent=2))
    json.dump(summary, open(os.path.join(a.out, "summary.json"), "w"), indent=2)
    if a.reference_npy:
        np.save(a.reference_npy, ref.astype(np.float32))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(1, 2, figsize=(11, 5), constrained_layout=True)
    for ax, im, name in [(axs[0], mine, "aim image"), (axs[1], ref, "RITSAR backprojection")]:
        h = ax.imshow(20 * np.log10(np.maximum(im, 1e-6)), origin="lower", extent=[x0, x1, y0, y1],
                      vmin=-30, vmax=0, cmap="gray")
        ax.set_title(name)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    fig.colorbar(h, ax=axs, label="dB")
    fig.savefig(os.path.join(a.out, "side-by-side.png"), dpi=80)


if __name__ == "__main__":
    main()
