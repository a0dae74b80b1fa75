#!/usr/bin/env python3
"""Prototype of a straight-side outline for issue 25, bar 3 (true size): numpy only.

The 0.3 outline's bounding box takes the largest speckle bulge along a straight edge, and a
pointed corner's tip falls under 0.3. This finds the outline's long straight sides (a Hough vote
of its boundary pixels, each voting with its outward normal), puts each side at the MEDIAN
position of the boundary along it, and carries adjacent sides on to the point where their lines
meet (a convex corner's tip, a concave corner's notch). Where no long side is found (a disc, a
small blob), or a line fits a side's boundary no better than the outline's least-squares conic
does (an arc), the outline is left alone.

Input: an `aim eval --keep-traces --out DIR` folder (the default's images). The scores are
outline_proto.py's numpy port of the eval metric (checked there against eval.csv to 1e-9).

Usage: polygon_proto.py DIR [SEED_LO SEED_HI] [key=value ...]  (keys: DEF below; CFG=config
name in eval.csv, default `default`; SAVE=DIR writes each result as .npy)
"""
import os, sys, json, glob, csv
import numpy as np
from scipy import ndimage

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from outline_proto import resample_score, artifact, geometry, tag, OUT  # noqa: E402

DEF = dict(
    # lengths in range resolution cells (c / 2B: 1.43 cm at 10-22 kHz)
    lmin=7.0,    # least side length (10 cm)
    tol=0.875,   # the Hough vote's inlier half-width (1.25 cm)
    reach=1.75,  # how far a side may move the outline (2.5 cm)
    gap=1.75,    # largest gap inside one side's run (2.5 cm)
    dens=0.5,    # least boundary pixels per pixel of run length
    corner=1.4,  # how far past a run's end its corner may lie (2 cm)
    ang=45.0,    # a boundary pixel's normal within this of the side's
    sides=12,
    q=0.5,       # the side's position: this quantile of its outer boundary
    sigma=0.5,   # normal smoothing, cells
    smooth=0.5,  # a conic's RMS fit under this (range cells): no sides
)


def boundary(M):
    p = np.pad(M, 1)
    inner = p[:-2, 1:-1] & p[2:, 1:-1] & p[1:-1, :-2] & p[1:-1, 2:]
    return M & ~inner


def runs(s, gap):
    """Largest run of sorted positions s with no gap over `gap`: (lo, hi, index mask)."""
    o = np.argsort(s); ss = s[o]
    br = np.nonzero(np.diff(ss) > gap)[0]
    starts = np.r_[0, br + 1]; ends = np.r_[br, len(ss) - 1]
    k = np.argmax(ss[ends] - ss[starts])
    sel = np.zeros(len(s), bool); sel[o[starts[k]:ends[k] + 1]] = True
    return ss[starts[k]], ss[ends[k]], sel


def fit_line(x, y, n):
    """The total least squares line through (x, y): unit normal on n's side, and tangent."""
    X = np.c_[x, y]; mu = X.mean(0)
    _, _, vt = np.linalg.svd(X - mu)
    t2 = vt[0]; n2 = np.array([-t2[1], t2[0]])
    if n2 @ n < 0:
        n2 = -n2
    return n2, np.array([-n2[1], n2[0]])


