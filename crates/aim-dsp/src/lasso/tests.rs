//! The Lasso solvers against direct convolutions, the KKT conditions and each other.
use super::*;
use crate::fft::Fft;
use crate::m;

/// The column operator of a test problem.
fn op(rows: usize, cols: usize, k: &[C64], centre: usize) -> PointOperator {
    PointOperator::new(rows, cols, k, centre).unwrap()
}

#[test]
fn smooth_len_is_the_next_5_smooth_length() {
    let naive = |n: usize| {
        (n.max(1)..)
            .find(|&v| {
                let mut v = v;
                for p in [2, 3, 5] {
                    while v % p == 0 {
                        v /= p;
                    }
                }
                v == 1
            })
            .unwrap()
    };
    for n in 0..2000 {
        assert_eq!(smooth_len(n), naive(n), "{n}");
    }
    assert_eq!(smooth_len(159), 160);
}
use core::f64::consts::PI;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

fn c(re: f64, im: f64) -> C64 {
    C64::new(re, im)
}

fn rand_c(rng: &mut SmallRng) -> C64 {
    c(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
}

/// Direct (non-FFT) linear convolution of each column: the reference for R.
fn conv_direct(x: &[C64], rows: usize, cols: usize, k: &[C64], centre: usize) -> Vec<C64> {
    let mut out = vec![c(0.0, 0.0); x.len()];
    for j in 0..cols {
        for r in 0..rows {
            for (t, kt) in k.iter().enumerate() {
                let src = r as isize - (t as isize - centre as isize);
                if (0..rows as isize).contains(&src) {
                    out[r * cols + j] += kt * x[src as usize * cols + j];
                }
            }
        }
    }
    out
}

/// A kernel from a band response sampled on `n` bins: inverse DFT, centred, cut to `taps`.
fn kernel_from_band(h: &[C64], taps: usize) -> (Vec<C64>, usize) {
    let n = h.len();
    let mut buf = h.to_vec();
    Fft::new().inverse(&mut buf);
    let half = taps / 2;
    let k: Vec<C64> = (0..taps)
        .map(|t| buf[(t + n - half) % n] / n as f64)
        .collect();
    let peak = max_abs(&k);
    (k.iter().map(|v| v / peak).collect(), half)
}

/// A band of `width` of `n` DFT bins around 0 (a smeared, oversampled point response, as in a
/// real image whose pixels are finer than the range resolution), with a Gaussian dip of
/// `depth_db` a sixth of the band below its centre.
fn notch_band(n: usize, width: usize, depth_db: f64) -> Vec<C64> {
    (0..n)
        .map(|i| {
            let f = if i <= n / 2 {
                i as f64
            } else {
                i as f64 - n as f64
            };
            if f.abs() > width as f64 / 2.0 {
                return c(0.0, 0.0);
            }
            let u = (f + width as f64 / 6.0) / 1.5;
            c(libm::pow(10.0, -depth_db * m::exp(-u * u) / 20.0), 0.0)
        })
        .collect()
}

/// A sparse random X, its image R X plus complex noise of the given amplitude.
fn problem(
    seed: u64,
    rows: usize,
    cols: usize,
    k: &[C64],
    centre: usize,
    noise: f64,
) -> (Vec<C64>, Vec<C64>) {
    let mut rng = SmallRng::seed_from_u64(seed);
    let x: Vec<C64> = (0..rows * cols)
        .map(|_| {
            if rng.gen_bool(0.08) {
                rand_c(&mut rng) * 2.0
            } else {
                c(0.0, 0.0)
            }
        })
        .collect();
    let mut img = conv_direct(&x, rows, cols, k, centre);
    for v in img.iter_mut() {
        *v += rand_c(&mut rng) * noise;
    }
    (x, img)
}

fn tight(lambda_rel: f64, method: Method) -> LassoOptions {
    LassoOptions {
        lambda_rel,
        max_iter: 50_000,
        tol: 1e-15,
        method,
        kkt_tol: 1e-9,
    }
}

#[test]
fn cd_gram_is_the_dense_r_h_r() {
    let mut rng = SmallRng::seed_from_u64(11);
    let rows = 17;
    let k: Vec<C64> = (0..6).map(|_| rand_c(&mut rng)).collect();
    for centre in [0, 2, 5] {
        let g = cd::gram_dense(rows, &k, centre);
        let mut e = vec![c(0.0, 0.0); rows];
        for i in 0..rows {
            e.iter_mut().for_each(|v| *v = c(0.0, 0.0));
            e[i] = c(1.0, 0.0);
            let ri = conv_direct(&e, rows, 1, &k, centre);
            for j in 0..rows {
                e.iter_mut().for_each(|v| *v = c(0.0, 0.0));
                e[j] = c(1.0, 0.0);
                let rj = conv_direct(&e, rows, 1, &k, centre);
                let want: C64 = rj.iter().zip(&ri).map(|(a, b)| a.conj() * b).sum();
                assert!((g[j * rows + i] - want).norm() < 1e-12, "G[{j}][{i}]");
            }
        }
    }
}

#[test]
fn cd_meets_kkt_and_reaches_fista_objective_on_seeded_random_problems() {
    for seed in 0..4 {
        let mut rng = SmallRng::seed_from_u64(200 + seed);
        let (rows, cols) = (48, 5);
        let k: Vec<C64> = (0..9).map(|_| rand_c(&mut rng)).collect();
        let (_, img) = problem(seed, rows, cols, &k, 3, 0.05);
        let (x, st) = focus(&img, rows, cols, &k, 3, &tight(0.05, Method::Cd)).unwrap();
        assert!(st.converged);
        let v = kkt_violation(&mut op(rows, cols, &k, 3), &img, &x, st.lambda).unwrap();
        assert!(v < 1e-6, "seed {seed}: KKT violation {v} lambda");
        let f = objective(&mut op(rows, cols, &k, 3), &img, &x, st.lambda).unwrap();
        assert!((f - st.objective).abs() <= 1e-9 * f);
        let (_, sf) = focus(&img, rows, cols, &k, 3, &tight(0.05, Method::Fista)).unwrap();
        assert!(
            (f - sf.objective).abs() <= 1e-7 * f,
            "{f} vs {}",
            sf.objective
        );
        // The default tolerance (1e-3 lambda) is within 1e-4 of the optimum's objective.
        let (_, sd) = focus(
            &img,
            rows,
            cols,
            &k,
            3,
            &LassoOptions {
                method: Method::Cd,
                ..LassoOptions::default()
            }
            .with_rel(0.05),
        )
        .unwrap();
        assert!(sd.objective - f <= 1e-4 * f, "{} vs {f}", sd.objective);
    }
}

#[test]
fn cd_puts_a_point_on_its_row_on_an_oversampled_kernel() {
    // A smooth, heavily oversampled kernel (adjacent taps 0.99 correlated): one spike in, one
    // spike out, at the same row, whatever the grid.
    for (taps, s) in [(31, 4.0), (121, 16.0)] {
        let k: Vec<C64> = (0..taps)
            .map(|t| {
                let u = (t as f64 - (taps / 2) as f64) / s;
                c(m::exp(-u * u) * m::cos(1.3 * u), 0.0)
            })
            .collect();
        let rows = 3 * taps;
        let mut x = vec![c(0.0, 0.0); rows];
        x[rows / 2 + 7] = c(0.0, 1.0);
        let img = conv_direct(&x, rows, 1, &k, taps / 2);
        let cd = LassoOptions {
            method: Method::Cd,
            ..LassoOptions::default()
        };
        let (xs, _) = focus(&img, rows, 1, &k, taps / 2, &cd).unwrap();
        let peak = (0..rows).fold(0, |b, r| if xs[r].norm() > xs[b].norm() { r } else { b });
        assert_eq!(peak, rows / 2 + 7, "taps {taps}");
        let nz = xs.iter().filter(|v| v.norm() > 0.0).count();
        assert!(nz <= 3, "taps {taps}: {nz} non-zero");
    }
}

#[test]
fn operator_matches_direct_convolution_and_its_adjoint() {
    let mut rng = SmallRng::seed_from_u64(1);
    let (rows, cols) = (23, 4);
    let k: Vec<C64> = (0..7).map(|_| rand_c(&mut rng)).collect();
    let x: Vec<C64> = (0..rows * cols).map(|_| rand_c(&mut rng)).collect();
    let y: Vec<C64> = (0..rows * cols).map(|_| rand_c(&mut rng)).collect();
    for centre in [0, 3, 6] {
        let mut op = PointOperator::new(rows, cols, &k, centre).unwrap();
        let mut rx = vec![c(0.0, 0.0); x.len()];
        op.apply(&x, &mut rx);
        let want = conv_direct(&x, rows, cols, &k, centre);
        assert!(rx.iter().zip(&want).all(|(a, b)| (a - b).norm() < 1e-12));
        let mut rhy = vec![c(0.0, 0.0); y.len()];
        op.adjoint(&y, &mut rhy);
        let lhs: C64 = rx.iter().zip(&y).map(|(a, b)| a * b.conj()).sum();
        let rhs: C64 = x.iter().zip(&rhy).map(|(a, b)| a * b.conj()).sum();
        assert!((lhs - rhs).norm() < 1e-10 * lhs.norm().max(1.0));
    }
}

#[test]
fn lipschitz_bound_is_above_the_power_iteration_estimate() {
    let mut rng = SmallRng::seed_from_u64(2);
    let (rows, cols) = (40, 1);
    let k: Vec<C64> = (0..11).map(|_| rand_c(&mut rng)).collect();
    let mut op = PointOperator::new(rows, cols, &k, 5).unwrap();
    let mut v: Vec<C64> = (0..rows).map(|_| rand_c(&mut rng)).collect();
    let (mut a, mut b) = (vec![c(0.0, 0.0); rows], vec![c(0.0, 0.0); rows]);
    let mut est = 0.0;
    for _ in 0..500 {
        op.apply(&v, &mut a);
        op.adjoint(&a, &mut b);
        est = m::sqrt(b.iter().map(|z| z.norm_sqr()).sum::<f64>());
        v = b.iter().map(|z| z / est).collect();
    }
    assert!(
        op.lipschitz() >= 2.0 * est * (1.0 - 1e-12),
        "{} < {}",
        op.lipschitz(),
        2.0 * est
    );
    assert!(op.lipschitz() < 2.0 * est * 1.5, "bound too loose");
}

#[test]
fn kkt_holds_on_seeded_random_problems() {
    for seed in 0..4 {
        let mut rng = SmallRng::seed_from_u64(100 + seed);
        let (rows, cols) = (48, 5);
        let k: Vec<C64> = (0..9).map(|_| rand_c(&mut rng)).collect();
        let (_, img) = problem(seed, rows, cols, &k, 4, 0.05);
        let opts = tight(0.05, Method::Fista);
        let (x, st) = focus(&img, rows, cols, &k, 4, &opts).unwrap();
        let v = kkt_violation(&mut op(rows, cols, &k, 4), &img, &x, st.lambda).unwrap();
        assert!(v < 1e-5, "seed {seed}: KKT violation {v} lambda");
        assert!(x.iter().any(|z| z.norm() > 0.0) && x.iter().any(|z| z.norm() == 0.0));
        let f = objective(&mut op(rows, cols, &k, 4), &img, &x, st.lambda).unwrap();
        assert!((f - st.objective).abs() <= 1e-9 * f);
    }
}

#[test]
fn kkt_detects_a_wrong_solution() {
    let mut rng = SmallRng::seed_from_u64(7);
    let k: Vec<C64> = (0..5).map(|_| rand_c(&mut rng)).collect();
    let (x_true, img) = problem(7, 30, 3, &k, 2, 0.05);
    let lambda = lambda_abs(&img, 0.05);
    assert!(kkt_violation(&mut op(30, 3, &k, 2), &img, &x_true, lambda).unwrap() > 0.1);
}

#[test]
fn all_zero_image_gives_zero_without_iterating() {
    let k = [c(1.0, 0.0), c(0.5, 0.2)];
    let img = vec![c(0.0, 0.0); 12];
    let (x, st) = focus(&img, 4, 3, &k, 0, &LassoOptions::default()).unwrap();
    assert!(x.iter().all(|z| *z == c(0.0, 0.0)));
    assert_eq!(st.iterations, 0);
    assert_eq!(st.objective, 0.0);
}

#[test]
fn lambda_at_the_zero_threshold_gives_exactly_zero() {
    let mut rng = SmallRng::seed_from_u64(3);
    let k: Vec<C64> = (0..9).map(|_| rand_c(&mut rng)).collect();
    let (_, img) = problem(3, 40, 4, &k, 4, 0.1);
    let z = lambda_zero(&mut op(40, 4, &k, 4), &img).unwrap();
    let at = LassoOptions {
        lambda_rel: z * (1.0 + 1e-9),
        ..LassoOptions::default()
    };
    let (x, _) = focus(&img, 40, 4, &k, 4, &at).unwrap();
    assert!(x.iter().all(|v| *v == c(0.0, 0.0)));
    for big in [10.0 * z, 1e12] {
        let o = LassoOptions {
            lambda_rel: big,
            ..LassoOptions::default()
        };
        assert!(focus(&img, 40, 4, &k, 4, &o)
            .unwrap()
            .0
            .iter()
            .all(|v| *v == c(0.0, 0.0)));
    }
    // Even when iterating (ISTA from zero), the first step stays at zero at the threshold.
    let below = LassoOptions {
        lambda_rel: 0.9 * z,
        ..LassoOptions::default()
    };
    assert!(focus(&img, 40, 4, &k, 4, &below)
        .unwrap()
        .0
        .iter()
        .any(|v| v.norm() > 0.0));
}

#[test]
fn lambda_near_zero_converges_to_least_squares() {
    let mut rng = SmallRng::seed_from_u64(4);
    let mut k: Vec<C64> = (0..7).map(|_| rand_c(&mut rng) * 0.3).collect();
    k[3] += c(1.0, 0.0); // diagonally dominant: well conditioned
    let (_, img) = problem(4, 32, 3, &k, 3, 0.0);
    let o = LassoOptions {
        lambda_rel: 1e-12,
        max_iter: 20_000,
        tol: 1e-16,
        method: Method::Fista,
        kkt_tol: 1e-3,
    };
    let (x, st) = focus(&img, 32, 3, &k, 3, &o).unwrap();
    assert!(x.iter().all(|v| v.re.is_finite() && v.im.is_finite()));
    let energy: f64 = img.iter().map(|v| v.norm_sqr()).sum();
    assert!(
        st.objective < 1e-8 * energy,
        "objective {} vs energy {energy}",
        st.objective
    );
}

#[test]
fn stable_with_a_30_db_notch() {
    let (k, centre) = kernel_from_band(&notch_band(64, 24, 30.0), 31);
    let (rows, cols) = (80, 6);
    let (_, img) = problem(5, rows, cols, &k, centre, 0.01);
    for lambda_rel in [0.01, 1e-9] {
        let o = LassoOptions {
            lambda_rel,
            max_iter: 5000,
            tol: 1e-12,
            method: Method::Fista,
            kkt_tol: 1e-3,
        };
        let (x, st) = focus(&img, rows, cols, &k, centre, &o).unwrap();
        assert!(x.iter().all(|v| v.re.is_finite() && v.im.is_finite()));
        let energy: f64 = img.iter().map(|v| v.norm_sqr()).sum();
        assert!(
            st.objective < energy,
            "lambda_rel {lambda_rel}: objective {}",
            st.objective
        );
        assert!(
            max_abs(&x) < 1e3 * max_abs(&img),
            "blow-up: {}",
            max_abs(&x)
        );
    }
    let (x, st) = focus(&img, rows, cols, &k, centre, &tight(0.01, Method::Fista)).unwrap();
    assert!(kkt_violation(&mut op(rows, cols, &k, centre), &img, &x, st.lambda).unwrap() < 1e-4);
}

#[test]
fn stable_when_part_of_the_band_is_zero() {
    let mut band = notch_band(64, 24, 0.0);
    for v in band.iter_mut().take(8).skip(3) {
        *v = c(0.0, 0.0);
    }
    let (k, centre) = kernel_from_band(&band, 31);
    let (rows, cols) = (80, 6);
    let (_, img) = problem(6, rows, cols, &k, centre, 0.01);
    let (x, st) = focus(&img, rows, cols, &k, centre, &tight(0.01, Method::Fista)).unwrap();
    assert!(x.iter().all(|v| v.re.is_finite() && v.im.is_finite()));
    assert!(kkt_violation(&mut op(rows, cols, &k, centre), &img, &x, st.lambda).unwrap() < 1e-4);
    let o = LassoOptions {
        lambda_rel: 1e-12,
        max_iter: 3000,
        tol: 0.0,
        method: Method::Fista,
        kkt_tol: 1e-3,
    };
    let (x0, _) = focus(&img, rows, cols, &k, centre, &o).unwrap();
    assert!(x0.iter().all(|v| v.re.is_finite() && v.im.is_finite()));
    assert!(
        max_abs(&x0) < 1e3 * max_abs(&img),
        "blow-up: {}",
        max_abs(&x0)
    );
}

#[test]
fn fista_matches_ista_in_fewer_iterations() {
    let (k, centre) = kernel_from_band(&notch_band(64, 24, 12.0), 31);
    let (rows, cols) = (60, 4);
    let (_, img) = problem(8, rows, cols, &k, centre, 0.02);
    let o = |method| LassoOptions {
        lambda_rel: 0.01,
        max_iter: 200_000,
        tol: 1e-12,
        method,
        kkt_tol: 1e-3,
    };
    let (_, f) = focus(&img, rows, cols, &k, centre, &o(Method::Fista)).unwrap();
    let (_, i) = focus(&img, rows, cols, &k, centre, &o(Method::Ista)).unwrap();
    assert!(f.converged && i.converged);
    assert!(
        (f.objective - i.objective).abs() < 1e-6 * f.objective,
        "{} vs {}",
        f.objective,
        i.objective
    );
    assert!(
        f.iterations * 2 < i.iterations,
        "FISTA {} vs ISTA {}",
        f.iterations,
        i.iterations
    );
}

/// Direct 2-D linear convolution cropped to the image: the reference for the 2-D R.
fn conv2_direct(x: &[C64], rows: usize, cols: usize, k: &Kernel2d) -> Vec<C64> {
    let mut out = vec![c(0.0, 0.0); x.len()];
    for r in 0..rows {
        for j in 0..cols {
            for a in 0..k.rows {
                for b in 0..k.cols {
                    let sr = r as isize - (a as isize - k.centre_r as isize);
                    let sc = j as isize - (b as isize - k.centre_c as isize);
                    if (0..rows as isize).contains(&sr) && (0..cols as isize).contains(&sc) {
                        out[r * cols + j] +=
                            k.data[a * k.cols + b] * x[sr as usize * cols + sc as usize];
                    }
                }
            }
        }
    }
    out
}

fn rand_kernel2d(rng: &mut SmallRng, rows: usize, cols: usize, cr: usize, cc: usize) -> Kernel2d {
    Kernel2d {
        data: (0..rows * cols).map(|_| rand_c(rng)).collect(),
        rows,
        cols,
        centre_r: cr,
        centre_c: cc,
    }
}

#[test]
fn operator_2d_matches_direct_convolution_and_its_adjoint() {
    let mut rng = SmallRng::seed_from_u64(11);
    let (rows, cols) = (19, 13);
    let x: Vec<C64> = (0..rows * cols).map(|_| rand_c(&mut rng)).collect();
    let y: Vec<C64> = (0..rows * cols).map(|_| rand_c(&mut rng)).collect();
    for (cr, cc) in [(0, 0), (3, 2), (6, 4)] {
        let k = rand_kernel2d(&mut rng, 7, 5, cr, cc);
        let mut op = PointOperator2d::new(rows, cols, &k).unwrap();
        let mut rx = vec![c(0.0, 0.0); x.len()];
        op.apply(&x, &mut rx);
        let want = conv2_direct(&x, rows, cols, &k);
        assert!(rx.iter().zip(&want).all(|(a, b)| (a - b).norm() < 1e-11));
        let mut rhy = vec![c(0.0, 0.0); y.len()];
        op.adjoint(&y, &mut rhy);
        let lhs: C64 = rx.iter().zip(&y).map(|(a, b)| a * b.conj()).sum();
        let rhs: C64 = x.iter().zip(&rhy).map(|(a, b)| a * b.conj()).sum();
        assert!((lhs - rhs).norm() < 1e-10 * lhs.norm().max(1.0));
        // Power iteration on R^H R stays below the bound.
        let mut v = x.clone();
        let (mut a, mut b) = (vec![c(0.0, 0.0); x.len()], vec![c(0.0, 0.0); x.len()]);
        let mut est = 0.0;
        for _ in 0..300 {
            op.apply(&v, &mut a);
            op.adjoint(&a, &mut b);
            est = m::sqrt(b.iter().map(|z| z.norm_sqr()).sum::<f64>());
            v = b.iter().map(|z| z / est).collect();
        }
        assert!(op.lipschitz() >= 2.0 * est * (1.0 - 1e-12));
    }
    // A 1-column 2-D kernel is the 1-D operator.
    let k1: Vec<C64> = (0..7).map(|_| rand_c(&mut rng)).collect();
    let k2 = Kernel2d {
        data: k1.clone(),
        rows: 7,
        cols: 1,
        centre_r: 3,
        centre_c: 0,
    };
    let (mut a, mut b) = (vec![c(0.0, 0.0); x.len()], vec![c(0.0, 0.0); x.len()]);
    PointOperator::new(rows, cols, &k1, 3)
        .unwrap()
        .apply(&x, &mut a);
    PointOperator2d::new(rows, cols, &k2)
        .unwrap()
        .apply(&x, &mut b);
    assert!(a.iter().zip(&b).all(|(p, q)| (p - q).norm() < 1e-11));
}

#[test]
fn kkt_holds_on_a_seeded_random_2d_problem() {
    for seed in 0..3 {
        let mut rng = SmallRng::seed_from_u64(200 + seed);
        let (rows, cols) = (24, 17);
        let k = rand_kernel2d(&mut rng, 7, 5, 3, 2);
        let x_true: Vec<C64> = (0..rows * cols)
            .map(|_| {
                if rng.gen_bool(0.08) {
                    rand_c(&mut rng) * 2.0
                } else {
                    c(0.0, 0.0)
                }
            })
            .collect();
        let mut img = conv2_direct(&x_true, rows, cols, &k);
        for v in img.iter_mut() {
            *v += rand_c(&mut rng) * 0.05;
        }
        let opts = tight(0.05, Method::Fista);
        let (x, st) = solve(
            &mut PointOperator2d::new(rows, cols, &k).unwrap(),
            &img,
            &opts,
        )
        .unwrap();
        assert!(st.converged);
        let v = kkt_violation(
            &mut PointOperator2d::new(rows, cols, &k).unwrap(),
            &img,
            &x,
            st.lambda,
        )
        .unwrap();
        assert!(v < 1e-5, "seed {seed}: KKT violation {v} lambda");
        assert!(x.iter().any(|z| z.norm() > 0.0) && x.iter().any(|z| z.norm() == 0.0));
        let f = objective(
            &mut PointOperator2d::new(rows, cols, &k).unwrap(),
            &img,
            &x,
            st.lambda,
        )
        .unwrap();
        assert!((f - st.objective).abs() <= 1e-9 * f);
        assert!(
            kkt_violation(
                &mut PointOperator2d::new(rows, cols, &k).unwrap(),
                &img,
                &x_true,
                st.lambda
            )
            .unwrap()
                > 0.1
        );
    }
    let zero = vec![c(0.0, 0.0); 12];
    let k = rand_kernel2d(&mut SmallRng::seed_from_u64(1), 3, 3, 1, 1);
    let (x, st) = solve(
        &mut PointOperator2d::new(4, 3, &k).unwrap(),
        &zero,
        &LassoOptions::default(),
    )
    .unwrap();
    assert!(x.iter().all(|z| *z == c(0.0, 0.0)) && st.iterations == 0);
    let bad = Kernel2d {
        centre_c: 3,
        ..k.clone()
    };
    assert!(PointOperator2d::new(4, 3, &bad).is_err());
    let bad = Kernel2d { rows: 2, ..k };
    assert!(PointOperator2d::new(4, 3, &bad).is_err());
}

#[test]
fn phase_survives_the_soft_threshold() {
    let z = C64::from_polar(2.0, 0.7 * PI);
    let s = soft_threshold(z, 0.5);
    assert!((s.norm() - 1.5).abs() < 1e-12 && (s.arg() - z.arg()).abs() < 1e-12);
    assert_eq!(soft_threshold(z, 2.0), c(0.0, 0.0));
}

#[test]
fn bad_input_is_an_error() {
    let k = [c(1.0, 0.0)];
    let mut img = vec![c(1.0, 0.0); 6];
    let o = LassoOptions::default();
    assert!(focus(&img, 2, 2, &k, 0, &o).is_err());
    assert!(focus(&img, 2, 3, &k, 1, &o).is_err());
    assert!(focus(&img, 2, 3, &[], 0, &o).is_err());
    assert!(focus(&img, 2, 3, &[c(0.0, 0.0)], 0, &o).is_err());
    assert!(focus(&img, 0, 0, &k, 0, &o).is_err());
    let neg = LassoOptions {
        lambda_rel: -1.0,
        ..o
    };
    assert!(focus(&img, 2, 3, &k, 0, &neg).is_err());
    img[2] = c(f64::NAN, 0.0);
    assert_eq!(
        focus(&img, 2, 3, &k, 0, &o).unwrap_err(),
        DspError::NonFinite
    );
    let kn = [c(f64::INFINITY, 0.0)];
    assert_eq!(
        focus(&[c(1.0, 0.0); 6], 2, 3, &kn, 0, &o).unwrap_err(),
        DspError::NonFinite
    );
}
