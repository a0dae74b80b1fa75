#!/usr/bin/env python3
"""Issue 18's cost in time of each waveform: `aim process` of the same scene rendered with `up`,
`updown` and `coded` (fixtures/scenes/rectangle_interference.toml: the direct path, walls, noise;
start removed from the sidecar, so sync runs as on a user's recording), in alternation, median of
--runs wall times and of each stage in the report's timings_ms.

Usage: python3 scripts/room/waveform_cost.py [--runs 10] [--aim target/release/aim]
(run from the repository with `aim` built: cargo build --release).
"""
import argparse
import json
import os
import statistics
import subprocess
import tempfile
import time

WAVEFORMS = ["up", "updown", "coded"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--aim", default="target/release/aim")
    ap.add_argument("--scene", default="fixtures/scenes/rectangle_interference.toml")
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="aim-wcost-")
    base = open(a.scene).read()
    traces = {}
    for w in WAVEFORMS:
        sc = os.path.join(work, f"{w}.toml")
        open(sc, "w").write(base.replace("[acquisition]", f'[acquisition]\nwaveform = "{w}"', 1))
        t = os.path.join(work, f"{w}.wav")
        subprocess.run([a.aim, "simulate", sc, "-o", t], check=True, capture_output=True)
        side = json.load(open(t[:-4] + ".json"))
        side["acquisition"].pop("start_s", None)
        json.dump(side, open(t[:-4] + ".json", "w"))
        traces[w] = t
    wall = {w: [] for w in WAVEFORMS}
    stages = {w: {} for w in WAVEFORMS}
    sim = {}
    for _ in range(a.runs):
        for w in WAVEFORMS:
            rep = os.path.join(work, f"{w}.report.json")
            t0 = time.perf_counter()
            subprocess.run([a.aim, "process", traces[w], "--quiet", "--npy", os.path.join(work, f"{w}.npy"),
                            "--png", os.path.join(work, f"{w}.png"), "--report", rep], check=True)
            wall[w].append((time.perf_counter() - t0) * 1e3)
            r = json.load(open(rep))
            for k, v in r["timings_ms"].items():
                stages[w].setdefault(k, []).append(v)
            stages[w].setdefault("recording checks (recording.check_ms)", []).append(r["recording"]["check_ms"])
            sim[w] = r["truth"]["similarity"]
    print(f"`aim process` of {a.scene} per waveform, no start (sync), {a.runs} runs in alternation, median ms")
    print("| | " + " | ".join(WAVEFORMS) + " |")
    print("|---|" + "---|" * len(WAVEFORMS))
    print("| whole process | " + " | ".join(f"{statistics.median(wall[w]):.2f}" for w in WAVEFORMS) + " |")
    for k in stages["up"]:
        print(f"| {k} | " + " | ".join(f"{statistics.median(stages[w][k]):.2f}" for w in WAVEFORMS) + " |")
    print("| similarity | " + " | ".join(f"{sim[w]:.3f}" for w in WAVEFORMS) + " |")


if __name__ == "__main__":
    main()