def find_sides(M, cell, P, conic=None):
    B = boundary(M)
    r, c = np.nonzero(B)
    if len(r) < 8:
        return []
    S = ndimage.gaussian_filter(M.astype(float), sigma=(cell[0] * P['sigma'], cell[1] * P['sigma']))
    gr, gc = np.gradient(S)
    nx, ny = -gc[r, c], -gr[r, c]
    nn = np.hypot(nx, ny); ok = nn > 1e-9
    phi = np.arctan2(ny, nx)
    x, y = c.astype(float), r.astype(float)
    alive = ok.copy()
    u = cell[0]  # a range cell in pixels
    tol, reach, gap, lmin = P['tol'] * u, P['reach'] * u, P['gap'] * u, P['lmin'] * u
    thetas = np.deg2rad(np.arange(0, 360, 1.0))
    cosang = np.cos(np.deg2rad(P['ang']))
    sides = []
    for _ in range(int(P['sides'])):
        if alive.sum() < lmin * P['dens']:
            break
        best = None
        for th in thetas:
            agree = alive & (np.cos(phi - th) >= cosang)
            if agree.sum() < lmin * P['dens']:
                continue
            rho = x[agree] * np.cos(th) + y[agree] * np.sin(th)
            lo = np.floor(rho.min()); h = np.bincount((rho - lo).astype(int))
            w = int(round(tol))
            cs = np.convolve(h, np.ones(2 * w + 1), 'same')
            k = np.argmax(cs)
            if best is None or cs[k] > best[0]:
                best = (cs[k], th, lo + k + 0.5)
        if best is None:
            break
        _, th, rho0 = best
        n = np.array([np.cos(th), np.sin(th)]); t = np.array([-n[1], n[0]])
        agree = alive & (np.cos(phi - th) >= cosang)
        rho = x * n[0] + y * n[1]; s = x * t[0] + y * t[1]
        inl = agree & (np.abs(rho - rho0) <= tol)
        if inl.sum() < 2:
            break
        s0, s1, sel = runs(s[inl], gap)
        idx = np.nonzero(inl)[0][sel]
        length = s1 - s0
        if os.environ.get('DBG'):
            print('cand', round(np.rad2deg(th), 1), round(rho0, 1), 'len', round(length, 1), 'n', len(idx), 'votes', best[0])
        if length < lmin or len(idx) < P['dens'] * length:
            # mark these as used so the vote moves on
            alive[idx] = False
            if length < lmin and len(sides) > 0 and best[0] < lmin * P['dens']:
                break
            continue
        # refit the line (total least squares) through the run, take the run again about it and
        # refit once more: the vote's window ties directions a few degrees apart
        n1, t1 = fit_line(x[idx], y[idx], n)
        mid1 = np.median(x[idx] * n1[0] + y[idx] * n1[1])
        again = alive & (np.cos(phi - np.arctan2(n1[1], n1[0])) >= cosang) & (np.abs(x * n1[0] + y * n1[1] - mid1) <= tol)
        if again.sum() >= 2:
            _, _, sel2 = runs(x[again] * t1[0] + y[again] * t1[1], gap)
            idx2 = np.nonzero(again)[0][sel2]
            if len(idx2) >= len(idx):
                idx = idx2
        n2, t2 = fit_line(x[idx], y[idx], n)
        rho2 = x * n2[0] + y * n2[1]; s2 = x * t2[0] + y * t2[1]
        s0, s1 = (s2[idx].min(), s2[idx].max())
        near = ok & (np.cos(phi - np.arctan2(n2[1], n2[0])) >= cosang) & (s2 >= s0) & (s2 <= s1) & (np.abs(rho2 - np.median(rho2[idx])) <= reach)
        # the median of the outermost boundary pixel at each position along the side
        sb = np.round(s2[near]).astype(int); rb = rho2[near]
        outer = {}
        for a, b, i in zip(sb, rb, np.nonzero(near)[0]):
            if b > outer.get(a, (-1e9, -1))[0]:
                outer[a] = (b, i)
        ks = np.array(sorted(outer)); vs = np.array([outer[k][0] for k in ks])
        rmed = float(np.quantile(vs, P['q']))
        # a side only where a line explains its boundary better than the outline's conic
        if conic is not None:
            oi = np.array([outer[k][1] for k in ks])
            if np.mean(conic(x[oi], y[oi]) ** 2) <= np.mean((vs - rmed) ** 2):
                alive[near] = False
                continue
        sides.append(dict(n=n2, t=t2, rho=rmed, s0=s0, s1=s1, e0=s0, e1=s1, corners=[]))
        alive[near] = False
    return sides


def apply_sides(M, sides, cell, P):
    R, C = M.shape
    yy, xx = np.mgrid[0:R, 0:C].astype(float)
    reach, cmax = P['reach'] * cell[0], P['corner'] * cell[0]
    # corners: adjacent sides whose lines meet near both runs' ends
    for i, a in enumerate(sides):
        for j, b in enumerate(sides):
            if j <= i or abs(a['n'] @ b['n']) > 0.95:
                continue
            A = np.array([a['n'], b['n']]); q = np.linalg.solve(A, [a['rho'], b['rho']])
            sa, sb = q @ a['t'], q @ b['t']
            da = min(abs(sa - a['s0']), abs(sa - a['s1'])); db = min(abs(sb - b['s0']), abs(sb - b['s1']))
            ina = a['s0'] - cmax <= sa <= a['s1'] + cmax; inb = b['s0'] - cmax <= sb <= b['s1'] + cmax
            if not (ina and inb and da <= cmax and db <= cmax):
                continue
            mb = 0.5 * (b['s0'] + b['s1']) * b['t'] + b['rho'] * b['n']
            convex = a['n'] @ mb <= a['rho']
            a['e0'], a['e1'] = min(a['e0'], sa), max(a['e1'], sa)
            b['e0'], b['e1'] = min(b['e0'], sb), max(b['e1'], sb)
            a['corners'].append((j, convex)); b['corners'].append((i, convex))
    N = M.copy()
    inside = []; strip = []; past = []
    for a in sides:
        rho = xx * a['n'][0] + yy * a['n'][1]; s = xx * a['t'][0] + yy * a['t'][1]
        strip.append((np.abs(rho - a['rho']) <= reach) & (s >= a['e0'] - 0.5) & (s <= a['e1'] + 0.5))
        inside.append(rho <= a['rho'] + 1e-9)
        past.append((s < a['s0']) | (s > a['s1']))
    cover = np.zeros(M.shape, int)
    for st in strip:
        cover += st
    for i, a in enumerate(sides):
        only = strip[i] & (cover == 1)
        v = inside[i].copy()
        for j, convex in a['corners']:
            # past the run's own ends, the partner's half-plane bounds it too
            w = (v & inside[j]) if convex else (v | inside[j])
            v = np.where(past[i], w, v)
        N[only] = v[only]
    for i, a in enumerate(sides):
        for j, convex in a['corners']:
            both = strip[i] & strip[j]
            N[both] = (inside[i] & inside[j])[both] if convex else (inside[i] | inside[j])[both]
    return N


