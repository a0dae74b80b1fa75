#!/usr/bin/env python3
"""Prototype of two corner-aware edge models for issue 25, bar 3 (true size), branch outline28.

Neither beat `contrast` (the report of that session, and docs/focus.md section 6); kept so the
figures can be reproduced, not as a method.

Input: an `aim eval --keep-traces --methods morph,contrast,sva --out DIR` folder. The script
reproduces the shape metric in numpy (bilinear resample onto the truth window, object at 0.3 of
the resampled peak; artefact % at 0.1 on the image grid, nearest mask cell) and checks it against
eval.csv (`check`: prints MISMATCH for any figure off by more than 1e-9; none on los.toml and
heldout.toml). Then it re-places the edges of `morph`'s image with one of:

- `outline_fit` (default): the binary mask M minimising sum (d - K*M)^2 + beta |K|^2 perimeter
  over a band of `band` cells around the 0.3 outline, by raster-order ICM flips (the flip's
  change -2 sgn (R corr K) + |K|^2, R the residual), d = (f / A)^2 / s, A the local interior
  magnitude as contrast.rs takes it, K the separable sinc^2 intensity kernel of `kw` cells;
  `edge=1` lets only boundary pixels flip; `render=hard|dim` (dim: as contrast renders);
- `corner`: contrast's placement with each band pixel's level set by the nearest located boundary
  pixel's inside share a of a box (`box` cells): level * clip(sqrt(2 a), lo, 1), `passes` passes;
- `pe`: a port of contrast.rs's place_edges (reproduces `contrast`'s figures from `morph`'s
  pre-cut image).

`nc=DIR2`: `morph`'s image BEFORE the cut, from a second eval of the same suite run by a build whose
DenoiseConfig::guard is 0 (a temporary hook in src/cli/hiargs.rs, not committed:
`cfg.denoise.guard = env AIM_O28_GUARD`); the method runs on it and the cut `morph` applied
(its least non-zero value over its peak) is applied after. Without `nc` it runs on the cut image.

Usage: outline_proto.py DIR [SEED_LO SEED_HI] [check|pe|corner] [nc=DIR2] [key=value ...]
"""
import csv, json, sys, os, glob
import numpy as np
from scipy import ndimage

OUT = 0.3
FMT = os.environ.get('FMT', '%.3f / %.3f / %.3f / %.1f')

def resample_score(img, iw, mask, mw):
    rows, cols = mw['rows'], mw['cols']
    ir, ic = img.shape
    dx = (iw['x_m'][1] - iw['x_m'][0]) / (ic - 1)
    dy = (iw['y_m'][1] - iw['y_m'][0]) / (ir - 1)
    xs = mw['x_m'][0] + (mw['x_m'][1] - mw['x_m'][0]) * np.arange(cols) / (cols - 1)
    ys = mw['y_m'][0] + (mw['y_m'][1] - mw['y_m'][0]) * np.arange(rows) / (rows - 1)
    C = ((xs - iw['x_m'][0]) / dx)[None, :].repeat(rows, 0)
    R = ((ys - iw['y_m'][0]) / dy)[:, None].repeat(cols, 1)
    ok = (R >= 0) & (C >= 0) & (R <= ir - 1) & (C <= ic - 1)
    Rc, Cc = np.where(ok, R, 0), np.where(ok, C, 0)
    r0 = np.minimum(Rc.astype(int), max(ir - 2, 0)); c0 = np.minimum(Cc.astype(int), max(ic - 2, 0))
    r1 = np.minimum(r0 + 1, ir - 1); c1 = np.minimum(c0 + 1, ic - 1)
    tr, tc = Rc - r0, Cc - c0
    g = img
    v = (1 - tr) * ((1 - tc) * g[r0, c0] + tc * g[r0, c1]) + tr * ((1 - tc) * g[r1, c0] + tc * g[r1, c1])
    v = np.where(ok, v, 0.0)
    mx = v.max()
    if mx > 0 and np.isfinite(mx):
        v = v / mx
    obj = v >= OUT
    gt = mask > 0.5
    si, sg, sc = obj.sum(), gt.sum(), (obj & gt).sum()
    sim = sc / np.sqrt(si * sg) if si > 0 and sg > 0 else 0.0
    def ext(s):
        rr, cc = np.nonzero(s)
        if len(rr) == 0:
            return 0.0, 0.0
        return rr.max() - rr.min() + 1.0, cc.max() - cc.min() + 1.0
    hi, wi = ext(obj); hg, wg = ext(gt)
    return sim, abs(hi - hg) / hg, abs(wi - wg) / wg

