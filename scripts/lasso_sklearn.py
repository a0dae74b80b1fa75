#!/usr/bin/env python3
"""scikit-learn's Lasso on the real problem of benches/lasso.rs, for comparison with aim's FISTA/ISTA.

Same problem, bit for bit: the 64-bit LCG, the 31-tap kernel and the sparse X of benches/lasso.rs.
aim minimises  ||I - R X||^2 + lam ||X||_1  (lam = 0.01 max|I|), over all 101 columns at once.
sklearn minimises per target column  1/(2n) ||y - A w||^2 + alpha ||w||_1  (n = 161 rows), so
alpha = lam / (2 n) gives the same minimiser, and aim's objective is 2 n times sklearn's.

Usage: python3 scripts/lasso_sklearn.py   (needs numpy and scikit-learn)
"""
import time

import numpy as np
from sklearn.linear_model import Lasso

ROWS, COLS, TAPS, CENTRE = 161, 101, 31, 15
MASK = (1 << 64) - 1


class Lcg:
    def __init__(self, seed):
        self.s = seed

    def next(self):
        self.s = (self.s * 6364136223846793005 + 1442695040888963407) & MASK
        return (self.s >> 11) / float(1 << 53)


def kernel():
    m = np.arange(TAPS) - CENTRE
    return np.exp(-((m / 6.0) ** 2)) * np.cos(2 * np.pi * m / 9.0)


def operator(k):
    """A[r, s] = k[r - s + centre]: column s of A is the point response of a point at row s."""
    a = np.zeros((ROWS, ROWS))
    for r in range(ROWS):
        for s in range(ROWS):
            t = r - s + CENTRE
            if 0 <= t < TAPS:
                a[r, s] = k[t]
    return a


def problem(a):
    g = Lcg(2018)
    x = np.zeros((ROWS, COLS))
    for r in range(ROWS):
        for c in range(COLS):
            if g.next() < 0.05:
                x[r, c] = 2 * g.next() - 1
    img = a @ x
    for r in range(ROWS):
        for c in range(COLS):
            img[r, c] += 0.01 * (2 * g.next() - 1)
    return img


def objective(a, img, x, lam):
    return float(np.sum((img - a @ x) ** 2) + lam * np.sum(np.abs(x)))


def main():
    a = operator(kernel())
    img = problem(a)
    lam = 0.01 * np.max(np.abs(img))
    print(f"sum of image {img.sum():.9f}, lambda {lam:.9f}")
    for tol in (1e-4, 1e-6, 1e-8):
        model = Lasso(alpha=lam / (2 * ROWS), fit_intercept=False, tol=tol, max_iter=100_000)
        best = None
        for _ in range(5):
            t0 = time.perf_counter()
            model.fit(a, img)
            dt = time.perf_counter() - t0
            best = dt if best is None else min(best, dt)
        x = model.coef_.T  # (n_targets, n_features) -> rows x cols
        its = np.max(model.n_iter_) if np.ndim(model.n_iter_) else model.n_iter_
        print(
            f"sklearn Lasso tol {tol:g}: objective {objective(a, img, x, lam):.9f} (aim scaling), "
            f"best of 5 {best * 1e3:.1f} ms, max coordinate-descent epochs {its}"
        )


if __name__ == "__main__":
    main()
