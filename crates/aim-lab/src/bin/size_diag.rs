//! Issue 25, bar 3 (true size): where the measured extent of a shape goes wrong, in signed
//! centimetres, on the images `aim eval --keep-traces` leaves behind.
//!
//! The extent is measured exactly as the report's `truth` does it (`metrics::shape_score`: the
//! image resampled onto the mask's 160 x 120 grid, normalised, every pixel at 0.3 of the peak;
//! the bounding box of those pixels). This splits the error into its four edges (near = low y,
//! far = high y, left, right; positive = the outline reaches beyond the truth's bounding box,
//! negative = it falls short) and says which pixels set each edge: a component of the 0.3 set
//! that touches the object (the object's own blur / dim edges) or one that does not (a stray
//! speckle or side lobe).
//!
//! Usage: `cargo run --release -p aim-lab --bin size_diag -- DIR [TAG...]`, with DIR an
//! `aim eval --keep-traces --out DIR` directory; TAG filters the configurations (`default`,
//! `denoise_sva`, ...; the file names' tags). One line per image, then a mean per
//! (condition, tag).
use aim_audio::npy::read_npy_f32;
use aim_audio::Sidecar;
use aim_dsp::geometry::Window;
use aim_dsp::image::Image;
use std::collections::BTreeMap;
use std::path::Path;

/// The 0.3 outline (the report's threshold).
const LEVEL: f64 = 0.3;

/// Bounding box (r0, r1, c0, c1), inclusive, of the set pixels; None if none.
fn bbox(set: &[bool], rows: usize, cols: usize) -> Option<(usize, usize, usize, usize)> {
    let mut b: Option<(usize, usize, usize, usize)> = None;
    for r in 0..rows {
        for c in 0..cols {
            if set[r * cols + c] {
                b = Some(match b {
                    None => (r, r, c, c),
                    Some((r0, r1, c0, c1)) => (r0.min(r), r1.max(r), c0.min(c), c1.max(c)),
                });
            }
        }
    }
    b
}

/// 8-connected component labels of `set` (0 = not set), and their count.
fn components(set: &[bool], rows: usize, cols: usize) -> (Vec<usize>, usize) {
    let mut lab = vec![0usize; set.len()];
    let mut n = 0;
    let mut stack = Vec::new();
    for s in 0..set.len() {
        if !set[s] || lab[s] != 0 {
            continue;
        }
        n += 1;
        lab[s] = n;
        stack.push(s);
        while let Some(i) = stack.pop() {
            let (r, c) = ((i / cols) as isize, (i % cols) as isize);
            for dr in -1..=1 {
                for dc in -1..=1 {
                    let (rr, cc) = (r + dr, c + dc);
                    if rr < 0 || cc < 0 || rr >= rows as isize || cc >= cols as isize {
                        continue;
                    }
                    let j = rr as usize * cols + cc as usize;
                    if set[j] && lab[j] == 0 {
                        lab[j] = n;
                        stack.push(j);
                    }
                }
            }
        }
    }
    (lab, n)
}

/// One image's diagnosis.
#[derive(Default, Clone)]
struct Diag {
    h_e: f64,
    w_e: f64,
    /// Signed extent errors, cm (image - truth).
    dh_cm: f64,
    dw_cm: f64,
    /// Signed edge offsets, cm: positive = beyond the truth's box.
    near: f64,
    far: f64,
    left: f64,
    right: f64,
    /// h_e, w_e with the components that do not touch the object removed.
    h_e_obj: f64,
    w_e_obj: f64,
    /// Share of the 0.3 set in components that do not touch the object.
    stray_share: f64,
}

