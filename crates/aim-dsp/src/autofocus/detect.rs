//! Is there motion to correct? A still scene gives Theorem 1 an estimate of its own (the speckle
//! of scatterers beating in one range cell, the geometry beyond the quadratic): MPGA applied to it
//! moves a steady swipe's image (issue 29). Real motion is common to every scatterer; the scene's
//! term is not. So the echo is split by range into a near and a far half (disjoint scatterers),
//! Theorem 1 runs on each, and the test asks whether their chirp-to-chirp increments agree more
//! than two independent halves of a still scene do (a false-alarm rate calibrated by simulation)
//! and whether what they share is large enough to change the image.
use super::mpga::theorem1;
use super::shared::{remove_poly, RELEVANT_PHASE_RAD};
use crate::dechirp::IfMatrix;
use crate::fft::Fft;
use crate::m;
use crate::scratch::Scratch;
use alloc::vec;
use core::f64::consts::PI;

/// The statistic's threshold: the largest of 200 still traces (ten scenes x seeds 1 to 20; their
/// 99th percentile is 2.28), a false-alarm rate estimated under 1/201 = 0.5 %, measured by
/// `cargo run --profile test -p aim-lab --bin motion_detect -- calibrate 1 20` (docs/motion.md).
pub const STILL_THRESHOLD: f64 = 2.9;

/// Polynomial order removed from Theorem 1's estimate before its size is judged: MPGA removes
/// the quadratic (R_s), the cubic is the geometry of a scatterer off the centre.
const ORDER: usize = 3;

/// What the test measured.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MotionTest {
    /// Energy of the chirp-to-chirp range increment common to the range cells over its sampling
    /// variance were the cells independent (about 1 on a still scene, large under motion).
    pub statistic: f64,
    /// The statistic's threshold used ([`STILL_THRESHOLD`]).
    pub threshold: f64,
    /// Rms of Theorem 1's estimate, cubic removed, m.
    pub estimate_rms_m: f64,
    /// Coherence of neighbouring chirps, sum_n |<s(n), s(n+1)>| / sum_n energy (1 when each
    /// chirp is the last one turned by a phase; low when the motion between chirps decorrelates
    /// them or wraps the phase across the band).
    pub coherence: f64,
    /// Whether there is motion to correct: the statistic above the threshold and the estimate
    /// above [`RELEVANT_PHASE_RAD`].
    pub motion: bool,
}

/// Tests `ifm` (chirps x frequencies, dechirped to the scene centre) for motion common to the
/// scene; `None` when the data have too few chirps or no echo to tell.
///
/// Every range cell (an FFT bin of a row) gives Theorem 1's increment between neighbouring chirps
/// on its own: num_b(n) = Im(p_b(n)^* p_b(n+1)), den_b(n) its energy. Their energy-weighted mean
/// is Theorem 1's increment; a motion shifts every cell alike, while on a still scene cells hold
/// different scatterers and their increments scatter independently. The statistic compares the
/// mean's energy over the chirps (a quadratic in n removed: the scene's own range rates) with the
/// variance the cells' spread gives it.
pub fn motion_test(
    ifm: &IfMatrix,
    sound_speed: f64,
    centre_hz: f64,
    fft: &mut Fft,
) -> Option<MotionTest> {
    motion_test_in(
        ifm,
        sound_speed,
        centre_hz,
        fft,
        &mut Scratch::new(&mut [], 0),
    )
}

