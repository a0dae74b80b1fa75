//! Every limit on what `aim` accepts, in one place, each with why. Values past a limit are refused
//! before any allocation or stage runs, with a message naming the value and the limit; values
//! that are legal but implausible for imaging in air give a warning.
//!
//! The library crates enforce the limits of what they parse themselves (typed errors there):
//! file and text sizes in aim-audio ([`aim_audio::limits`]), scene values in aim-sim
//! ([`aim_sim::scene::limits`]); they are re-exported here so this file is the whole table.
use aim_dsp::geometry::{Acquisition, Window};

// The whole table in one place; these are enforced where they are parsed.
#[allow(unused_imports)]
pub use aim_audio::limits::{MAX_AUDIO_BYTES, MAX_SAMPLES, MAX_TEXT_BYTES};
#[allow(unused_imports)]
pub use aim_sim::scene::limits::{MAX_SCATTERERS, MAX_SCATTERER_ECHOES};

/// Chirps in a swipe: 10 000 at the paper's 100 ms period is a 17-minute swipe (the paper uses
/// 50); every stage is linear in it and the recording must hold them all.
pub const MAX_CHIRPS: usize = 10_000;
/// Pixels of the image grid: 4 million (2000 x 2000, 250 times the default 161 x 101); the
/// formers hold several complex arrays of this size (about 64 bytes a pixel).
pub const MAX_PIXELS: usize = 4_000_000;
/// Pixels along one side of the grid: a 2 x 8 000 000 grid is within MAX_PIXELS but the range
/// former's spectra scale with the longer side.
pub const MAX_GRID_SIDE: usize = 8192;
/// Samples along track the range-migration former pads the aperture to (window extent over the
/// chirp spacing): past this an absurdly small aperture would allocate gigabytes.
pub const MAX_ALONG_TRACK: f64 = 65_536.0;
/// Aperture (swipe length), m: 1 mm to 10 m (a hand swipes 0.05 to 1 m).
pub const APERTURE_M: (f64, f64) = (1e-3, 10.0);
/// Object range, m: 1 cm to 50 m (a phone's speaker reaches a few metres).
pub const RANGE_M: (f64, f64) = (0.01, 50.0);
/// Speed of sound, m/s: 100 to 2000 (air is 331 to 355 from -0 to 40 C, water 1480).
pub const SOUND_SPEED: (f64, f64) = (100.0, 2000.0);
/// Chirp period, s: up to 10 s (the paper's is 0.1 s).
pub const MAX_PERIOD_S: f64 = 10.0;
/// Start of the first chirp, s: within the longest recording read.
pub const MAX_START_S: f64 = 3600.0;
/// Image window coordinates, m: within 50 m of the device.
pub const MAX_WINDOW_M: f64 = 50.0;

/// Plausible imaging in air (outside: a warning, not an error).
const PLAUSIBLE_RANGE_M: (f64, f64) = (0.05, 5.0);
const PLAUSIBLE_APERTURE_M: (f64, f64) = (0.02, 2.0);
const PLAUSIBLE_SOUND_SPEED: (f64, f64) = (300.0, 370.0);

fn within(name: &str, v: f64, (lo, hi): (f64, f64), unit: &str) -> Result<(), String> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(format!(
            "{name} {v} {unit} is outside the accepted {lo} to {hi} {unit}"
        ))
    }
}

/// The acquisition's values against their limits (no recording needed).
fn check_values(acq: &Acquisition) -> Result<(), String> {
    if acq.n_chirps > MAX_CHIRPS {
        return Err(format!(
            "--chirps {} is over the limit of {MAX_CHIRPS} chirps",
            acq.n_chirps
        ));
    }
    within("--aperture-m", acq.aperture_m, APERTURE_M, "m")?;
    within("--range-m", acq.range_m, RANGE_M, "m")?;
    within("--sound-speed", acq.sound_speed, SOUND_SPEED, "m/s")?;
    within(
        "--period-ms",
        acq.period_s * 1e3,
        (0.0, MAX_PERIOD_S * 1e3),
        "ms",
    )?;
    within(
        "--chirp-ms",
        acq.chirp.duration_s * 1e3,
        (0.0, MAX_PERIOD_S * 1e3),
        "ms",
    )?;
    if let Some(s) = acq.start_s {
        within("--start-s", s, (0.0, MAX_START_S), "s")?;
    }
    Ok(())
}

