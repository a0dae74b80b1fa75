//! The response's CSV form: `freq_hz,gain_db[,phase_rad]` rows, `#` comments.
use super::Response;
use crate::DspError;
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

impl Response {
    /// Parses `freq_hz,gain_db[,phase_rad]` lines; `#` lines, blank lines and one leading
    /// `freq_hz,...` header are skipped. Every row must have the same number of columns.
    pub fn parse_csv(text: &str) -> Result<Self, DspError> {
        let (mut f, mut g, mut p) = (Vec::new(), Vec::new(), Vec::new());
        let mut cols = None;
        for (no, raw) in text.lines().enumerate() {
            let line = raw.trim();
            if line.is_empty()
                || line.starts_with('#')
                || (f.is_empty() && line.starts_with("freq"))
            {
                continue;
            }
            let vals = parse_row(line, no + 1)?;
            if *cols.get_or_insert(vals.len()) != vals.len() {
                return Err(csv_error(
                    no + 1,
                    "has a different number of columns than the rows above",
                ));
            }
            f.push(vals[0]);
            g.push(vals[1]);
            if let Some(&ph) = vals.get(2) {
                p.push(ph);
            }
        }
        let phase = if cols == Some(3) { Some(p) } else { None };
        Response::new(f, g, phase).map_err(|e| match e {
            DspError::TooShort(_) => {
                DspError::TooShort("the response CSV holds no data rows".into())
            }
            other => other,
        })
    }

    /// Formats as CSV: a comment header, then `freq_hz,gain_db[,phase_rad]` rows.
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "# aim frequency response (speaker + microphone), gain relative to the median\n",
        );
        s.push_str(if self.phase_rad.is_some() {
            "# freq_hz,gain_db,phase_rad\n"
        } else {
            "# freq_hz,gain_db\n"
        });
        for i in 0..self.freq_hz.len() {
            s.push_str(&format!("{},{:.4}", self.freq_hz[i], self.gain_db[i]));
            if let Some(p) = &self.phase_rad {
                s.push_str(&format!(",{:.6}", p[i]));
            }
            s.push('\n');
        }
        s
    }
}

fn csv_error(line: usize, what: &str) -> DspError {
    DspError::InvalidParameter(format!("response CSV line {line} {what}"))
}

fn parse_row(line: &str, no: usize) -> Result<Vec<f64>, DspError> {
    let cells: Vec<&str> = line.split(',').map(str::trim).collect();
    if !(2..=3).contains(&cells.len()) {
        return Err(csv_error(
            no,
            "must be freq_hz,gain_db or freq_hz,gain_db,phase_rad",
        ));
    }
    cells
        .iter()
        .map(|c| match c.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(csv_error(no, "holds a non-finite number")),
            Err(_) => Err(csv_error(
                no,
                &format!("holds `{c}`, which is not a number"),
            )),
        })
        .collect()
}