def artifact(img, iw, mask, mw):
    ir, ic = img.shape
    peak = img.max()
    xs = iw['x_m'][0] + (iw['x_m'][1] - iw['x_m'][0]) * np.arange(ic) / (ic - 1)
    ys = iw['y_m'][0] + (iw['y_m'][1] - iw['y_m'][0]) * np.arange(ir) / (ir - 1)
    mdx = (mw['x_m'][1] - mw['x_m'][0]) / (mw['cols'] - 1)
    mdy = (mw['y_m'][1] - mw['y_m'][0]) / (mw['rows'] - 1)
    c = np.round((xs - mw['x_m'][0]) / mdx); r = np.round((ys - mw['y_m'][0]) / mdy)
    okc = (c >= 0) & (c < mw['cols']); okr = (r >= 0) & (r < mw['rows'])
    cc = np.clip(c, 0, mw['cols'] - 1).astype(int); rr = np.clip(r, 0, mw['rows'] - 1).astype(int)
    m = (mask[rr][:, cc] > 0.5) & okr[:, None] & okc[None, :]
    return 100.0 * ((img > 0.1 * peak) & ~m).sum() / (ir * ic)

def ellipse(ar, ac):
    hr, hc = int(np.floor(ar)), int(np.floor(ac))
    se = np.zeros((2 * hr + 1, 2 * hc + 1), bool)
    for dr in range(-hr, hr + 1):
        for dc in range(-hc, hc + 1):
            u = dr / ar if ar > 0 else 0; v = dc / ac if ac > 0 else 0
            se[dr + hr, dc + hc] = u * u + v * v <= 1 + 1e-9
    return se

def erode(b, se):
    return ndimage.binary_erosion(b, structure=se, border_value=1)

def dilate(b, se):
    return ndimage.binary_dilation(b, structure=se)

def local_mean(f, interior, wr, wc):
    k = np.ones((2 * wr + 1, 2 * wc + 1))
    s = ndimage.convolve(np.where(interior, f, 0.0), k, mode='constant')
    n = ndimage.convolve(interior.astype(float), k, mode='constant')
    return s, n

def edge_band(f, cell, reach, window):
    """contrast.rs's band: the 0.3 outline, the band of `reach` cells either side of it with an
    interior within `window` cells, and each band pixel's contrast g = f / local interior mean.
    Returns (peak, cut, outline, band, g)."""
    peak = f.max(); cut = OUT * peak
    outline = f >= cut
    se = ellipse(cell[0] * reach, cell[1] * reach)
    interior = erode(outline, se); near = dilate(outline, se)
    wr, wc = int(np.ceil(cell[0] * window)), int(np.ceil(cell[1] * window))
    s, n = local_mean(f, interior, wr, wc)
    band = near & ~interior & (n >= 0.5)
    local = np.where(n >= 0.5, s / np.maximum(n, 1e-300), 0)
    band &= local > 0
    g = np.where(band, f / np.where(local > 0, local, 1), 0)
    return peak, cut, outline, band, g

def render_edges(f, band, inside, g, lev, cut, peak):
    """contrast.rs's rendering: the boundary pixels of `inside` at cut * g / lev, the band's object
    pixels lifted to it, the rest capped under it; the peak and everything off the band unchanged
    (`lev` a level or one per pixel)."""
    out = f.copy()
    t = np.minimum(cut * g / lev, peak)
    p = np.pad(inside, 1, mode='edge')
    bnd = (p[:-2, 1:-1] != inside) | (p[2:, 1:-1] != inside) | (p[1:-1, :-2] != inside) | (p[1:-1, 2:] != inside)
    mod = band & (f < peak)
    out[mod & bnd] = t[mod & bnd]
    m2 = mod & ~bnd & inside; out[m2] = np.maximum(f[m2], t[m2])
    m3 = mod & ~bnd & ~inside; out[m3] = np.minimum(f[m3], t[m3])
    return out

def place_edges(f, cell, reach=0.5, window=1.5, level=0.8):
    peak, cut, outline, band, g = edge_band(f, cell, reach, window)
    inside = np.where(band, g >= level, outline)
    return render_edges(f, band, inside, g, level, cut, peak)

