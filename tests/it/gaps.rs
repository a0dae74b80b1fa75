//! A capture's gaps (issue 31): frames lost while recording are silence in the WAV and listed in
//! the sidecar's `extra.gaps`; `aim process` (and `--stream`) drops the chirps whose rows read
//! them. Against the same recording with those chirps dropped and nothing lost, and against the
//! gapped recording imaged as if nothing were lost.
use crate::util::{aim, assert_clean_failure, corr, npy, scratch, simulate};
use aim_audio::{read_wav, write_wav, SampleFormat, Sidecar, Wav};
use serde_json::json;
use std::path::{Path, PathBuf};

/// `trace`'s samples as `name` (float32, so copies differ only where they are made to), with
/// `lost` zeroed (as a capture fills lost frames) and `listed` as the sidecar's gaps.
fn copy(
    d: &Path,
    trace: &Path,
    name: &str,
    lost: &[(usize, usize)],
    listed: &[(usize, usize)],
) -> PathBuf {
    let wav = read_wav(trace).unwrap();
    let mut x = wav.channel(0).unwrap().to_vec();
    for &(a, k) in lost {
        x[a..a + k].iter_mut().for_each(|v| *v = 0.0);
    }
    let p = d.join(format!("{name}.wav"));
    let w = Wav {
        sample_rate: wav.sample_rate,
        channels: vec![x],
    };
    write_wav(&p, &w, SampleFormat::Float32).unwrap();
    let mut side = Sidecar::load_for(trace).unwrap().unwrap();
    side.truth = None;
    if !listed.is_empty() {
        side.extra.insert(
            "gaps".into(),
            json!(listed
                .iter()
                .map(|(a, k)| json!({"at_frame": a, "frames": k}))
                .collect::<Vec<_>>()),
        );
    }
    side.save_for(&p).unwrap();
    p
}

