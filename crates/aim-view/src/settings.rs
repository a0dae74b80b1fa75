//! The viewer's copy of `aim process`'s switches; the CLI's backend turns it into the same flags.
use std::path::PathBuf;

/// Interference cancellation (`--cancel`, `--no-cancel`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cancel {
    Off,
    Sub,
    Ce,
    S1,
    S1s2,
}

/// Dechirp mode (`--dechirp`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dechirp {
    Exact,
    Paper,
}

/// Autofocus (`--autofocus`, `--no-autofocus`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autofocus {
    Off,
    Pga,
    Mpga,
}

/// Image former (`--former`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Former {
    /// RMA, or back-projection with a mic offset (`aim process --former auto`).
    Auto,
    Rma,
    Bp,
}

/// Focus (`--focus`, `--no-focus`); it runs only with a response CSV.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Focus {
    Off,
    /// Equalise always, CLEAN when the image is point-like (`aim process`'s default).
    Auto,
    Lasso,
    Equalise,
    /// Equalise, then CLEAN whatever the scene.
    Clean,
}

/// Every switch of `aim process` the viewer offers. Text fields stay text so that a half-typed
/// value is the backend's one-line error, exactly as on the command line.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The recording (WAV) or an image (.npy).
    pub trace: PathBuf,
    pub cancel: Cancel,
    /// `--direct` WAV; empty = none.
    pub direct: String,
    pub dechirp: Dechirp,
    /// `--no-quantisation-compensation` when false.
    pub quantisation_compensation: bool,
    pub autofocus: Autofocus,
    /// `--space-variant-bands` (0..=4).
    pub strips: u16,
    pub former: Former,
    /// `--looks`, e.g. "3x3".
    pub looks: String,
    pub focus: Focus,
    /// `--response` CSV; empty = none.
    pub response: String,
    /// `--window x0,x1,y0,y1` in m; empty = the default window.
    pub window: String,
    /// `--grid COLSxROWS`; empty = the default grid.
    pub grid: String,
    /// The other `aim process` flags (acquisition, channel, former options...), as the backend
    /// parses them under the switches above: a view (or `--compare`'s second one) keeps every
    /// flag it was given, not only the panel's. Empty = none.
    pub flags: String,
    /// Compute the two-mic height layer too (the Height switch; not an `aim process` flag: the
    /// viewer's layer, computed only while it is on).
    pub height: bool,
}

impl Settings {
    /// The same switches on another trace (how the viewer starts from the backend's defaults).
    pub fn with_trace(&self, trace: impl Into<PathBuf>) -> Self {
        Settings {
            trace: trace.into(),
            ..self.clone()
        }
    }

    /// True when `self` and `other` differ at most in [`Settings::height`]: the same image.
    pub fn same_image(&self, other: &Settings) -> bool {
        *self
            == Settings {
                height: self.height,
                ..other.clone()
            }
    }

    /// True for an image file (.npy), which is shown as it is, without processing.
    pub fn is_image(&self) -> bool {
        self.trace
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
    }

    /// The equivalent `aim process` command line (shown in the panel, so a view can be
    /// reproduced): the switches that differ from `defaults` (the backend's, i.e. `aim process`'s).
    pub fn command_line(&self, defaults: &Settings) -> String {
        let d = defaults;
        let mut c = format!("aim process {}", self.trace.display());
        if !self.flags.trim().is_empty() && self.flags.trim() != d.flags.trim() {
            c += &format!(" {}", self.flags.trim());
        }
        if self.cancel != d.cancel {
            match self.cancel {
                Cancel::Off => c += " --no-cancel",
                m => c += &format!(" --cancel {}", format!("{m:?}").to_lowercase()),
            }
        }
        if !self.direct.trim().is_empty() {
            c += &format!(" --direct {}", self.direct.trim());
        }
        if self.dechirp != d.dechirp {
            c += &format!(
                " --dechirp {}",
                format!("{:?}", self.dechirp).to_lowercase()
            );
        }
        if !self.quantisation_compensation && d.quantisation_compensation {
            c += " --no-quantisation-compensation";
        }
        if self.autofocus != d.autofocus {
            match self.autofocus {
                Autofocus::Off => c += " --no-autofocus",
                m => c += &format!(" --autofocus {}", format!("{m:?}").to_lowercase()),
            }
        }
        if self.strips != d.strips {
            c += &format!(" --space-variant-bands {}", self.strips);
        }
        if self.former != d.former {
            c += &format!(" --former {}", format!("{:?}", self.former).to_lowercase());
        }
        if self.looks.trim() != d.looks.trim() {
            c += &format!(" --looks {}", self.looks.trim());
        }
        if self.focus != d.focus {
            match self.focus {
                Focus::Off => c += " --no-focus",
                m => c += &format!(" --focus {}", format!("{m:?}").to_lowercase()),
            }
        }
        if !self.response.trim().is_empty() {
            c += &format!(" --response {}", self.response.trim());
        }
        if !self.window.trim().is_empty() {
            // Space-separated: clap's `--window` takes four values (the comma form fails there).
            let w: Vec<&str> = self.window.split(',').map(str::trim).collect();
            c += &format!(" --window {}", w.join(" "));
        }
        if !self.grid.trim().is_empty() {
            c += &format!(" --grid {}", self.grid.trim());
        }
        c
    }

    /// The method a stage's on switch turns on: the default's, or `fallback` when the default
    /// is off (so the switch always does something).
    pub fn on_or<T: PartialEq + Copy>(default: T, off: T, fallback: T) -> T {
        if default == off {
            fallback
        } else {
            default
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Some backend's defaults, for the crate's own tests (the `aim` binary's come from
    /// `aim process`'s parser: src/app/viewer.rs).
    pub(crate) fn defaults() -> Settings {
        Settings {
            trace: PathBuf::new(),
            cancel: Cancel::S1s2,
            direct: String::new(),
            dechirp: Dechirp::Exact,
            quantisation_compensation: true,
            autofocus: Autofocus::Mpga,
            strips: 3,
            former: Former::Auto,
            looks: "3x3".into(),
            focus: Focus::Auto,
            response: String::new(),
            window: String::new(),
            grid: String::new(),
            flags: String::new(),
            height: false,
        }
    }

    #[test]
    fn command_line_names_what_differs_from_the_defaults() {
        let d = defaults();
        let s = d.with_trace("t.wav");
        assert_eq!(s.command_line(&d), "aim process t.wav");
        let mut s = d.with_trace("t.wav");
        s.autofocus = Autofocus::Off;
        s.cancel = Cancel::Ce;
        assert_eq!(
            s.command_line(&d),
            "aim process t.wav --cancel ce --no-autofocus"
        );
        // Other defaults: the same settings print the flags that now differ.
        let mut d2 = d.clone();
        d2.cancel = Cancel::Ce;
        d2.looks = "1".into();
        assert_eq!(
            s.command_line(&d2),
            "aim process t.wav --no-autofocus --looks 3x3"
        );
        // The flags the panel has no switch for come right after the trace.
        let mut s3 = s.clone();
        s3.flags = "--range-m 0.5".into();
        assert_eq!(
            s3.command_line(&d),
            "aim process t.wav --range-m 0.5 --cancel ce --no-autofocus"
        );
        assert!(d.with_trace("a.NPY").is_image());
        assert_eq!(
            Settings::on_or(Cancel::Off, Cancel::Off, Cancel::Sub),
            Cancel::Sub
        );
        assert_eq!(
            Settings::on_or(Cancel::Ce, Cancel::Off, Cancel::Sub),
            Cancel::Ce
        );
    }
}
