//! The proximal-gradient loop (FISTA with adaptive restart, or ISTA) for any [`LinOp`].
use super::{l1, max_abs, soft_threshold, LassoOptions, LassoStats, LinOp, Method};
use crate::{m, C64};
use alloc::vec;
use alloc::vec::Vec;

/// The solution for an absolute lambda: X = 0 without iterating when the image is zero or lambda
/// is at or above the zero threshold 2 max |R^H I|, else [`iterate`].
pub(super) fn solve_at<O: LinOp>(
    op: &mut O,
    image: &[C64],
    lambda: f64,
    opts: &LassoOptions,
) -> (Vec<C64>, LassoStats) {
    let lip = op.lipschitz();
    let energy: f64 = image.iter().map(|v| v.norm_sqr()).sum();
    let zero = vec![C64::new(0.0, 0.0); image.len()];
    let done = |iterations| LassoStats {
        iterations,
        objective: energy,
        lambda,
        converged: true,
        lipschitz: lip,
        column_iterations: 0,
    };
    if energy == 0.0 {
        return (zero, done(0));
    }
    let mut g = zero.clone();
    op.adjoint(image, &mut g);
    if 2.0 * max_abs(&g) <= lambda {
        return (zero, done(0));
    }
    iterate(op, image, lambda, lip, opts)
}

/// iterations (a restart, the turn of a ripple) change the objective very little long before the end.
const PATIENCE: usize = 10;

/// Buffers of one proximal-gradient run.
struct State {
    x: Vec<C64>,
    x_prev: Vec<C64>,
    rx: Vec<C64>,
    rx_prev: Vec<C64>,
    y: Vec<C64>,
    ry: Vec<C64>,
    resid: Vec<C64>,
    grad: Vec<C64>,
}

impl State {
    fn new(len: usize) -> Self {
        let z = vec![C64::new(0.0, 0.0); len];
        State {
            x: z.clone(),
            x_prev: z.clone(),
            rx: z.clone(),
            rx_prev: z.clone(),
            y: z.clone(),
            ry: z.clone(),
            resid: z.clone(),
            grad: z,
        }
    }
}

/// The proximal-gradient loop: one R and one R^H per iteration (R Y follows from R X by linearity).
fn iterate<O: LinOp>(
    op: &mut O,
    image: &[C64],
    lambda: f64,
    lip: f64,
    opts: &LassoOptions,
) -> (Vec<C64>, LassoStats) {
    let mut s = State::new(image.len());
    let step = 1.0 / lip;
    let mut t = 1.0;
    let mut f_prev: f64 = image.iter().map(|v| v.norm_sqr()).sum();
    let mut converged = false;
    let mut iterations = 0;
    let mut calm = 0;
    while iterations < opts.max_iter {
        iterations += 1;
        // Gradient step at Y: Z = Y - step * 2 R^H (R Y - I), then the prox of step * lambda |.|.
        for ((r, ry), i) in s.resid.iter_mut().zip(&s.ry).zip(image) {
            *r = ry - i;
        }
        op.adjoint(&s.resid, &mut s.grad);
        core::mem::swap(&mut s.x_prev, &mut s.x);
        core::mem::swap(&mut s.rx_prev, &mut s.rx);
        for ((xn, y), g) in s.x.iter_mut().zip(&s.y).zip(&s.grad) {
            *xn = soft_threshold(y - g * (2.0 * step), step * lambda);
        }
        op.apply(&s.x, &mut s.rx);
        let f = residual_energy(image, &s.rx) + lambda * l1(&s.x);
        // The proximal-gradient loop runs FISTA for `Cd` too (the 2-D operator has no banded Gram).
        let beta = match opts.method {
            Method::Ista => 0.0,
            Method::Fista | Method::Cd if f > f_prev => {
                t = 1.0; // adaptive restart: drop the momentum that overshot
                0.0
            }
            Method::Fista | Method::Cd => {
                let t_next = 0.5 * (1.0 + m::sqrt(1.0 + 4.0 * t * t));
                let b = (t - 1.0) / t_next;
                t = t_next;
                b
            }
        };
        extrapolate(&mut s, beta);
        let change = (f - f_prev).abs() / f_prev.max(f64::MIN_POSITIVE);
        f_prev = f;
        calm = if change < opts.tol { calm + 1 } else { 0 };
        if calm >= PATIENCE {
            converged = true;
            break;
        }
    }
    let stats = LassoStats {
        iterations,
        objective: f_prev,
        lambda,
        converged,
        lipschitz: lip,
        column_iterations: iterations,
    };
    (s.x, stats)
}
pub(super) fn residual_energy(image: &[C64], rx: &[C64]) -> f64 {
    image.iter().zip(rx).map(|(i, r)| (i - r).norm_sqr()).sum()
}

/// Y = X + beta (X - X_prev), and R Y likewise from R X and R X_prev.
fn extrapolate(s: &mut State, beta: f64) {
    for (((y, x), xp), (ry, (rx, rxp))) in
        s.y.iter_mut()
            .zip(&s.x)
            .zip(&s.x_prev)
            .zip(s.ry.iter_mut().zip(s.rx.iter().zip(&s.rx_prev)))
    {
        *y = x + (x - xp) * beta;
        *ry = rx + (rx - rxp) * beta;
    }
}