def kernel1(cell, reach):
    half = int(np.floor(max(cell, 1e-3) * reach))
    n = np.arange(-half, half + 1)
    u = np.pi * n / max(cell, 1e-3)
    k = np.where(n == 0, 1.0, (np.sin(u) / np.where(n == 0, 1, u)) ** 2)
    return k / k.sum()

def outline_fit(f, cell, P):
    """The binary edge fit; returns the rendered magnitude image."""
    peak = f.max(); cut = OUT * peak
    outline = f >= cut
    band_se = ellipse(cell[0] * P['band'], cell[1] * P['band'])
    int_se = ellipse(cell[0] * P['reach'], cell[1] * P['reach'])
    interior = erode(outline, int_se)
    near = dilate(outline, band_se)
    wr, wc = int(np.ceil(cell[0] * P['window'])), int(np.ceil(cell[1] * P['window']))
    if P.get('amode', 0) > 0.5:
        f_ = f * f
    else:
        f_ = f
    s, n = local_mean(f_, interior, wr, wc)
    # A: local interior level; where the window holds no interior, a wider one, then the global.
    A = np.where(n >= 0.5, s / np.maximum(n, 1e-300), np.nan)
    s2, n2 = local_mean(f_, interior, 3 * wr, 3 * wc)
    A = np.where(np.isnan(A) & (n2 >= 0.5), s2 / np.maximum(n2, 1e-300), A)
    if interior.any():
        A = np.where(np.isnan(A), f_[interior].mean(), A)
    else:
        return f.copy()
    if P.get('amode', 0) > 0.5:
        A = np.sqrt(A)
    ky = kernel1(cell[0] * P['kw'], P['kreach']); kx = kernel1(cell[1] * P['kw'], P['kreach'])
    K = np.outer(ky, kx); hy, hx = len(ky) // 2, len(kx) // 2
    K2 = (K * K).sum()
    d = (f / A) ** 2 / P['s']
    free = near & ~interior
    M = outline.copy().astype(float)
    rows, cols = f.shape
    # Residual over a region padded by the kernel's reach.
    def conv(x):
        return ndimage.convolve1d(ndimage.convolve1d(x, ky, axis=0, mode='constant'), kx, axis=1, mode='constant')
    R = d - conv(M)
    # Only pixels within reach of the free band count (elsewhere the residual is no concern).
    W = dilate(free, np.ones((2 * hy + 1, 2 * hx + 1), bool)).astype(float)
    Rp = np.pad(R, ((hy, hy), (hx, hx))); Wp = np.pad(W, ((hy, hy), (hx, hx)))
    beta = P['beta'] * K2
    idx = np.argwhere(free)
    for sweep in range(P['sweeps']):
        changed = 0
        for (r, c) in idx:
            win = Rp[r:r + 2 * hy + 1, c:c + 2 * hx + 1]
            ww = Wp[r:r + 2 * hy + 1, c:c + 2 * hx + 1]
            kw = K * ww
            corr = (win * kw).sum(); k2 = (kw * K).sum()
            sgn = 1.0 if M[r, c] < 0.5 else -1.0  # +1: 0 -> 1
            dE = -2 * sgn * corr + k2
            # perimeter: disagreeing 4-neighbours
            nb = 0.0; cnt = 0
            for (rr, cc) in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
                if 0 <= rr < rows and 0 <= cc < cols:
                    nb += M[rr, cc]; cnt += 1
            if P.get('edge', 1) > 0.5:
                # only pixels on the mask's boundary flip (the mask grows or shrinks at its edge)
                if (sgn > 0 and nb == 0) or (sgn < 0 and nb == cnt):
                    continue
            # flipping to 1: disagreements go from nb to cnt - nb
            if sgn > 0:
                dE += beta * ((cnt - nb) - nb)
            else:
                dE += beta * (nb - (cnt - nb))
            if dE < 0:
                M[r, c] = 1.0 - M[r, c]
                win -= sgn * K
                changed += 1
        if changed == 0:
            break
    inside = M > 0.5
    out = f.copy()
    if P['render'] == 'dim':
        # as contrast renders: each band pixel at cut * (f / A) / lev, the object over the cut,
        # the rest under it
        lev = np.sqrt(0.5 * P['s'])
        t = np.minimum(cut * (f / A) / lev, peak)
        tgt = free & (f < peak)
        lift = tgt & inside; out[lift] = np.maximum(np.maximum(f[lift], t[lift]), cut * 1.0001)
        low = tgt & ~inside; out[low] = np.minimum(np.minimum(f[low], t[low]), cut * 0.9999)
    if P['render'] == 'hard':
        tgt = free & (f < peak)
        lift = tgt & inside; out[lift] = np.maximum(f[lift], cut * 1.0001)
        low = tgt & ~inside; out[low] = np.minimum(f[low], cut * 0.9999)
    return out


