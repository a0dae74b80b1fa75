//! What the recorder did to a recording before `aim process` images it: the chirp band actually
//! present (a codec low-pass), and for any input the noise on the direct path (a lossy codec's
//! damage), with one warning line each and an error when too little of the band is left.
use aim_audio::AudioInfo;
use aim_dsp::fft::Fft;
use aim_dsp::geometry::Acquisition;
use aim_dsp::quality::{direct_path_noise, Psd};
use serde_json::{json, Value};

/// Share of the chirp band under which a warning is given (a codec low-pass, or a dead tweeter).
const WARN_BELOW_KEPT: f64 = 0.97;
/// Share of the chirp band under which the recording is refused.
const REFUSE_BELOW_KEPT: f64 = 0.5;

/// Peak level under which a recording is silence: a 24-bit converter's least step (-144 dBFS);
/// all-denormal or all-zero samples are far below it.
const SILENT_PEAK: f64 = 1.0 / (1u64 << 24) as f64;

/// Share of a recording's energy in the chirp band under which a given start is warned about:
/// the direct path alone puts most of a chirp recording's energy there; white noise over a 24 kHz
/// band puts half, DC, hum or another band almost none.
const MIN_IN_BAND_SHARE: f64 = 0.1;

fn db(x: f64) -> f64 {
    10.0 * x.max(1e-30).log10()
}

/// What [`check`] measured: the report's `recording` object, and the recorder's clock offset
/// against the player from the chirp period sync fitted (ppm), when sync found the train.
pub struct Checked {
    pub report: Value,
    pub clock_ppm: Option<f64>,
    /// Sync over the whole recording with the acquisition checked (None when it found no train).
    pub sync: Option<aim_dsp::sync::SyncResult>,
}

/// The room's reverberation one period after the last chirp against its echo region, dB (None when
/// the recording ends too soon or the train's start is unknown); warns when it is over the level
/// that costs the image nothing (issue 18, docs/room.md), with the period that would bring it
/// under when the recording shows enough of the decay to tell.
fn room_tail(
    rec: &[f64],
    acq: &Acquisition,
    sync: Option<&aim_dsp::sync::SyncResult>,
    period_s: f64,
    fft: &mut Fft,
    warnings: &mut Vec<String>,
) -> Option<f64> {
    let start = acq.start_s.or(sync.map(|s| s.start_s))?;
    let window = aim_dsp::geometry::Window::default_for(acq.range_m);
    // The last chirp where the recording's clock puts it (`period_s`, the fitted period: two
    // devices are up to 100 ppm apart, a ms over the train).
    let timed = Acquisition {
        period_s,
        ..acq.clone()
    };
    let est = aim_dsp::cancel::tails::measure(rec, &timed, start, &window, fft).ok()?;
    let tail = est.tail_db?;
    let target = crate::cli::calibrate::TAIL_TARGET_DB;
    // Only a decaying tail is the room's; a level that does not decay is the recording's noise.
    if tail > target && est.rt60_s.is_some() {
        let cure = match aim_dsp::cancel::tails::recommend_period(&est, acq.period_s, target) {
            Some(p) if est.fit_range_db >= 20.0 => format!(
                "record with a period of {:.0} ms (`aim capture --period-ms {:.0}`; the room's reverberation time here is {:.2} s)",
                p * 1e3,
                p * 1e3,
                est.rt60_s.unwrap_or(0.0)
            ),
            _ => "record with a longer period (`aim calibrate room` measures the one it needs)".into(),
        };
        warnings.push(format!(
            "room: the earlier chirps' reverberation reaches the object's delays {tail:.1} dB under its echoes (the image loses nothing under {target:.0} dB, docs/room.md): the image may blur; {cure}"
        ));
    }
    Some(tail)
}

