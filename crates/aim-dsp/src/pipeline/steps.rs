//! The steps before image formation, each from one typed value to the next: a checked
//! [`Recording`], its [`Periods`] (where every chirp's period starts, found once by sync or given),
//! the [`Cleaned`] samples, and the IF matrix (dechirped, then autofocused).
use super::report::{Laps, Stage};
use super::{Config, Context, Report};
use crate::autofocus::autofocus_in;
use crate::cancel::cancel;
use crate::dechirp::{dechirp_with, IfMatrix};
use crate::sync::find_start;
use crate::{DspError, C64};
use std::borrow::Cow;
use std::vec::Vec;

/// Samples checked: finite, not silent, with a valid acquisition and window.
pub(super) struct Recording<'a> {
    pub(super) samples: &'a [f64],
}

/// The chirp train located: the emission of chirp n is `start_s + n period`, at `positions[n]`.
/// Every later step (cancel, dechirp, the point response) cuts its periods from these.
pub(super) struct Periods<'a> {
    pub(super) samples: &'a [f64],
    pub(super) start_s: f64,
    pub(super) positions: Vec<[f64; 2]>,
}

/// The periods with the interference removed (the recording itself when cancellation is off).
pub(super) struct Cleaned<'a> {
    pub(super) samples: Cow<'a, [f64]>,
    pub(super) start_s: f64,
    pub(super) positions: Vec<[f64; 2]>,
}

/// Checks the inputs; one clear error for each bad one.
pub(super) fn check<'a>(rec: &'a [f64], cfg: &Config) -> Result<Recording<'a>, DspError> {
    cfg.acq.validate()?;
    cfg.window.validate()?;
    crate::error::check_finite(rec)?;
    if rec.iter().all(|&v| v == 0.0) {
        return Err(DspError::NoSignal("the recording is silent".into()));
    }
    Ok(Recording { samples: rec })
}

/// The start of the chirp train: given by the acquisition, found by sync from the strongest
/// arrival (taken as the direct path), or `known` from the caller's own sync.
pub(super) fn sync<'a>(
    rec: Recording<'a>,
    cfg: &Config,
    known: Option<&crate::sync::SyncResult>,
    ctx: &mut Context,
    report: &mut Report,
    laps: &mut Laps,
) -> Result<Periods<'a>, DspError> {
    let acq = &cfg.acq;
    let start_s = match acq.start_s {
        Some(s) => {
            report.sync.source = "given".into();
            s
        }
        None => {
            let direct = crate::sync::direct_delay_s(acq);
            let found;
            let r = match known {
                Some(r) => r,
                None => {
                    found = find_start(rec.samples, acq, direct, &mut ctx.fft)?;
                    &found
                }
            };
            report.sync.found(r);
            report.warnings.push(
                "start of the chirp train found from the strongest arrival, taken as the direct path".into(),
            );
            report.warnings.extend(r.warnings.iter().cloned());
            laps.lap(Stage::Sync);
            r.start_s
        }
    };
    report.sync.start_s = start_s;
    Ok(Periods {
        samples: rec.samples,
        start_s,
        positions: acq.nominal_positions(),
    })
}

/// Interference cancellation (`cfg.cancel`), or the periods as they are when it is off.
pub(super) fn clean<'a>(
    p: Periods<'a>,
    cfg: &Config,
    ctx: &mut Context,
    report: &mut Report,
    laps: &mut Laps,
) -> Result<Cleaned<'a>, DspError> {
    let samples = match cfg.cancel.method {
        Some(method) => {
            let (clean, cr) = cancel(
                p.samples,
                cfg.cancel.direct.as_deref(),
                &cfg.acq,
                p.start_s,
                &cfg.window,
                method,
                &mut ctx.fft,
            )?;
            report.warnings.extend(cr.warnings.iter().cloned());
            report.cancel = Some(cr);
            laps.lap(Stage::Cancel);
            Cow::Owned(clean)
        }
        None => Cow::Borrowed(p.samples),
    };
    Ok(Cleaned {
        samples,
        start_s: p.start_s,
        positions: p.positions,
    })
}

/// The ambient stage (`cfg.ambient`), when any of its levers is on.
pub(super) fn ambient<'a>(
    mut c: Cleaned<'a>,
    cfg: &Config,
    ctx: &mut Context,
    report: &mut Report,
    laps: &mut Laps,
) -> Result<Cleaned<'a>, DspError> {
    if !cfg.ambient.any() {
        return Ok(c);
    }
    // In place: the cancelled samples are already owned, so no copy of the recording.
    let ar = crate::ambient::ambient_in_place(
        &mut c.samples,
        &cfg.acq,
        c.start_s,
        &cfg.window,
        &cfg.ambient,
        &mut ctx.fft,
    )?;
    report.ambient = Some(ar);
    laps.lap(Stage::Ambient);
    Ok(c)
}

/// Dechirp of every period into the IF matrix (`cfg.dechirp` sets how the reference delay goes).
pub(super) fn dechirp(
    c: &Cleaned<'_>,
    cfg: &Config,
    ctx: &mut Context,
    report: &mut Report,
    laps: &mut Laps,
) -> Result<IfMatrix, DspError> {
    let ifm = dechirp_with(
        &c.samples,
        &cfg.acq,
        c.start_s,
        &c.positions,
        &cfg.window,
        cfg.dechirp,
        &mut ctx.fft,
    )?;
    report.dechirp.lpf_hz = ifm.lpf_hz;
    report.chirps = cfg.acq.n_chirps;
    laps.lap(Stage::Dechirp);
    Ok(ifm)
}

/// Autofocus of the IF matrix in place (`cfg.autofocus`; nothing when it is off), working in
/// `spare` (samples no longer needed, whose pages are already faulted in) where it suffices.
pub(super) fn autofocus(
    mut ifm: IfMatrix,
    cfg: &Config,
    ctx: &mut Context,
    report: &mut Report,
    laps: &mut Laps,
    spare: &mut [C64],
) -> Result<IfMatrix, DspError> {
    if let Some(opts) = &cfg.autofocus {
        let ar = autofocus_in(
            &mut ifm,
            &cfg.acq,
            &cfg.window,
            opts,
            &mut ctx.fft,
            &mut ctx.quantisation,
            spare,
        )?;
        report.warnings.extend(ar.warnings.iter().cloned());
        report.autofocus = Some(ar);
        laps.lap(Stage::Autofocus);
    }
    Ok(ifm)
}