DEF = dict(band=1.0, reach=0.5, window=1.5, kw=1.0, kreach=1.0, s=1.0, beta=0.0, sweeps=6, render='hard', level=0.8, box=1.0, lo=0.6, passes=2)

def geometry(side):
    acq = side['acquisition']
    rng = acq['range_m']
    iw = dict(x_m=[-0.2, 0.2], y_m=[rng - 0.125, rng + 0.125], rows=101, cols=161)
    dy = 0.25 / 100; dx = 0.4 / 160
    c = acq['sound_speed']; ch = acq['chirp']
    band = max(abs(ch['f1'] - ch['f0']), 1.0); fc = 0.5 * (ch['f0'] + ch['f1'])
    cell = (c / (2 * band) / dy, (c / fc) * rng / (2 * max(acq['aperture_m'], 1e-6)) / dx)
    return iw, cell

def tag(cfg):
    return ''.join(ch if ch.isalnum() else '_' for ch in cfg)

def main():
    dirp = sys.argv[1]
    args = sys.argv[2:]
    lo, hi = 1, 10**9
    if len(args) >= 2 and args[0].isdigit():
        lo, hi = int(args[0]), int(args[1]); args = args[2:]
    P = dict(DEF)
    check = False; nc = None
    for a in args:
        if a in ('pe', 'corner'):
            continue
        if a == 'check':
            check = True; continue
        k, v = a.split('=')
        if k == 'nc':
            nc = v; continue
        P[k] = v if k == 'render' else (int(v) if k == 'sweeps' else float(v))
    rows = list(csv.DictReader(open(os.path.join(dirp, 'eval.csv'))))
    # map (condition, seed) -> stem by matching the default row's similarity to the npy's score
    by = {}
    for r in rows:
        by.setdefault((r['group'], r['condition'], int(r['seed'])), {})[r['config']] = r
    res = []
    for key, cf in sorted(by.items()):
        g, cond, seed = key
        if not (lo <= seed <= hi):
            continue
        res.append((key, cf))
    return dirp, res, P, check, nc

def score_all(dirp, res, P, check, nc, method):
    out = []
    stems = [os.path.basename(p)[:-5] for p in glob.glob(os.path.join(dirp, 'traces', '*.json'))]
    for key, cf in res:
        g, cond, seed = key
        r = cf.get('denoise morph')
        if r is None or not r['similarity']:
            continue
        # find the stem whose morph npy reproduces the csv
        cand = [s for s in stems if s.endswith('_s%d' % seed)]
        hit = None
        for s in cand:
            side = json.load(open(os.path.join(dirp, 'traces', s + '.json')))
            tr = side.get('truth') or {}
            if not tr.get('mask_npy'):
                continue
            iw, cell = geometry(side)
            mask = np.load(os.path.join(dirp, 'traces', tr['mask_npy'])).astype(np.float64)
            img = np.load(os.path.join(dirp, 'images', s + '_denoise_morph.npy')).astype(np.float64)
            sc = resample_score(img, iw, mask, tr['window'])
            if abs(sc[0] - float(r['similarity'])) < 1e-6 and abs(sc[1] - float(r['height_error'])) < 1e-9:
                hit = (s, side, iw, cell, mask, tr['window'], img); break
        if hit is None:
            continue
        s, side, iw, cell, mask, mw, img = hit
        row = dict(group=g, cond=cond, seed=seed)
        for cfg in ('denoise morph', 'denoise contrast', 'default'):
            rr = cf.get(cfg)
            p = os.path.join(dirp, 'images', s + '_' + tag(cfg) + '.npy')
            if rr is None or not os.path.exists(p):
                continue
            im = np.load(p).astype(np.float64)
            sc = resample_score(im, iw, mask, mw); art = artifact(im, iw, mask, mw)
            row[cfg] = sc + (art,)
            if check:
                ref = (float(rr['similarity']), float(rr['height_error']), float(rr['width_error']), float(rr['artifact_pct']))
                if max(abs(a - b) for a, b in zip(row[cfg], ref)) > 1e-9:
                    print('MISMATCH', s, cfg, row[cfg], ref)
        if method is not None:
            src = img
            cutrel = None
            if nc:
                src = np.load(os.path.join(nc, 'images', s + '_denoise_morph.npy')).astype(np.float64)
                nz = img[img > 0]
                cutrel = nz.min() / img.max() if len(nz) else 0.0
            o = method(src, cell, P)
            if cutrel is not None:
                o = np.where(o < cutrel * o.max(), 0.0, o)
            row['new'] = resample_score(o, iw, mask, mw) + (artifact(o, iw, mask, mw),)
        out.append(row)
    return out