fn diagnose(img: &Image, mask: &[f32], mw: &Window) -> Option<Diag> {
    let mut im = img.resample(mw);
    im.normalise();
    let (rows, cols) = (mw.rows, mw.cols);
    let obj: Vec<bool> = im.data.iter().map(|&v| v >= LEVEL).collect();
    let gt: Vec<bool> = mask.iter().map(|&v| v > 0.5).collect();
    let (g0, g1, gc0, gc1) = bbox(&gt, rows, cols)?;
    let (o0, o1, oc0, oc1) = bbox(&obj, rows, cols)?;
    let (dy, dx) = (mw.dy() * 100.0, mw.dx() * 100.0);
    let (hg, wg) = ((g1 - g0 + 1) as f64, (gc1 - gc0 + 1) as f64);
    let (hi, wi) = ((o1 - o0 + 1) as f64, (oc1 - oc0 + 1) as f64);
    let (lab, n) = components(&obj, rows, cols);
    let mut touches = vec![false; n + 1];
    for i in 0..obj.len() {
        if lab[i] != 0 && gt[i] {
            touches[lab[i]] = true;
        }
    }
    let kept: Vec<bool> = lab.iter().map(|&l| l != 0 && touches[l]).collect();
    let stray = lab.iter().filter(|&&l| l != 0 && !touches[l]).count() as f64;
    let total = obj.iter().filter(|&&b| b).count() as f64;
    let (h_e_obj, w_e_obj) = match bbox(&kept, rows, cols) {
        Some((k0, k1, kc0, kc1)) => (
            ((k1 - k0 + 1) as f64 - hg).abs() / hg,
            ((kc1 - kc0 + 1) as f64 - wg).abs() / wg,
        ),
        None => (1.0, 1.0),
    };
    Some(Diag {
        h_e: (hi - hg).abs() / hg,
        w_e: (wi - wg).abs() / wg,
        dh_cm: (hi - hg) * dy,
        dw_cm: (wi - wg) * dx,
        near: (g0 as f64 - o0 as f64) * dy,
        far: (o1 as f64 - g1 as f64) * dy,
        left: (gc0 as f64 - oc0 as f64) * dx,
        right: (oc1 as f64 - gc1 as f64) * dx,
        h_e_obj,
        w_e_obj,
        stray_share: if total > 0.0 { stray / total } else { 0.0 },
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = Path::new(args.first().expect("usage: size_diag DIR [TAG...]"));
    let tags: Vec<String> = args[1..].to_vec();
    let traces = dir.join("traces");
    let traces = if traces.is_dir() {
        traces
    } else {
        dir.to_path_buf()
    };
    let mut files: Vec<_> = std::fs::read_dir(dir.join("images"))
        .expect("DIR/images (run aim eval --keep-traces --out DIR)")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "npy"))
        .collect();
    files.sort();
    let mut groups: BTreeMap<(String, String), Vec<Diag>> = BTreeMap::new();
    println!("| image | h_e | w_e | dh cm | dw cm | near | far | left | right | h_e obj | w_e obj | stray |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for f in &files {
        let name = f.file_stem().unwrap().to_string_lossy().to_string();
        // {stem}_s{seed}_{tag}: the stem ends at the last "_s<digits>_".
        let Some(pos) = name
            .match_indices("_s")
            .map(|(i, _)| i)
            .filter(|&i| {
                let rest = &name[i + 2..];
                let d = rest.chars().take_while(|c| c.is_ascii_digit()).count();
                d > 0 && rest[d..].starts_with('_')
            })
            .last()
        else {
            continue;
        };
        let rest = &name[pos + 2..];
        let d = rest.chars().take_while(|c| c.is_ascii_digit()).count();
        let stem = &name[..pos + 2 + d];
        let tag = &rest[d + 1..];
        if !tags.is_empty() && !tags.iter().any(|t| t == tag) {
            continue;
        }
        let trace = traces.join(format!("{stem}.wav"));
        let Ok(Some(side)) = Sidecar::load_for(&trace) else {
            continue;
        };
        let Some(truth) = side.truth else { continue };
        let (Some(m), Some(mw)) = (truth.mask_npy, truth.window) else {
            continue;
        };
        let Ok((mr, mc, mask)) = read_npy_f32(&traces.join(m)) else {
            continue;
        };
        if mr != mw.rows || mc != mw.cols {
            continue;
        }
        let Ok((r, c, data)) = read_npy_f32(f) else {
            continue;
        };
        let mut win = Window::default_for(side.acquisition.range_m);
        if r != win.rows || c != win.cols {
            continue;
        }
        win.rows = r;
        win.cols = c;
        let img = Image {
            window: win,
            data: data.iter().map(|&v| v as f64).collect(),
        };
        let Some(dg) = diagnose(&img, &mask, &mw) else {
            continue;
        };
        println!(
            "| {stem} {tag} | {:.3} | {:.3} | {:+.2} | {:+.2} | {:+.2} | {:+.2} | {:+.2} | {:+.2} | {:.3} | {:.3} | {:.3} |",
            dg.h_e, dg.w_e, dg.dh_cm, dg.dw_cm, dg.near, dg.far, dg.left, dg.right, dg.h_e_obj,
            dg.w_e_obj, dg.stray_share
        );
        let cond = stem[..pos].to_string();
        groups.entry((cond, tag.to_string())).or_default().push(dg);
    }
    println!("\nMeans per condition and configuration (cm; edges positive = beyond the truth):\n");
    println!("| condition | config | n | h_e | w_e | dh cm | dw cm | near | far | left | right | h_e obj | w_e obj | stray |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for ((cond, tag), v) in &groups {
        let n = v.len() as f64;
        let m = |f: &dyn Fn(&Diag) -> f64| v.iter().map(f).sum::<f64>() / n;
        println!(
            "| {cond} | {tag} | {} | {:.3} | {:.3} | {:+.2} | {:+.2} | {:+.2} | {:+.2} | {:+.2} | {:+.2} | {:.3} | {:.3} | {:.3} |",
            v.len(),
            m(&|d| d.h_e),
            m(&|d| d.w_e),
            m(&|d| d.dh_cm),
            m(&|d| d.dw_cm),
            m(&|d| d.near),
            m(&|d| d.far),
            m(&|d| d.left),
            m(&|d| d.right),
            m(&|d| d.h_e_obj),
            m(&|d| d.w_e_obj),
            m(&|d| d.stray_share),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stray_blob_is_split_from_the_object() {
        let (rows, cols) = (10, 12);
        let mut set = vec![false; rows * cols];
        for r in 2..5 {
            for c in 2..6 {
                set[r * cols + c] = true;
            }
        }
        set[8 * cols + 10] = true;
        let (lab, n) = components(&set, rows, cols);
        assert_eq!(n, 2);
        assert_ne!(lab[2 * cols + 2], lab[8 * cols + 10]);
        assert_eq!(bbox(&set, rows, cols), Some((2, 8, 2, 10)));
    }
}
