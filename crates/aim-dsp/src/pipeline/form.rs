//! Image formation: one former (RMA or back-projection) for any sub-aperture of the range
//! spectra, and the looks it makes (the multi-look magnitude, and the full-band complex image when
//! someone needs it).
use super::{Config, Context, Former};
use crate::backprojection::{backproject, BpMode};
use crate::fft::Fft;
use crate::geometry::Acquisition;
use crate::image::{ComplexImage, Image};
use crate::multilook::{combine, sub_apertures, sub_bands};
use crate::rma::{rma_in, RmaOptions};
use crate::spectra::RangeSpectra;
use crate::{DspError, C64};
use core::sync::atomic::Ordering;
use rayon::prelude::*;
use std::cell::RefCell;
use std::vec::Vec;

std::thread_local! {
    /// The FFT plans of the looks formed on this thread (see [`looks`]).
    static LOOK_FFT: RefCell<Fft> = RefCell::new(Fft::new());
}

/// The configured former over the nominal positions.
pub(super) struct ImageFormer<'a> {
    pub(super) cfg: &'a Config,
    pub(super) positions: &'a [[f64; 2]],
}

impl ImageFormer<'_> {
    /// The complex image of `s`, whose first chirp is chirp `n0` of the acquisition.
    pub(super) fn form(
        &self,
        s: &RangeSpectra,
        n0: usize,
        fft: &mut Fft,
    ) -> Result<ComplexImage, DspError> {
        self.form_in(s, n0, fft, &mut [])
    }

    /// [`ImageFormer::form`] with the RMA's azimuth spectra in `spare` where it suffices
    /// (memory no longer needed whose pages are in: `rma_in`).
    pub(super) fn form_in(
        &self,
        s: &RangeSpectra,
        n0: usize,
        fft: &mut Fft,
        spare: &mut [C64],
    ) -> Result<ComplexImage, DspError> {
        let (cfg, acq) = (self.cfg, &self.cfg.acq);
        let n = s.n_chirps;
        let sub = Acquisition {
            n_chirps: n,
            aperture_m: acq.spacing_m() * (n - 1) as f64,
            ..acq.clone()
        };
        let x_offset_m = self.positions[n0][0] + 0.5 * sub.aperture_m;
        match cfg.former.method {
            Former::Rma => rma_in(
                s,
                &sub,
                &cfg.window,
                &RmaOptions {
                    x_offset_m,
                    bistatic_exact: cfg.former.bistatic_exact,
                    ..RmaOptions::default()
                },
                fft,
                spare,
            ),
            Former::Bp => backproject(
                s,
                &self.positions[n0..n0 + n],
                acq.mic_offset_m,
                acq.sound_speed,
                &cfg.window,
                BpMode::Oversampled(16),
                fft,
            ),
        }
    }
}

/// What the former made: the magnitude image (multi-look, or the full-band one for a single look)
/// and, when asked for or needed, the full-band complex image.
pub(super) struct Looks {
    pub(super) image: Image,
    pub(super) complex: Option<ComplexImage>,
    pub(super) count: usize,
}

/// Forms the looks of `spectra`; the full-band complex image only when `full` (a single look
/// needs it anyway), in `spare`'s memory where it suffices. Checks the cancellation flag between
/// looks.
pub(super) fn looks(
    spectra: &RangeSpectra,
    former: &ImageFormer<'_>,
    full: bool,
    ctx: &mut Context,
    spare: &mut [C64],
) -> Result<Looks, DspError> {
    let cfg = former.cfg;
    let multi = cfg.looks.multi();
    let complex = if full || !multi {
        Some(former.form_in(spectra, 0, &mut ctx.fft, spare)?)
    } else {
        None
    };
    if !multi {
        let data = complex.as_ref().map_or_else(Vec::new, |c| {
            c.data.iter().map(magnitude).collect::<Vec<f64>>()
        });
        return Ok(Looks {
            image: Image {
                window: cfg.window,
                data,
            },
            complex,
            count: 1,
        });
    }
    let l = &cfg.looks;
    let mut jobs = Vec::new();
    for (n0, len) in sub_apertures(spectra.n_chirps, l.sub_apertures, l.overlap) {
        let sa = spectra.sub_aperture(n0, n0 + len);
        jobs.extend(
            sub_bands(&sa, l.sub_bands, l.overlap)
                .into_iter()
                .map(|sb| (n0, sb)),
        );
    }
    // The looks are independent: they run in parallel (rayon), each worker thread with its own
    // FFT plans, kept for the thread's next run. `collect` keeps their order, so the sum is the
    // same as one thread's.
    ctx.check()?;
    let flag = ctx.cancel_flag();
    let mags = jobs
        .par_iter()
        .map(|(n0, sb)| {
            if flag.load(Ordering::Relaxed) {
                return Err(DspError::Cancelled);
            }
            // The plans are taken out while the look is formed: a former with its own rayon loop
            // (back-projection) can have this thread start another look meanwhile, which then
            // finds none and makes its own.
            let mut fft = LOOK_FFT.with(|f| f.take());
            let im = former.form(sb, *n0, &mut fft);
            LOOK_FFT.with(|f| *f.borrow_mut() = fft);
            let im = im?;
            Ok(im.data.iter().map(magnitude).collect::<Vec<f64>>())
        })
        .collect::<Result<Vec<_>, DspError>>()?;
    Ok(Looks {
        image: Image {
            window: cfg.window,
            data: combine(&mags),
        },
        complex,
        count: mags.len(),
    })
}

/// |v| as sqrt(re^2 + im^2): an image is far from overflow, and `norm`'s hypot costs several times
/// more per pixel.
fn magnitude(v: &C64) -> f64 {
    crate::m::sqrt(v.norm_sqr())
}