fn image(trace: &Path, extra: &[&str]) -> (Vec<f32>, serde_json::Value, String) {
    let n = trace.with_extension(format!("{}.npy", extra.len()));
    let r = n.with_extension("report.json");
    let mut args = vec![
        "process",
        trace.to_str().unwrap(),
        "--npy",
        n.to_str().unwrap(),
        "--report",
        r.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = aim(&args);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    let rep = serde_json::from_str(&std::fs::read_to_string(&r).unwrap()).unwrap();
    (npy(&n), rep, err)
}

/// Two gaps of 4 ms in the middle of chirps 20 and 33's direct path (a scene with the paper's
/// interference: the direct path 63 dB over the object): the chirps they touch are dropped with
/// one warning, and the image is the one of the intact recording with those chirps dropped (the
/// lost frames change nothing), closer to the whole recording's image than the gapped recording
/// imaged as if nothing were lost; the same through `--stream`. A gap over most of the swipe
/// is refused in one line.
#[test]
fn the_chirps_a_gap_touches_are_dropped_from_imaging() {
    let d = scratch("gaps");
    let trace = simulate(&d, "rectangle_interference");
    let side = Sidecar::load_for(&trace).unwrap().unwrap();
    let acq = &side.acquisition;
    let fs = read_wav(&trace).unwrap().sample_rate as f64;
    let emit = |n: usize| ((acq.start_s.unwrap() + n as f64 * acq.period_s) * fs).round() as usize;
    let gaps = [(emit(20) + 100, 192), (emit(33) + 100, 192)];
    let whole = copy(&d, &trace, "whole", &[], &[]);
    let dropped = copy(&d, &trace, "dropped", &[], &gaps);
    let honoured = copy(&d, &trace, "honoured", &gaps, &gaps);
    let ignored = copy(&d, &trace, "ignored", &gaps, &[]);
    let (im_whole, _, _) = image(&whole, &[]);
    let (im_dropped, _, _) = image(&dropped, &[]);
    let (im_honoured, rep, err) = image(&honoured, &[]);
    let (im_ignored, rep_ignored, _) = image(&ignored, &[]);
    assert_eq!(rep["dropped_chirps"], json!([20, 33]), "{err}");
    assert_eq!(rep_ignored["dropped_chirps"], json!([]));
    let warn = one_drop_warning(&err);
    assert!(
        warn.contains("2 of 50 chirps") && warn.contains("chirps 20, 33"),
        "{err}"
    );
    let same = corr(&im_honoured, &im_dropped);
    let c_honoured = corr(&im_honoured, &im_whole);
    let c_ignored = corr(&im_ignored, &im_whole);
    eprintln!(
        "gaps: honoured vs intact-with-chirps-dropped {same:.6}; vs whole: honoured {c_honoured:.4}, ignored {c_ignored:.4}"
    );
    assert!(same > 0.999_999, "{same}");
    assert!(c_honoured > c_ignored, "{c_honoured} vs {c_ignored}");
    // The streamed chain drops the same chirps.
    let (im_stream, rep_s, err_s) = image(&honoured, &["--stream"]);
    assert_eq!(rep_s["dropped_chirps"], json!([20, 33]), "{err_s}");
    let cs = corr(&im_stream, &im_honoured);
    assert!(cs > 0.999, "stream vs offline {cs}");
    // Most of the swipe lost: refused in one line, nothing written.
    let most = [(emit(5), emit(35) - emit(5))];
    let refused = copy(&d, &trace, "refused", &most, &most);
    let png = d.join("refused.png");
    let o = aim(&[
        "process",
        refused.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert_clean_failure(&o, "too few to image");
    assert!(!png.exists());
    // A malformed list is one line too.
    let mut s = Sidecar::load_for(&refused).unwrap().unwrap();
    s.extra
        .insert("gaps".into(), json!([{"at_frame": -3, "frames": 2}]));
    s.save_for(&refused).unwrap();
    let o = aim(&[
        "process",
        refused.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert_clean_failure(&o, "extra.gaps");
}

/// `trace` as a capture whose output ran `late` samples late from chirp `from` on (the microphone
/// records on, the speaker pauses: every later sample comes `late` later, the length kept), with
/// the capture's direct-path figure and, when `listed`, its off-slot chirps.
fn played_late(
    d: &Path,
    trace: &Path,
    name: &str,
    from: usize,
    late: usize,
    listed: bool,
) -> PathBuf {
    let wav = read_wav(trace).unwrap();
    let mut side = Sidecar::load_for(trace).unwrap().unwrap();
    let acq = side.acquisition.clone();
    let fs = wav.sample_rate as f64;
    let mut x = wav.channel(0).unwrap().to_vec();
    let n = x.len();
    // Just before chirp `from`'s emission, where the previous chirp's echoes have died away.
    let at = ((acq.start_s.unwrap() + from as f64 * acq.period_s) * fs).round() as usize - 48;
    x.splice(at..at, std::iter::repeat_n(0.0, late));
    x.truncate(n);
    let p = d.join(format!("{name}.wav"));
    let w = Wav {
        sample_rate: wav.sample_rate,
        channels: vec![x],
    };
    write_wav(&p, &w, SampleFormat::Float32).unwrap();
    side.truth = None;
    side.extra.insert(
        "direct_path".into(),
        json!({"chirps_found": acq.n_chirps, "spacing_error_max_samples": late as f64}),
    );
    if listed {
        side.extra.insert(
            "off_slot".into(),
            json!((from..acq.n_chirps)
                .map(|c| json!({"chirp": c, "samples": late as f64}))
                .collect::<Vec<_>>()),
        );
    }
    side.save_for(&p).unwrap();
    p
}

/// A capture whose output ran 210 samples (4.4 ms, measured on a starved capture) late from
/// chirp 30 on: imaged at the nominal times the late chirps give a wrong image; listed in the
/// sidecar (`extra.off_slot`, as a capture now writes them) they are dropped with one warning,
/// and the image is the intact recording's with those chirps dropped; the same through
/// `--stream`. An older sidecar that shows the error but lists nothing is warned about, and so
/// does sync where it runs; late from chirp 20 (30 of 50 late) is refused in one line.
#[test]
fn chirps_played_off_their_slots_are_dropped_from_imaging() {
    let d = scratch("offslot");
    let trace = simulate(&d, "rectangle_interference");
    let whole = copy(&d, &trace, "whole", &[], &[]);
    let intact = played_late(&d, &trace, "intact", 30, 0, true);
    let marked = played_late(&d, &trace, "marked", 30, 210, true);
    let unmarked = played_late(&d, &trace, "unmarked", 30, 210, false);
    let (im_whole, _, _) = image(&whole, &[]);
    let (im_intact, rep_i, _) = image(&intact, &[]);
    let (im_marked, rep, err) = image(&marked, &[]);
    let (im_unmarked, rep_u, err_u) = image(&unmarked, &[]);
    let late: Vec<usize> = (30..50).collect();
    assert_eq!(rep["dropped_chirps"], json!(late), "{err}");
    assert_eq!(rep_i["dropped_chirps"], json!(late));
    assert_eq!(rep_u["dropped_chirps"], json!([]));
    let warn = one_drop_warning(&err);
    assert!(
        warn.contains("20 of 50 chirps") && warn.contains("chirps 30-49 were played off"),
        "{err}"
    );
    assert!(err_u.contains("does not list which"), "{err_u}");
    let same = corr(&im_marked, &im_intact);
    let c_marked = corr(&im_marked, &im_whole);
    let c_unmarked = corr(&im_unmarked, &im_whole);
    eprintln!(
        "off slot (chirps 30-49, 210 samples late): dropped vs intact-with-them-dropped {same:.6}; \
         vs whole: dropped {c_marked:.4}, imaged at nominal times {c_unmarked:.4}"
    );
    assert!(same > 0.999, "{same}");
    assert!(c_marked > c_unmarked, "{c_marked} vs {c_unmarked}");
    let (im_stream, rep_s, err_s) = image(&marked, &["--stream"]);
    assert_eq!(rep_s["dropped_chirps"], json!(late), "{err_s}");
    let cs = corr(&im_stream, &im_marked);
    assert!(cs > 0.999, "stream vs offline {cs}");
    // Without the capture's start, sync runs and names the late chirps itself.
    let mut s = Sidecar::load_for(&unmarked).unwrap().unwrap();
    s.acquisition.start_s = None;
    s.extra.remove("direct_path");
    let synced = d.join("synced.wav");
    std::fs::copy(&unmarked, &synced).unwrap();
    s.save_for(&synced).unwrap();
    let (_, rep_y, err_y) = image(&synced, &[]);
    eprintln!(
        "sync on the late recording: missing {}",
        rep_y["sync"]["missing"]
    );
    assert!(err_y.contains("off their slot"), "{err_y}");
    // 30 of 50 late: refused in one line, nothing written.
    let most = played_late(&d, &trace, "most", 20, 210, true);
    let png = d.join("most.png");
    let o = aim(&[
        "process",
        most.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert_clean_failure(&o, "too few to image");
    assert!(!png.exists());
}

/// The one "dropped from imaging" warning on stderr (gaps and late chirps share it).
fn one_drop_warning(err: &str) -> &str {
    let warn: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("dropped from imaging"))
        .collect();
    assert_eq!(warn.len(), 1, "{err}");
    warn[0]
}
