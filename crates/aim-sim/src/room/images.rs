//! Image sources of a shoebox room (Allen and Berkley, JASA 65(4), 1979): every speaker image, its
//! number of wall reflections and its exact path to the microphone.
//!
//! Along one axis with walls at 0 and L, a source at s has the images (1 - 2p) s + 2 m L for
//! p in {0, 1}, m in Z, reached after |m - p| + |m| reflections.

/// One image: its lattice index per axis, its reflection count and its weight (1 for an image
/// rendered as it is; 1 / sqrt(q) for one kept from the tail with probability q).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Image {
    /// Lattice index m per axis.
    pub m: [i32; 3],
    /// Mirror flag p per axis (1: the source is mirrored along that axis).
    pub p: [u8; 3],
    /// Number of wall reflections.
    pub order: u32,
    /// Amplitude over 1 / path (set by the room: beta^k, or the diffuse tail's weight).
    pub weight: f64,
    /// Displacement of the image from its mirror position, m (0 for a specular image; the diffuse
    /// tail's scattering, which breaks a shoebox's exactly coincident arrivals).
    pub offset: [f64; 3],
}

impl Image {
    /// The image's position for a speaker at `src` in a room of size `size`.
    pub fn position(&self, src: [f64; 3], size: [f64; 3]) -> [f64; 3] {
        let mut q = [0.0; 3];
        for i in 0..3 {
            let sign = 1.0 - 2.0 * self.p[i] as f64;
            q[i] = sign * src[i] + 2.0 * self.m[i] as f64 * size[i] + self.offset[i];
        }
        q
    }

    /// Path length from the image of the speaker at `src` to the mic at `mic`, m.
    pub fn path(&self, src: [f64; 3], mic: [f64; 3], size: [f64; 3]) -> f64 {
        let q = self.position(src, size);
        ((q[0] - mic[0]).powi(2) + (q[1] - mic[1]).powi(2) + (q[2] - mic[2]).powi(2)).sqrt()
    }
}

/// Every image other than the speaker itself whose path to the mic is under `max_path`, for the
/// speaker at `src` and the mic at `mic` (both inside the room), in no particular order.
pub fn enumerate(src: [f64; 3], mic: [f64; 3], size: [f64; 3], max_path: f64) -> Vec<Image> {
    let mut out = Vec::new();
    let lim: [i32; 3] = core::array::from_fn(|i| (max_path / (2.0 * size[i])).ceil() as i32 + 1);
    for mx in -lim[0]..=lim[0] {
        for my in -lim[1]..=lim[1] {
            for mz in -lim[2]..=lim[2] {
                for pbits in 0u8..8 {
                    let p = [pbits & 1, (pbits >> 1) & 1, (pbits >> 2) & 1];
                    let m = [mx, my, mz];
                    let order: u32 = (0..3)
                        .map(|i| (m[i] - p[i] as i32).unsigned_abs() + m[i].unsigned_abs())
                        .sum();
                    if order == 0 {
                        continue;
                    }
                    let im = Image {
                        m,
                        p,
                        order,
                        weight: 1.0,
                        offset: [0.0; 3],
                    };
                    if im.path(src, mic, size) < max_path {
                        out.push(im);
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_images_are_the_six_wall_mirrors() {
        let size = [4.0, 5.0, 2.7];
        let s = [1.0, 1.5, 1.2];
        let mic = [1.05, 1.5, 1.2];
        let mut first: Vec<f64> = enumerate(s, mic, size, 20.0)
            .into_iter()
            .filter(|i| i.order == 1)
            .map(|i| i.path(s, mic, size))
            .collect();
        first.sort_by(f64::total_cmp);
        // Independent: mirror the speaker in each wall by hand.
        let mirrors = [
            [-s[0], s[1], s[2]],
            [2.0 * size[0] - s[0], s[1], s[2]],
            [s[0], -s[1], s[2]],
            [s[0], 2.0 * size[1] - s[1], s[2]],
            [s[0], s[1], -s[2]],
            [s[0], s[1], 2.0 * size[2] - s[2]],
        ];
        let mut want: Vec<f64> = mirrors
            .iter()
            .map(|q| {
                ((q[0] - mic[0]).powi(2) + (q[1] - mic[1]).powi(2) + (q[2] - mic[2]).powi(2)).sqrt()
            })
            .collect();
        want.sort_by(f64::total_cmp);
        assert_eq!(first.len(), 6);
        for (a, b) in first.iter().zip(&want) {
            assert!((a - b).abs() < 1e-12, "{a} {b}");
        }
    }

    #[test]
    fn image_count_grows_as_the_sphere_over_the_room_volume() {
        // Images within R fill the sphere at one per room volume (8 per 2L x 2W x 2H cell).
        let size = [4.0, 5.0, 2.7];
        let r = 60.0;
        let n = enumerate([2.0, 1.0, 1.0], [2.0, 1.0, 1.0], size, r).len() as f64;
        let want = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / (size[0] * size[1] * size[2]);
        assert!((n / want - 1.0).abs() < 0.03, "{n} vs {want}");
    }
}
