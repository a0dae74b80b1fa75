//! The state runs share, owned by the caller like RustFFT's `FftPlanner`: FFT plans, MPGA's
//! quantisation table, and the flag that cancels a run between its steps.
use super::report::Laps;
use super::{Config, Output, Report, Stage, Train};
use crate::autofocus::QuantisationCache;
use crate::dechirp::IfMatrix;
use crate::fft::Fft;
use crate::DspError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// What repeated runs share. [`super::run`] makes a fresh one per call; a viewer or a batch keeps
/// one and calls [`Context::run`], so plans and tables are built once.
pub struct Context {
    /// FFT plans (by length) shared by every stage of every run.
    pub(crate) fft: Fft,
    /// Plans of the point response's own dechirp (kept apart so the data's plans stay hot).
    pub(crate) point_fft: Fft,
    /// MPGA's quantisation table of the last trajectory.
    pub(crate) quantisation: QuantisationCache,
    cancel: Arc<AtomicBool>,
}

impl Default for Context {
    fn default() -> Self {
        Self::new()
    }
}

impl Context {
    /// An empty context (plans and tables are made on first use), not cancelled.
    pub fn new() -> Self {
        Context {
            fft: Fft::new(),
            point_fft: Fft::new(),
            quantisation: QuantisationCache::default(),
            cancel: Arc::new(AtomicBool::new(false)),
        }
    }

    /// The cancellation flag: storing `true` (from any thread) makes the running [`Context::run`]
    /// return [`DspError::Cancelled`] at its next step; it stays set until [`Context::resume`].
    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.cancel)
    }

    /// Makes `flag` this context's cancellation flag (a caller's own, e.g. a viewer's job flag
    /// that rises when a newer change supersedes the run).
    pub fn set_cancel_flag(&mut self, flag: Arc<AtomicBool>) {
        self.cancel = flag;
    }

    /// Clears the cancellation flag, so the next run goes through.
    pub fn resume(&self) {
        self.cancel.store(false, Ordering::Relaxed);
    }

    /// `Err(Cancelled)` once the flag is set: called between steps.
    pub(super) fn check(&self) -> Result<(), DspError> {
        if self.cancel.load(Ordering::Relaxed) {
            Err(DspError::Cancelled)
        } else {
            Ok(())
        }
    }

    /// Runs the chain on one channel of samples, reusing this context's plans and tables.
    pub fn run(&mut self, rec: &[f64], cfg: &Config) -> Result<Output, DspError> {
        super::chain(self, rec, cfg, None)
    }

    /// [`Context::run`] for a caller that already ran [`crate::sync::find_start`] on the same
    /// samples with `cfg.acq` and the direct-path delay |mic offset| / c (as the pipeline would):
    /// its result stands for the sync step, which would find exactly the same. Without a start
    /// in `cfg.acq` only; with one, `known` is ignored as the start is.
    pub fn run_synced(
        &mut self,
        rec: &[f64],
        cfg: &Config,
        known: &crate::sync::SyncResult,
    ) -> Result<Output, DspError> {
        super::chain(self, rec, cfg, Some(known))
    }

    /// The chain after dechirp (autofocus, former, looks, focus) on an IF matrix the caller formed
    /// itself (the per-period stream processor, `stream`): `train` says where its periods are in a
    /// recording, `report` carries what the caller's stages found and `laps` their times.
    pub fn run_from_if(
        &mut self,
        ifm: IfMatrix,
        train: Train,
        report: Report,
        laps: &[(Stage, f64)],
        cfg: &Config,
    ) -> Result<Output, DspError> {
        let mut l = Laps::start();
        for &(s, ms) in laps {
            l.charge(s, ms);
        }
        super::after_if(self, ifm, &train, report, l, cfg, Vec::new())
    }
}