def table(out, cols):
    groups = {}
    for r in out:
        groups.setdefault((r['group'], r['cond']), []).append(r)
    allm = {c: [] for c in cols}
    print('| condition | ' + ' | '.join('%s s / h_e / w_e / art%%' % c for c in cols) + ' |')
    for k, rs in groups.items():
        cells = []
        for c in cols:
            v = np.array([r[c] for r in rs if c in r])
            if len(v) == 0:
                cells.append('-'); continue
            m = v.mean(0); allm[c].append(m)
            cells.append(FMT % tuple(m))
        print('| %s | %s |' % (k[1], ' | '.join(cells)))
    if os.environ.get('BYGROUP'):
        gm = {}
        for k, rs in groups.items():
            for c in cols:
                v = np.array([r[c] for r in rs if c in r])
                if len(v):
                    gm.setdefault((k[0], c), []).append(v.mean(0))
        for g in dict.fromkeys(k[0] for k in groups):
            print('| group: %s | %s |' % (g, ' | '.join(FMT % tuple(np.mean(gm[(g, c)], 0)) if (g, c) in gm else '-' for c in cols)))
    cells = []
    for c in cols:
        m = np.mean(allm[c], 0) if allm[c] else [np.nan] * 4
        cells.append(FMT % tuple(m))
    print('| mean | %s |' % ' | '.join(cells))

def corner_edges(f, cell, P):
    """contrast's edge placement with each band pixel's level set by the corner it faces: the
    share a of a box (P['box'] cells) inside the located object, taken at the band pixel's
    NEAREST boundary pixel (1/2 on a straight edge, theta / 2 pi at a corner of angle theta), the
    level level * sqrt(2 a) (clamped to P['lo'] of it); P['passes'] passes from contrast's mask."""
    level = P['level']
    peak, cut, outline, band, g = edge_band(f, cell, P['reach'], P['window'])
    lev = np.full(f.shape, level)
    inside = np.where(band, g >= lev, outline)
    br, bc = max(1, int(round(cell[0] * P['box']))), max(1, int(round(cell[1] * P['box'])))
    for _ in range(int(P['passes'])):
        if P.get('src', 0) > 0.5:
            inside = outline.copy()  # corners read on the 0.3 outline itself
        share = ndimage.uniform_filter(inside.astype(float), size=(2 * br + 1, 2 * bc + 1), mode='constant')
        p = np.pad(inside, 1, mode='edge')
        bnd = inside & ((p[:-2, 1:-1] != inside) | (p[2:, 1:-1] != inside) | (p[1:-1, :-2] != inside) | (p[1:-1, 2:] != inside))
        if not bnd.any():
            break
        # nearest boundary pixel of each pixel (anisotropic: distances in cells)
        _, (ir, ic) = ndimage.distance_transform_edt(~bnd, sampling=(1 / cell[0], 1 / cell[1]), return_indices=True)
        a = share[ir, ic]
        if P.get('a0', 0) > 0:
            # hybrid: contrast's edge, but the 0.3 outline kept near a corner (share under a0)
            inside = np.where(band, (g >= level) | (outline & (a < P['a0'])), outline)
            lev = np.where(band & outline & (a < P['a0']) & (g < level), np.maximum(g, 1e-12) * 0.9999, level)
            lev = np.where(lev <= 0, level, lev)
            if P.get('src', 0) > 0.5:
                break
            continue
        lev = level * np.clip(np.sqrt(2 * a), P['lo'], 1.0)
        inside = np.where(band, g >= lev, outline)
    return render_edges(f, band, inside, g, lev, cut, peak)

if __name__ == '__main__':
    dirp, res, P, check, nc = main()
    meth = None if P.get('none') else outline_fit
    if 'corner' in sys.argv:
        meth = corner_edges
    if 'pe' in sys.argv:
        meth = lambda f, cell, P: place_edges(f, cell)
    out = score_all(dirp, res, P, check, nc, meth if not check else None)
    table(out, ['denoise morph', 'denoise contrast'] + (['new'] if not check else []))
