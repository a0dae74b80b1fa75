//! Air absorption by ISO 9613-1:1993 (pure-tone attenuation coefficient, equations 3 to 5), and
//! its application to a signal as a zero-phase filter over a path length.
use aim_dsp::fft::Fft;
use aim_dsp::C64;
use serde::Deserialize;

/// `[budget.air]`: the atmosphere the sound travels through.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AirSpec {
    /// Air temperature, degrees Celsius (ISO 9613-1's range: -20 to 50).
    pub temperature_c: f64,
    /// Relative humidity, % (10 to 100).
    pub humidity_pct: f64,
    /// Atmospheric pressure, kPa (default 101.325, the reference atmosphere).
    #[serde(default = "reference_kpa")]
    pub pressure_kpa: f64,
}

fn reference_kpa() -> f64 {
    101.325
}

impl AirSpec {
    /// Checks the standard's stated ranges; one line naming the key.
    pub fn validate(&self) -> Result<(), String> {
        let ok = |v: f64, lo: f64, hi: f64| v.is_finite() && v >= lo && v <= hi;
        if !ok(self.temperature_c, -20.0, 50.0) {
            return Err("[budget.air] temperature_c must be within -20 to 50 (ISO 9613-1)".into());
        }
        if !ok(self.humidity_pct, 10.0, 100.0) {
            return Err("[budget.air] humidity_pct must be within 10 to 100 (ISO 9613-1)".into());
        }
        if !ok(self.pressure_kpa, 50.0, 200.0) {
            return Err("[budget.air] pressure_kpa must be within 50 to 200".into());
        }
        Ok(())
    }

    /// Attenuation coefficient at `f` Hz, dB per metre (ISO 9613-1 equation 5).
    pub fn alpha_db_per_m(&self, f: f64) -> f64 {
        const PR: f64 = 101.325; // reference pressure, kPa
        const T0: f64 = 293.15; // reference temperature, K
        const T01: f64 = 273.16; // triple point of water, K
        let t = self.temperature_c + 273.15;
        let pa = self.pressure_kpa / PR;
        // Molar concentration of water vapour, % (annex B: the saturation pressure).
        let c = -6.8346 * (T01 / t).powf(1.261) + 4.6151;
        let h = self.humidity_pct * 10f64.powf(c) / pa;
        let fr_o = pa * (24.0 + 4.04e4 * h * (0.02 + h) / (0.391 + h));
        let fr_n = pa
            * (t / T0).powf(-0.5)
            * (9.0 + 280.0 * h * (-4.170 * ((t / T0).powf(-1.0 / 3.0) - 1.0)).exp());
        let f2 = f * f;
        8.686
            * f2
            * (1.84e-11 / pa * (t / T0).sqrt()
                + (t / T0).powf(-2.5)
                    * (0.01275 * (-2239.1 / t).exp() / (fr_o + f2 / fr_o)
                        + 0.1068 * (-3352.0 / t).exp() / (fr_n + f2 / fr_n)))
    }

    /// Filters `x` (sampled at `fs`) by the absorption over `path_m` metres: each frequency's
    /// amplitude times 10^(-alpha(f) path / 20), zero phase (the delay is the caller's).
    pub fn apply(&self, x: &mut [f64], fs: f64, path_m: f64) {
        if x.is_empty() || path_m <= 0.0 {
            return;
        }
        // Zero-padded to an even FFT length with room for the filter's short impulse response.
        let n = aim_dsp::fft::fast_len(x.len() + 4096).next_multiple_of(2);
        let mut buf = vec![0.0; n];
        buf[..x.len()].copy_from_slice(x);
        let mut spec = vec![C64::new(0.0, 0.0); n / 2 + 1];
        let mut fft = Fft::new();
        fft.forward_real(&mut buf, &mut spec);
        for (k, v) in spec.iter_mut().enumerate() {
            let f = k as f64 * fs / n as f64;
            *v *= 10f64.powf(-self.alpha_db_per_m(f) * path_m / 20.0) / n as f64;
        }
        fft.inverse_real(&mut spec, &mut buf);
        x.copy_from_slice(&buf[..x.len()]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn air(t: f64, h: f64) -> AirSpec {
        AirSpec {
            temperature_c: t,
            humidity_pct: h,
            pressure_kpa: 101.325,
        }
    }

    /// The standard's published values (ISO 9613-1 Table 1, dB/km, at the reference pressure;
    /// and ISO 9613-2 Table 2, which quotes part 1 at the octave bands' exact mid-band
    /// frequencies 1000 * 10^(3k/10) Hz): the formula within their rounding (3 significant figures
    /// in Table 1, 0.1 dB/km or 3 figures in Table 2) plus 1 %.
    #[test]
    fn absorption_matches_the_standards_tables() {
        let octave = |k: i32| 1000.0 * 10f64.powf(3.0 * k as f64 / 10.0);
        let rows: [(f64, f64, f64, f64); 13] = [
            // (temperature C, humidity %, frequency Hz, dB/km)
            (-20.0, 10.0, 50.0, 0.589),
            (20.0, 15.0, 6300.0, 175.0),
            (20.0, 80.0, 50.0, 0.0501),
            (20.0, 80.0, 1000.0, 5.15),
            (20.0, 80.0, 10_000.0, 105.0),
            (10.0, 70.0, octave(2), 32.8),
            (10.0, 70.0, octave(3), 117.0),
            (10.0, 70.0, octave(0), 3.7),
            (20.0, 70.0, octave(2), 22.9),
            (20.0, 70.0, octave(3), 76.6),
            (15.0, 20.0, octave(3), 202.0),
            (15.0, 50.0, octave(3), 129.0),
            (15.0, 80.0, octave(3), 82.8),
        ];
        for (t, h, f, want) in rows {
            let got = air(t, h).alpha_db_per_m(f) * 1e3;
            let tol = 0.01 * want + 0.5 * 10f64.powf(want.log10().floor() - 2.0);
            assert!(
                (got - want).abs() <= tol.max(0.05),
                "{t} C {h} % {f:.0} Hz: {got:.4} dB/km, table {want}"
            );
        }
    }

    /// A tone through the filter loses exactly alpha(f) * path dB, and keeps its phase.
    #[test]
    fn the_filter_attenuates_a_tone_by_alpha_times_path() {
        let (fs, f) = (48_000.0, 18_000.0);
        let a = air(20.0, 50.0);
        let x: Vec<f64> = (0..48_000)
            .map(|i| (core::f64::consts::TAU * f * i as f64 / fs).cos())
            .collect();
        let mut y = x.clone();
        a.apply(&mut y, fs, 4.0);
        let g = 10f64.powf(-a.alpha_db_per_m(f) * 4.0 / 20.0);
        // Away from the ends (the tone is cut there): y = g x sample by sample.
        let worst = (5000..43_000)
            .map(|i| (y[i] - g * x[i]).abs())
            .fold(0.0, f64::max);
        assert!(worst < 2e-3, "{worst}");
        assert!(g < 0.9, "18 kHz over 4 m should lose over 1 dB: {g}");
    }

    #[test]
    fn out_of_range_air_is_an_error() {
        assert!(air(60.0, 50.0).validate().is_err());
        assert!(air(20.0, 5.0).validate().is_err());
        assert!(air(20.0, 50.0).validate().is_ok());
    }
}
