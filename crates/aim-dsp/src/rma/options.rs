//! The RMA's knobs, shared by the monostatic and the bistatic former.

/// Knobs of the RMA; the defaults suit the paper's geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RmaOptions {
    /// Azimuth FFT length as a multiple of the aperture-plus-window extent (zero padding).
    pub azimuth_pad: f64,
    /// Unambiguous range extent of the Stolt grid, m (must exceed the span the low-pass keeps).
    pub range_extent_m: f64,
    /// Offset of the aperture centre along x, m (non-zero for a sub-aperture).
    pub x_offset_m: f64,
    /// With a mic offset: the exact bistatic former (`rma::bistatic`); false gives the
    /// former midpoint approximation (the monostatic RMA at the speaker-mic midpoint), for comparison.
    pub bistatic_exact: bool,
}

impl Default for RmaOptions {
    fn default() -> Self {
        RmaOptions {
            azimuth_pad: 1.5,
            range_extent_m: 1.2,
            x_offset_m: 0.0,
            bistatic_exact: true,
        }
    }
}
