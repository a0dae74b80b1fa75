//! Working memory borrowed from a finished stage: the pipeline lends the cleaned samples, whose
//! pages the cancellation has already faulted in (fresh pages are slow: 0.8 ms for the strips'
//! bands on the development VM), to autofocus and then to the RMA.
use crate::C64;
use alloc::vec::Vec;

/// Working memory the steps borrow in turn (the motion tests' range profiles, the strips' bands
/// and tables, the RMA's azimuth spectra): the caller's spare slice when it is long enough, else
/// a buffer of its own, reserved once for the largest `need`.
pub(crate) struct Scratch<'a> {
    spare: &'a mut [C64],
    own: Vec<C64>,
}

impl<'a> Scratch<'a> {
    /// Borrows `spare`; reserves `need` values of its own when `spare` is shorter.
    pub(crate) fn new(spare: &'a mut [C64], need: usize) -> Self {
        let own = if spare.len() >= need {
            Vec::new()
        } else {
            Vec::with_capacity(need)
        };
        Scratch { spare, own }
    }

    /// `len` values whose contents are unspecified (the callers write them before reading).
    pub(crate) fn take(&mut self, len: usize) -> &mut [C64] {
        if self.spare.len() >= len {
            &mut self.spare[..len]
        } else {
            self.own.resize(len, C64::new(0.0, 0.0));
            &mut self.own[..len]
        }
    }
}
