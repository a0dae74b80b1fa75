//! The combined speaker + microphone frequency response (the paper's section 5 and Figure 12).
//!
//! A [`Response`] is a gain in dB (and optionally a phase) sampled at increasing frequencies,
//! interpolated linearly in dB and phase in between and held constant beyond the ends. It comes
//! from a CSV file (`freq_hz,gain_db[,phase_rad]`, `#` comments), from a [`Parametric`] design
//! (a dip plus a tilt), or from a measurement: [`estimate_played_recorded`] (a device recording its
//! own periodic sweep) or [`estimate_with_without`] (the paper's plate procedure). The point response
//! that the Lasso focus needs follows from it by [`range_kernel`] or from a simulated point's image
//! by [`kernel_from_point_image`].
mod csv;
mod kernel;
mod measure;
mod model;
#[cfg(test)]
mod tests;

pub use kernel::{kernel_from_point_image, range_kernel};
pub use measure::{estimate_played_recorded, estimate_with_without, EstimateOptions, WithWithout};
pub use model::{apply_response, Parametric, Response};