/// [`motion_test`] with the range profiles in `scratch` (memory the caller reuses).
pub(super) fn motion_test_in(
    ifm: &IfMatrix,
    sound_speed: f64,
    centre_hz: f64,
    fft: &mut Fft,
    scratch: &mut Scratch,
) -> Option<MotionTest> {
    let s = &ifm.spectra;
    let (nc, nf) = (s.n_chirps, s.n_freq);
    if nc < 8 || nf < 8 {
        return None;
    }
    let est = remove_poly(&theorem1(ifm, sound_speed)?, ORDER);
    let prof = scratch.take(s.data.len());
    prof.copy_from_slice(&s.data);
    fft.forward_chunks(prof, nf);
    let (mut mean, mut var) = (vec![0.0; nc - 1], vec![0.0; nc - 1]);
    let (mut coh, mut energy) = (0.0, 0.0);
    for n in 0..nc - 1 {
        let (a, b) = (
            &prof[n * nf..(n + 1) * nf],
            &prof[(n + 1) * nf..(n + 2) * nf],
        );
        let (mut num, mut den) = (0.0, 0.0);
        let mut inner = crate::C64::new(0.0, 0.0);
        for (x, y) in a.iter().zip(b) {
            let p = x.conj() * y;
            inner += p;
            num += p.im;
            den += 0.5 * (x.norm_sqr() + y.norm_sqr());
        }
        coh += inner.norm();
        energy += den;
        if !(den > 0.0) {
            continue;
        }
        let d = num / den;
        // Sandwich variance of a weighted mean of independent cells: sum (w_b (d_b - d))^2 / W^2.
        let v: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| {
                let w = 0.5 * (x.norm_sqr() + y.norm_sqr());
                let r = (x.conj() * y).im - d * w;
                r * r
            })
            .sum::<f64>()
            / (den * den);
        mean[n] = d;
        var[n] = v;
    }
    let mean = remove_poly(&mean, 2);
    let (e, v): (f64, f64) = (mean.iter().map(|x| x * x).sum(), var.iter().sum());
    if !(v > 0.0) || !e.is_finite() {
        return None;
    }
    let statistic = e / v;
    let estimate_rms_m = m::sqrt(est.iter().map(|x| x * x).sum::<f64>() / nc as f64);
    let kc = 4.0 * PI * centre_hz / sound_speed;
    let threshold = STILL_THRESHOLD;
    Some(MotionTest {
        statistic,
        threshold,
        estimate_rms_m,
        coherence: if energy > 0.0 { coh / energy } else { 0.0 },
        motion: statistic > threshold && kc * estimate_rms_m > RELEVANT_PHASE_RAD,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autofocus::testdata::{motion, synthetic, uniform};
    use alloc::vec::Vec;

    const C: f64 = 343.0;

    /// `count` reflectors at seeded random places over 20 x 10 cm at 0.40 m.
    fn patch(count: usize, seed: u64) -> Vec<(f64, f64, f64)> {
        let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        let mut next = || uniform(&mut state);
        (0..count)
            .map(|_| (-0.1 + 0.2 * next(), 0.35 + 0.1 * next(), 0.5 + next()))
            .collect()
    }

    fn test_of(points: &[(f64, f64, f64)], re: &[f64]) -> MotionTest {
        motion_test(&synthetic(points, re), C, 16_000.0, &mut Fft::new()).unwrap()
    }

    #[test]
    fn still_scenes_show_no_motion() {
        for seed in 1..=3 {
            let t = test_of(&patch(150, seed), &[0.0; 50]);
            assert!(!t.motion, "seed {seed}: {t:?}");
        }
        // A lone point off the centre: its geometry beyond the quadratic is in both halves
        // (its range side lobes), but it is not motion.
        let t = test_of(&[(0.05, 0.43, 1.0)], &[0.0; 50]);
        assert!(!t.motion, "{t:?}");
    }

    #[test]
    fn motion_common_to_the_scene_is_found() {
        // 1 mm of smooth motion: 0.6 rad at 16 kHz.
        let re = motion(50, 0.001);
        for seed in 1..=3 {
            let t = test_of(&patch(150, seed), &re);
            assert!(t.motion, "seed {seed}: {t:?}");
        }
        let t = test_of(&[(0.05, 0.43, 1.0)], &re);
        assert!(t.motion, "{t:?}");
    }

    #[test]
    fn too_few_chirps_or_no_echo_give_no_answer() {
        let mut ifm = synthetic(&[], &[0.0; 50]);
        assert!(motion_test(&ifm, C, 16_000.0, &mut Fft::new()).is_none());
        ifm.spectra.n_chirps = 4;
        ifm.spectra.data.truncate(4 * ifm.spectra.n_freq);
        assert!(motion_test(&ifm, C, 16_000.0, &mut Fft::new()).is_none());
    }

    fn autofocused(
        points: &[(f64, f64, f64)],
        re: &[f64],
    ) -> (IfMatrix, IfMatrix, crate::autofocus::AutofocusReport) {
        use crate::autofocus::{autofocus, AutofocusMethod};
        use crate::geometry::{Acquisition, Window};
        let acq = Acquisition::default();
        let before = synthetic(points, re);
        let mut after = before.clone();
        let w = Window::default_for(acq.range_m);
        let rep = autofocus(&mut after, &acq, &w, AutofocusMethod::Mpga, &mut Fft::new()).unwrap();
        (before, after, rep)
    }

    #[test]
    fn autofocus_leaves_a_still_scene_alone_and_warns_only_past_recovery() {
        let pts = patch(150, 4);
        let (before, after, rep) = autofocused(&pts, &[0.0; 50]);
        assert_eq!(before, after, "a still scene's data must not change");
        assert!(rep.motion_m.iter().all(|&v| v == 0.0));
        assert!(
            rep.after_test.is_none() && rep.warnings.is_empty(),
            "{rep:?}"
        );
        // Smooth motion of 1 mm: corrected, no warning.
        let (before, after, rep) = autofocused(&pts, &motion(50, 0.001));
        assert_ne!(before, after);
        assert!(rep.warnings.is_empty(), "{:?}", rep.warnings);
        // 8 mm jumps from chirp to chirp (seeded): far past a hand's, the warning.
        let mut state = 7u64;
        let wild: Vec<f64> = (0..50)
            .map(|_| 0.016 * (uniform(&mut state) - 0.5) * 2.0)
            .collect();
        let (_, _, rep) = autofocused(&pts, &remove_poly(&wild, 1));
        assert!(
            rep.warnings.iter().any(|w| w.contains("too uneven")),
            "{rep:?}"
        );
    }
}
