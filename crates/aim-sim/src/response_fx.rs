//! The combined speaker+mic frequency response as a simulator effect (the focus issue): parametric
//! (dip + tilt) or read from a response CSV. Without it the chain is flat.
//!
//! ```toml
//! [response]                  # parametric: any of these keys turns it on; the rest take the
//! dip_depth_db = 12.0         # paper-like default (aim_dsp::response::Parametric::default())
//! dip_centre_hz = 16000.0
//! dip_width_hz = 1500.0       # full width at half the dip's depth
//! tilt_db_per_khz = -0.3
//! tilt_ref_hz = 16000.0
//! ```
//! or `csv = "fixtures/responses/paper_like.csv"` (`freq_hz,gain_db[,phase_rad]`): an absolute path,
//! or one relative to the current directory (a scene is parsed from text and does not know where
//! its file was). Both at once is an error. The whole microphone signal (echoes, direct path,
//! noise) and the calibration recording go through H(f) (`aim_dsp::response::apply_response`).
use aim_dsp::geometry::Acquisition;
use aim_dsp::response::{apply_response, Parametric, Response};
use serde::Deserialize;

/// The `[response]` table of a scene.
#[derive(Debug, Clone, Deserialize, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ResponseSpec {
    /// Dip depth, dB (positive = a dip).
    pub dip_depth_db: Option<f64>,
    /// Dip centre, Hz.
    pub dip_centre_hz: Option<f64>,
    /// Dip full width at half depth, Hz.
    pub dip_width_hz: Option<f64>,
    /// Tilt, dB per kHz.
    pub tilt_db_per_khz: Option<f64>,
    /// Where the tilt is 0 dB, Hz.
    pub tilt_ref_hz: Option<f64>,
    /// A response CSV instead of the parametric model.
    pub csv: Option<String>,
}

impl ResponseSpec {
    fn parametric_keys(&self) -> bool {
        [
            self.dip_depth_db,
            self.dip_centre_hz,
            self.dip_width_hz,
            self.tilt_db_per_khz,
            self.tilt_ref_hz,
        ]
        .iter()
        .any(|v| v.is_some())
    }

    /// The response the scene asks for, or None when it asks for none.
    pub fn response(&self) -> Result<Option<Response>, String> {
        if let Some(path) = &self.csv {
            if self.parametric_keys() {
                return Err("[response]: give either csv or the parametric keys, not both".into());
            }
            let text =
                std::fs::read_to_string(path).map_err(|e| format!("[response] csv {path}: {e}"))?;
            return Response::parse_csv(&text)
                .map(Some)
                .map_err(|e| format!("[response] csv {path}: {e}"));
        }
        if !self.parametric_keys() {
            return Ok(None);
        }
        let d = Parametric::default();
        let p = Parametric {
            dip_depth_db: self.dip_depth_db.unwrap_or(d.dip_depth_db),
            dip_centre_hz: self.dip_centre_hz.unwrap_or(d.dip_centre_hz),
            dip_width_hz: self.dip_width_hz.unwrap_or(d.dip_width_hz),
            tilt_db_per_khz: self.tilt_db_per_khz.unwrap_or(d.tilt_db_per_khz),
            tilt_ref_hz: self.tilt_ref_hz.unwrap_or(d.tilt_ref_hz),
        };
        // 10 Hz steps over 0 .. 30 kHz: finer than any feature the parametric model can have.
        p.to_response(0.0, 30_000.0, 10.0)
            .map(Some)
            .map_err(|e| format!("[response]: {e}"))
    }
}

/// Filters the whole microphone signal through the response. Without a response it does nothing.
pub fn apply(spec: &ResponseSpec, acq: &Acquisition, samples: &mut [f64]) -> Result<(), String> {
    let Some(resp) = spec.response()? else {
        return Ok(());
    };
    let out = apply_response(&resp, samples, acq.sample_rate).map_err(|e| e.to_string())?;
    samples.copy_from_slice(&out);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> ResponseSpec {
        crate::parse_scene(&format!("[[point]]\nx = 0.0\ny = 0.4\n[response]\n{text}"))
            .unwrap()
            .response
    }

    /// Gain of the filtered signal at f, relative to the unfiltered one (single tone).
    fn tone_gain_db(s: &ResponseSpec, f: f64) -> f64 {
        let acq = Acquisition::default();
        let fs = acq.sample_rate;
        let x: Vec<f64> = (0..48_000)
            .map(|i| (2.0 * std::f64::consts::PI * f * i as f64 / fs).sin())
            .collect();
        let mut y = x.clone();
        apply(s, &acq, &mut y).unwrap();
        let mid = 12_000..36_000;
        let e = |v: &[f64]| v[mid.clone()].iter().map(|a| a * a).sum::<f64>();
        10.0 * (e(&y) / e(&x)).log10()
    }

    #[test]
    fn absent_table_changes_nothing() {
        let s = ResponseSpec::default();
        assert_eq!(s.response().unwrap(), None);
        let mut x = vec![0.5, -0.25, 1.0];
        apply(&s, &Acquisition::default(), &mut x).unwrap();
        assert_eq!(x, vec![0.5, -0.25, 1.0]);
    }

    #[test]
    fn parametric_dip_shows_at_its_depth() {
        let s = spec("dip_depth_db = 12.0\ndip_centre_hz = 16000.0\ntilt_db_per_khz = 0.0\n");
        let g_dip = tone_gain_db(&s, 16_000.0);
        let g_off = tone_gain_db(&s, 11_000.0);
        assert!((g_dip + 12.0).abs() < 0.2, "{g_dip}");
        assert!(g_off.abs() < 0.2, "{g_off}");
    }

    #[test]
    fn csv_and_parametric_together_is_an_error() {
        let s = spec("csv = \"x.csv\"\ndip_depth_db = 3.0\n");
        assert!(s.response().unwrap_err().contains("not both"));
    }

    #[test]
    fn missing_csv_is_one_line() {
        let s = spec("csv = \"/nonexistent/resp.csv\"\n");
        let e = s.response().unwrap_err();
        assert!(
            e.contains("/nonexistent/resp.csv") && !e.contains('\n'),
            "{e}"
        );
    }

    #[test]
    fn unknown_key_is_refused() {
        let r = crate::parse_scene("[[point]]\nx = 0.0\ny = 0.4\n[response]\ndip_db = 3.0\n");
        assert!(r.is_err());
    }
}
