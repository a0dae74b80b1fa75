#!/usr/bin/env python3
"""MPGA on motionless swipes, on seeds the defaults were not tuned on.

Simulates each of ten fixture scenes (all with the ideal straight trajectory) with seeds 11, 12
and 13, images each with the default chain and with `--no-autofocus`, and prints the truth
similarity of both and MPGA's motion estimate (RMS). docs/speed.md (sixth session) quotes it.

    cargo build --release && python3 scripts/autofocus/ideal_swipes.py [--aim target/release/aim]
"""
import argparse
import json
import pathlib
import re
import statistics
import subprocess
import tempfile

SCENES = ['rectangle', 'circle', 'triangle', 'diamond', 'hollow_rectangle', 'cleaver', 'gun',
          'rectangle_interference', 'circle_interference', 'triangle_interference']
SEEDS = [11, 12, 13]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--aim', default='target/release/aim', help='the aim binary')
    ap.add_argument('--scenes', default='fixtures/scenes', help='the fixture scenes')
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix='aim-ideal-') as tmp:
        diffs = run(a, pathlib.Path(tmp))
    print(f'{len(diffs)} traces: MPGA - none: median {statistics.median(diffs):+.4f}, '
          f'min {min(diffs):+.4f}, max {max(diffs):+.4f}; better in {sum(x > 0 for x in diffs)}')


def aim(*args):
    """Runs aim; its own error message when it fails."""
    r = subprocess.run(args, capture_output=True, text=True)
    if r.returncode:
        raise SystemExit(f'{" ".join(args)}: {r.stderr.strip()}')


def run(a, out):
    """Every scene and seed: the similarity difference, MPGA minus none."""
    diffs = []
    for sc in SCENES:
        src = (pathlib.Path(a.scenes) / f'{sc}.toml').read_text()
        for seed in SEEDS:
            toml = out / f'{sc}_{seed}.toml'
            toml.write_text(re.sub(r'^seed = \d+', f'seed = {seed}', src, flags=re.M))
            wav = out / f'{sc}_{seed}.wav'
            aim(a.aim, 'simulate', str(toml), '-o', str(wav))
            sim = {}
            for tag, flags in [('mpga', []), ('none', ['--no-autofocus'])]:
                rep = out / f'{sc}_{seed}.{tag}.json'
                aim(a.aim, 'process', str(wav), '--report', str(rep), '-q', *flags)
                r = json.loads(rep.read_text())
                sim[tag] = r['truth']['similarity']
                if tag == 'mpga':
                    m = r['autofocus']['motion_m']
                    rms = (sum(v * v for v in m) / len(m)) ** 0.5
            d = sim['mpga'] - sim['none']
            diffs.append(d)
            print(f'{sc:24s} seed {seed}: similarity with MPGA {sim["mpga"]:.4f}, without '
                  f'{sim["none"]:.4f} ({d:+.4f}); MPGA estimate {rms * 1e3:.2f} mm rms', flush=True)
    return diffs


if __name__ == '__main__':
    main()
