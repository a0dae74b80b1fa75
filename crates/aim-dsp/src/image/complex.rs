//! The complex image a former makes, before magnitudes are taken.
use super::Image;
use crate::geometry::Window;
use crate::C64;
use alloc::vec::Vec;

/// A complex image on a window, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct ComplexImage {
    /// Where the pixel centres lie.
    pub window: Window,
    /// rows * cols values.
    pub data: Vec<C64>,
}

impl ComplexImage {
    /// The magnitude image, normalised to max 1.
    pub fn magnitude(&self) -> Image {
        let mut im = Image {
            window: self.window,
            data: self.data.iter().map(|v| v.norm()).collect(),
        };
        im.normalise();
        im
    }
}