/// Measures the recording; pushes warnings; errors when less than half the band is left.
pub fn check(
    rec: &[f64],
    acq: &Acquisition,
    info: &AudioInfo,
    warnings: &mut Vec<String>,
) -> Result<Checked, String> {
    let peak = rec.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if peak.is_nan() || peak < SILENT_PEAK {
        return Err(format!(
            "the recording is silent: its peak is {:.0} dBFS, under a 24-bit step ({:.0} dBFS)",
            20.0 * peak.max(1e-300).log10(),
            20.0 * SILENT_PEAK.log10()
        ));
    }
    let mut fft = Fft::new();
    let (f0, f1) = (
        acq.chirp.f0.min(acq.chirp.f1),
        acq.chirp.f0.max(acq.chirp.f1),
    );
    // One Welch spectrum for the band's top and the in-band share.
    let psd = Psd::welch(rec, acq.sample_rate, &mut fft);
    let edge = psd.as_ref().and_then(|p| p.band_edge(f0, f1));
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
    // The same delay the pipeline's sync uses, so its result can stand for the pipeline's.
    let direct = aim_dsp::sync::direct_delay_s(acq);
    let first_echo = 2.0 * (acq.range_m - 0.125).max(0.05) / acq.sound_speed;
    let len = (((first_echo - direct) * acq.sample_rate) as usize).clamp(32, 256);
    let sync = aim_dsp::sync::find_start(rec, acq, direct, &mut fft);
    if let (Err(e), Some(start)) = (&sync, acq.start_s) {
        // Imaging from a given start would make a picture of noise without a word.
        warnings.push(format!(
            "the recording shows no chirp train ({e}); imaged from the given start {start} s anyway: is it a recording of the {:.0}-{:.0} kHz chirps?",
            f0 / 1e3,
            f1 / 1e3
        ));
    }
    let sync = sync.ok();
    if let (Some(_), Some(start)) = (&sync, acq.start_s) {
        let share = psd.as_ref().map_or(1.0, |p| p.share(f0, f1));
        if share < MIN_IN_BAND_SHARE {
            warnings.push(format!(
                "only {:.1} % of the recording's energy lies in the chirp's {:.0}-{:.0} kHz band (DC, hum, or chirps in another band?); imaged from the given start {start} s anyway",
                100.0 * share,
                f0 / 1e3,
                f1 / 1e3
            ));
        }
    }
    // The fitted period stands for the recording's clock when enough chirps were timed.
    let fitted = sync.as_ref().filter(|s| s.chirps_found >= 10);
    let clock_ppm = fitted.map(|s| (s.period_s / acq.period_s - 1.0) * 1e6);
    let period_s = fitted.map_or(acq.period_s, |s| s.period_s);
    let room_tail_db = room_tail(rec, acq, sync.as_ref(), period_s, &mut fft, warnings);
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
        "room_tail_db": room_tail_db,
    });
    Ok(Checked {
        report,
        clock_ppm,
        sync,
    })
}

/// Warns when a response CSV does not cover the chirp band (focus would extrapolate its edges).
pub fn check_response(
    r: &aim_dsp::response::Response,
    acq: &Acquisition,
    warnings: &mut Vec<String>,
) {
    let (f0, f1) = (
        acq.chirp.f0.min(acq.chirp.f1),
        acq.chirp.f0.max(acq.chirp.f1),
    );
    let lo = r.freq_hz.first().copied().unwrap_or(f64::NAN);
    let hi = r.freq_hz.last().copied().unwrap_or(f64::NAN);
    // Within one smoothing band of the edges counts as covering them.
    let step = if r.freq_hz.len() > 1 {
        (hi - lo) / (r.freq_hz.len() - 1) as f64
    } else {
        0.0
    };
    if !(lo <= f0 + step && hi >= f1 - step) {
        warnings.push(format!(
            "the response covers {:.1}-{:.1} kHz, not the chirp's {:.1}-{:.1} kHz: focus extrapolates its edges",
            lo / 1e3,
            hi / 1e3,
            f0 / 1e3,
            f1 / 1e3
        ));
    }
}
