//! Point clouds as PLY (ASCII, `x y z` in metres plus an 8-bit colour and the confidence), the
//! format MeshLab, CloudCompare and Open3D read; written to a temporary name, then renamed.
use crate::temp::temp_for;
use std::io::{self, Write};
use std::path::Path;

/// One point: position (m), colour, confidence (0 to 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudPoint {
    /// x (along the swipe), y (range), z (up), m.
    pub xyz: [f32; 3],
    /// RGB colour.
    pub rgb: [u8; 3],
    /// The two-mic coherence of the pixel it came from.
    pub confidence: f32,
}

/// The PLY text of `points` (header and one line a point).
pub fn ply_text(points: &[CloudPoint]) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\ncomment aim height map: metres, x along the swipe, y range, z up\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nproperty float confidence\nend_header\n",
        points.len()
    );
    for p in points {
        s.push_str(&format!(
            "{} {} {} {} {} {} {}\n",
            p.xyz[0], p.xyz[1], p.xyz[2], p.rgb[0], p.rgb[1], p.rgb[2], p.confidence
        ));
    }
    s
}

/// Writes `points` as an ASCII PLY at `path` (temporary name, then rename).
pub fn write_ply(path: &Path, points: &[CloudPoint]) -> io::Result<()> {
    let tmp = temp_for(path);
    let res = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(ply_text(points).as_bytes())?;
        f.sync_all()
    });
    match res.and_then(|_| std::fs::rename(&tmp, path)) {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The header counts the points and every point is one line of seven fields that parse back.
    #[test]
    fn ply_round_trips_its_points() {
        let pts = [
            CloudPoint {
                xyz: [0.01, 0.4, -0.02],
                rgb: [1, 2, 3],
                confidence: 0.9,
            },
            CloudPoint {
                xyz: [-0.1, 0.35, 0.05],
                rgb: [255, 0, 7],
                confidence: 0.5,
            },
        ];
        let t = ply_text(&pts);
        let body: Vec<&str> = t.split("end_header\n").nth(1).unwrap().lines().collect();
        assert!(t.contains("element vertex 2\n"));
        assert_eq!(body.len(), 2);
        for (line, p) in body.iter().zip(&pts) {
            let v: Vec<f32> = line.split(' ').map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), 7);
            assert_eq!([v[0], v[1], v[2]], p.xyz);
            assert_eq!(v[3] as u8, p.rgb[0]);
        }
        let dir = std::env::temp_dir().join(format!("aim-ply-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("c.ply");
        write_ply(&f, &pts).unwrap();
        assert_eq!(std::fs::read_to_string(&f).unwrap(), t);
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "no temporary left"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