def conic_fit(comp):
    """The least-squares conic through the component's boundary pixels, as a function giving
    each point's Sampson distance (pixels) to it; None for fewer than 6 pixels."""
    r, c = np.nonzero(boundary(comp))
    if len(r) < 6:
        return None
    x, y = c.astype(float), r.astype(float)
    mx, my = x.mean(), y.mean(); sc = max(x.std(), y.std(), 1.0)
    def design(x, y):
        u, v = (x - mx) / sc, (y - my) / sc
        return u, v, np.c_[u * u, u * v, v * v, u, v, np.ones_like(u)]
    _, _, D = design(x, y)
    _, _, vt = np.linalg.svd(D, full_matrices=False)
    a, b, cc, d, e, f = vt[-1]
    def dist(x, y):
        u, v, D = design(np.asarray(x, float), np.asarray(y, float))
        q = D @ vt[-1]
        gx = 2 * a * u + b * v + d; gy = b * u + 2 * cc * v + e
        return np.abs(q) / np.maximum(np.hypot(gx, gy), 1e-12) * sc
    return dist


def ellipse_rms(comp):
    """RMS Sampson distance (pixels) of the component's boundary pixels to their best-fit conic."""
    dist = conic_fit(comp)
    if dist is None:
        return 0.0
    r, c = np.nonzero(boundary(comp))
    return float(np.sqrt(np.mean(dist(c, r) ** 2)))


def straighten(f, cell, P):
    peak = f.max()
    if not (peak > 0):
        return f
    cut = OUT * peak
    M = f >= cut
    lab, n = ndimage.label(M)
    N = M.copy()
    for k in range(1, n + 1):
        comp = lab == k
        # an outline a conic fits to within `smooth` range cells (a disc, an ellipse) has no sides
        filled = ndimage.binary_fill_holes(comp)
        if ellipse_rms(filled) < P['smooth'] * cell[0]:
            continue
        sides = find_sides(comp, cell, P, conic_fit(filled))
        if sides:
            Nk = apply_sides(comp, sides, cell, P)
            N = (N & ~comp) | Nk
    out = f.copy()
    add = N & ~M; rem = M & ~N & (f < peak)
    out[add] = cut * 1.0001
    out[rem] = np.minimum(f[rem], cut * 0.9999)
    return out


def main():
    dirp = sys.argv[1]; args = sys.argv[2:]
    lo, hi = 1, 10**9
    if len(args) >= 2 and args[0].isdigit():
        lo, hi = int(args[0]), int(args[1]); args = args[2:]
    P = dict(DEF)
    for a in args:
        k, v = a.split('='); P[k] = float(v)
    cfg = os.environ.get('CFG', 'default')
    rows = {}
    for r in csv.DictReader(open(os.path.join(dirp, 'eval.csv'))):
        if r['config'] == cfg:
            rows[(r['condition'], int(r['seed']))] = r
    per = {}
    for js in sorted(glob.glob(os.path.join(dirp, 'traces', '*.json'))):
        stem = os.path.basename(js)[:-5]
        side = json.load(open(js)); tr = side.get('truth') or {}
        if not tr.get('mask_npy'):
            continue
        seed = int(stem.rsplit('_s', 1)[1])
        if not (lo <= seed <= hi):
            continue
        p = os.path.join(dirp, 'images', stem + '_' + tag(cfg) + '.npy')
        if not os.path.exists(p):
            continue
        iw, cell = geometry(side)
        mask = np.load(os.path.join(dirp, 'traces', tr['mask_npy'])).astype(np.float64)
        img = np.load(p).astype(np.float64)
        a = resample_score(img, iw, mask, tr['window']) + (artifact(img, iw, mask, tr['window']),)
        os.environ['STEM'] = stem
        o = straighten(img, cell, P)
        b = resample_score(o, iw, mask, tr['window']) + (artifact(o, iw, mask, tr['window']),)
        name = stem.rsplit('_s', 1)[0]
        per.setdefault(name, []).append((a, b))
        if os.environ.get('SAVE'):
            np.save(os.path.join(os.environ['SAVE'], stem + '.npy'), o)
    allm = []
    print('| shape | default s / h_e / w_e / art% | straight s / h_e / w_e / art% |')
    for name, v in per.items():
        a = np.mean([x[0] for x in v], 0); b = np.mean([x[1] for x in v], 0)
        allm.append((a, b))
        print('| %s | %.3f / %.3f / %.3f / %.1f | %.3f / %.3f / %.3f / %.1f |' % ((name,) + tuple(a) + tuple(b)))
    a = np.mean([x[0] for x in allm], 0); b = np.mean([x[1] for x in allm], 0)
    print('| mean | %.3f / %.3f / %.3f / %.1f | %.3f / %.3f / %.3f / %.1f |' % (tuple(a) + tuple(b)))


if __name__ == '__main__':
    main()

