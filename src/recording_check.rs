//! What the recorder did to a recording before `aim process` images it: the chirp band actually
//! present (a codec low-pass), and for any input the noise on the direct path (a lossy codec's
//! damage), with one warning line each and an error when too little of the band is left.
use aim_audio::AudioInfo;
use aim_dsp::fft::Fft;
use aim_dsp::geometry::Acquisition;
use aim_dsp::quality::{band_edge, direct_path_noise};
use serde_json::{json, Value};

/// Share of the chirp band under which a warning is given (a codec low-pass, or a dead tweeter).
const WARN_BELOW_KEPT: f64 = 0.97;
/// Share of the chirp band under which the recording is refused.
const REFUSE_BELOW_KEPT: f64 = 0.5;

fn db(x: f64) -> f64 {
    10.0 * x.max(1e-30).log10()
}

/// What [`check`] measured: the report's `recording` object, and the recorder's clock offset
/// against the player from the chirp period sync fitted (ppm), when sync found the train.
pub struct Checked {
    pub report: Value,
    pub clock_ppm: Option<f64>,
}

/// Measures the recording; pushes warnings; errors when less than half the band is left.
pub fn check(
    rec: &[f64],
    acq: &Acquisition,
    info: &AudioInfo,
    warnings: &mut Vec<String>,
) -> Result<Checked, String> {
    let mut fft = Fft::new();
    let (f0, f1) = (
        acq.chirp.f0.min(acq.chirp.f1),
        acq.chirp.f0.max(acq.chirp.f1),
    );
    let edge = band_edge(rec, acq.sample_rate, f0, f1, &mut fft);
    let kbps = info.bit_rate / 1e3;
    let how = "record losslessly (WAV or FLAC; docs/phone.md)";
    if let Some(e) = edge {
        if e.kept < REFUSE_BELOW_KEPT {
            return Err(format!(
                "the recording's band stops at {:.1} kHz: only {:.0} % of the chirp's {:.0}-{:.0} kHz is left ({} at {kbps:.0} kbit/s low-passes it); {how}",
                e.top_hz / 1e3,
                100.0 * e.kept,
                f0 / 1e3,
                f1 / 1e3,
                info.codec
            ));
        }
        if e.kept < WARN_BELOW_KEPT {
            warnings.push(format!(
                "band cut: the recording stops at {:.1} kHz, {:.0} % of the chirp's {:.0}-{:.0} kHz band (a codec low-pass?): range resolution drops to about {:.1} cm; {how}",
                e.top_hz / 1e3,
                100.0 * e.kept,
                f0 / 1e3,
                f1 / 1e3,
                100.0 * acq.sound_speed / (2.0 * (e.top_hz - f0)).max(1.0)
            ));
        }
    }
    // The noise on the direct path, before the first echo from the image window.
    let off = acq.mic_offset_m;
    let direct = off[0].hypot(off[1]) / acq.sound_speed;
    let first_echo = 2.0 * (acq.range_m - 0.125).max(0.05) / acq.sound_speed;
    let len = (((first_echo - direct) * acq.sample_rate) as usize).clamp(32, 256);
    let sync = aim_dsp::sync::find_start(rec, acq, direct, &mut fft).ok();
    let clock_ppm = sync
        .as_ref()
        .filter(|s| s.chirps_found >= 10)
        .map(|s| (s.period_s / acq.period_s - 1.0) * 1e6);
    let noise = sync.as_ref().and_then(|s| {
        let arr: Vec<f64> = s
            .arrivals_s
            .iter()
            .flatten()
            .map(|t| t * acq.sample_rate)
            .collect();
        direct_path_noise(rec, &arr, len, &mut fft)
    });
    let (noise_db, quant_db) = match noise {
        Some((q, rms)) => (
            Some(db(q)),
            // A 16-bit quantiser's floor, LSB^2 / 12, against the same direct path.
            Some(db((2f64.powi(-15)).powi(2) / 12.0 / (rms * rms).max(1e-30))),
        ),
        None => (None, None),
    };
    if !info.lossless {
        let cost = match (noise_db, quant_db) {
            (Some(n), Some(q)) => format!(
                "its noise on the direct path is {n:.0} dB (a 16-bit WAV's floor here: {q:.0} dB), and echoes 40 to 80 dB under the direct path drown in it"
            ),
            _ => "its noise, shaped around the strong direct path, buries the weak echoes".into(),
        };
        warnings.push(format!(
            "lossy input ({}, {kbps:.0} kbit/s): {cost}; {how}",
            info.codec
        ));
    }
    if info.skipped_packets > 0 {
        warnings.push(format!(
            "the decoder skipped {} damaged packets: gaps in the recording",
            info.skipped_packets
        ));
    }
    let report = json!({
        "clock_ppm": clock_ppm,
        "codec": info.codec,
        "lossless": info.lossless,
        "bit_rate_kbps": kbps,
        "band_top_hz": edge.map(|e| e.top_hz),
        "band_kept": edge.map(|e| e.kept),
        "direct_noise_db": noise_db,
        "quantisation_floor_db": quant_db,
    });
    Ok(Checked { report, clock_ppm })
}