/// Checks the acquisition's sizes and values against the limits and the recording's length
/// (`frames` samples); returns warnings for implausible but accepted values.
pub fn check_acquisition(acq: &Acquisition, frames: usize) -> Result<Vec<String>, String> {
    check_values(acq)?;
    // The whole train must be in the recording: checked here, before any stage runs.
    let fs = acq.sample_rate;
    let need_s = acq.start_s.unwrap_or(0.0)
        + (acq.n_chirps.max(1) - 1) as f64 * acq.period_s
        + acq.chirp.duration_s;
    let have_s = frames as f64 / fs;
    if need_s * fs > frames as f64 {
        return Err(format!(
            "{} chirps every {} ms{} need {need_s:.2} s of recording; it holds {have_s:.2} s (wrong --chirps, --period-ms or --start-s?)",
            acq.n_chirps,
            acq.period_s * 1e3,
            acq.start_s.map_or(String::new(), |s| format!(" from {s} s"))
        ));
    }
    let mut warn = Vec::new();
    let mut odd = |name: &str, v: f64, (lo, hi): (f64, f64), unit: &str, why: &str| {
        if v < lo || v > hi {
            warn.push(format!(
                "implausible {name} {v} {unit} (expected {lo} to {hi} {unit}: {why})"
            ));
        }
    };
    odd(
        "range",
        acq.range_m,
        PLAUSIBLE_RANGE_M,
        "m",
        "a phone's speaker reaches a few metres",
    );
    odd(
        "aperture",
        acq.aperture_m,
        PLAUSIBLE_APERTURE_M,
        "m",
        "a hand's swipe",
    );
    odd(
        "sound speed",
        acq.sound_speed,
        PLAUSIBLE_SOUND_SPEED,
        "m/s",
        "air between -50 and 70 C",
    );
    Ok(warn)
}

/// Checks the image grid (checked arithmetic) and what the range former would allocate for it.
pub fn check_window(w: &Window, acq: &Acquisition) -> Result<(), String> {
    check_values(acq)?;
    let px = w.cols.checked_mul(w.rows).filter(|&p| p <= MAX_PIXELS);
    if px.is_none() || w.cols > MAX_GRID_SIDE || w.rows > MAX_GRID_SIDE {
        return Err(format!(
            "--grid {}x{} is over the limit of {MAX_PIXELS} pixels and {MAX_GRID_SIDE} a side",
            w.cols, w.rows
        ));
    }
    if w.x_m
        .iter()
        .chain(&w.y_m)
        .any(|v| !v.is_finite() || v.abs() > MAX_WINDOW_M)
    {
        return Err(format!(
            "--window {},{},{},{} reaches past {MAX_WINDOW_M} m",
            w.x_m[0], w.x_m[1], w.y_m[0], w.y_m[1]
        ));
    }
    let extent = (w.x_m[1] - w.x_m[0]) + acq.aperture_m + 2.0 * (w.x_m[0] + w.x_m[1]).abs();
    let along = extent / acq.spacing_m();
    if !along.is_finite() || along > MAX_ALONG_TRACK {
        return Err(format!(
            "the aperture {} m over {} chirps spaces them {:.3e} m apart: the window needs {along:.3e} samples along track, over the limit of {MAX_ALONG_TRACK}",
            acq.aperture_m,
            acq.n_chirps,
            acq.spacing_m()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_name_value_and_limit() {
        let a = Acquisition {
            n_chirps: usize::MAX,
            ..Acquisition::default()
        };
        let e = check_acquisition(&a, 1 << 20).unwrap_err();
        assert!(
            e.contains("18446744073709551615") && e.contains("10000"),
            "{e}"
        );
        let a = Acquisition {
            n_chirps: 1_000_000,
            ..Acquisition::default()
        };
        assert!(check_acquisition(&a, 48_000 * 6).is_err());
        let a = Acquisition {
            start_s: Some(f64::NAN),
            ..Acquisition::default()
        };
        assert!(check_acquisition(&a, 48_000 * 60)
            .unwrap_err()
            .contains("--start-s NaN"));
        let mut w = Window::default_for(0.4);
        w.cols = usize::MAX / 2 + 1;
        w.rows = 2;
        assert!(check_window(&w, &Acquisition::default()).is_err());
        let a = Acquisition {
            aperture_m: 1e-9,
            ..Acquisition::default()
        };
        assert!(check_window(&Window::default_for(0.4), &a).is_err());
        assert!(check_window(&Window::default_for(0.4), &Acquisition::default()).is_ok());
    }
}
