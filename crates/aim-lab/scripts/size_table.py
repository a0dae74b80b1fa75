#!/usr/bin/env python3
"""Issue 25, bar 3: every column per group and configuration from `aim eval` CSVs, and the
paired per-trace differences (mean +- standard error over the same condition and seed) of each
configuration against a reference.

Usage: size_table.py REF_CSV:REF_CONFIG [CSV ...]
  REF: the CSV and config of the reference (e.g. the 3x3 default: heldout/eval.csv:default);
  the other CSVs' configurations are all tabulated (the traces are the same simulation for the
  same condition and seed, whatever the process flags, so pairs across suites are valid).
"""
import csv, math, sys
from collections import defaultdict

def load(path, tag=None):
    out = []
    for r in csv.DictReader(open(path)):
        if r.get('error'):
            continue
        r['_cfg'] = (tag + ':' if tag else '') + r['config']
        out.append(r)
    return out

def f(r, k):
    v = r.get(k, '')
    try:
        return float(v)
    except ValueError:
        return None

COLS = [('similarity', 's', 3), ('height_error', 'h_e', 3), ('width_error', 'w_e', 3),
        ('artifact_pct', 'art %', 1), ('width_x_m', 'pt x cm', 2), ('width_y_m', 'pt y cm', 2),
        ('islr_y_db', 'ISLR dB', 1), ('ms_denoise', 'denoise ms (median)', 2)]

def main():
    ref_spec = sys.argv[1]
    ref_path, ref_cfg = ref_spec.rsplit(':', 1)
    ref = {(r['condition'], r['seed']): r for r in load(ref_path) if r['config'] == ref_cfg}
    rows = []
    for i, p in enumerate(sys.argv[2:]):
        rows += load(p, 'L1' if 'l1' in p.lower() or 'looks1' in p.lower() else None)
    rows += [dict(r, _cfg='REF ' + ref_cfg) for r in ref.values()]
    groups = defaultdict(lambda: defaultdict(list))
    for r in rows:
        g = r['group']
        groups[g][r['_cfg']].append(r)
    for g, cfgs in groups.items():
        print(f'\n### {g}\n')
        print('| config | n | ' + ' | '.join(c[1] for c in COLS) + ' | d s vs ref | d h_e | d w_e | d art |')
        print('|---' * (len(COLS) + 6) + '|')
        for cfg, rs in sorted(cfgs.items()):
            cells = []
            for k, _, nd in COLS:
                v = [f(r, k) for r in rs if f(r, k) is not None]
                if not v:
                    cells.append('')
                    continue
                if k == 'ms_denoise':
                    v.sort()
                    x = v[len(v) // 2]
                else:
                    x = sum(v) / len(v)
                if k.startswith('width_') and k.endswith('_m'):
                    x *= 100
                cells.append(f'{x:.{nd}f}')
            diffs = []
            for k in ['similarity', 'height_error', 'width_error', 'artifact_pct']:
                d = []
                for r in rs:
                    q = ref.get((r['condition'], r['seed']))
                    if q is not None and f(r, k) is not None and f(q, k) is not None:
                        d.append(f(r, k) - f(q, k))
                if len(d) >= 2:
                    m = sum(d) / len(d)
                    se = math.sqrt(sum((x - m) ** 2 for x in d) / (len(d) - 1) / len(d))
                    diffs.append(f'{m:+.3f}±{se:.3f}')
                else:
                    diffs.append('')
            print(f'| {cfg} | {len(rs)} | ' + ' | '.join(cells) + ' | ' + ' | '.join(diffs) + ' |')

main()
