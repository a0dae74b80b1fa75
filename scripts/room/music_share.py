#!/usr/bin/env python3
"""Each installed track's share of its power in the chirp's band, 10-22 kHz (issue 26: the music
suite, fixtures/suites/music.toml, plays per genre the track with the largest share).

Decodes each Ogg file of Debian's wesnoth-1.16-music and singularity-music (scripts/setup-system
--music) with ffmpeg to mono float at its own rate, takes one periodogram of the whole track and
prints the power between 10 and 22 kHz over all power above DC, largest first.

Usage: python3 scripts/room/music_share.py [FILE.ogg ...]   (default: every installed track)
"""
import glob
import subprocess
import sys

import numpy as np

DIRS = [
    "/usr/share/games/wesnoth/1.16/data/core/music/*.ogg",
    "/usr/share/games/singularity/music/*.ogg",
]


def share(path):
    """(in-band share, sample rate, seconds) of the track at `path`."""
    rate = subprocess.run(
        ["ffprobe", "-v", "error", "-select_streams", "a:0", "-show_entries",
         "stream=sample_rate", "-of", "csv=p=0", path],
        capture_output=True, text=True, check=True).stdout.strip()
    fs = float(rate)
    raw = subprocess.run(["ffmpeg", "-v", "error", "-i", path, "-ac", "1", "-f", "f32le", "-"],
                         capture_output=True, check=True).stdout
    x = np.frombuffer(raw, dtype=np.float32).astype(np.float64)
    p = np.abs(np.fft.rfft(x)) ** 2
    f = np.arange(len(p)) * fs / len(x)
    inband = p[(f >= 10_000) & (f <= 22_000)].sum()
    return inband / p[1:].sum(), fs, len(x) / fs


def main():
    files = sys.argv[1:] or sorted(f for d in DIRS for f in glob.glob(d))
    if not files:
        sys.exit("music_share: error: no track installed (scripts/setup-system --music)")
    rows = []
    for path in files:
        try:
            rows.append((*share(path), path))
        except (subprocess.CalledProcessError, FileNotFoundError) as e:
            sys.exit(f"music_share: error: {path}: {e}")
    for s, fs, secs, path in sorted(rows, reverse=True):
        print(f"{100 * s:7.3f} %  {fs:.0f} Hz  {secs:5.0f} s  {path}")


if __name__ == "__main__":
    main()
