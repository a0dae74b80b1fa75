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
}

impl Settings {
    /// `aim process`'s defaults for one trace.
    pub fn new(trace: impl Into<PathBuf>) -> Self {
        Settings {
            trace: trace.into(),
            cancel: Cancel::S1s2,
            direct: String::new(),
            dechirp: Dechirp::Exact,
            quantisation_compensation: true,
            autofocus: Autofocus::Mpga,
            strips: 3,
            former: Former::Rma,
            looks: "3x3".into(),
            focus: Focus::Auto,
            response: String::new(),
            window: String::new(),
            grid: String::new(),
        }
    }

    /// True for an image file (.npy), which is shown as it is, without processing.
    pub fn is_image(&self) -> bool {
        self.trace
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
    }

    /// The equivalent `aim process` command line (shown in the panel, so a view can be reproduced).
    pub fn command_line(&self) -> String {
        let mut c = format!("aim process {}", self.trace.display());
        match self.cancel {
            Cancel::Off => c += " --no-cancel",
            Cancel::S1s2 => {}
            m => c += &format!(" --cancel {}", format!("{m:?}").to_lowercase()),
        }
        if !self.direct.trim().is_empty() {
            c += &format!(" --direct {}", self.direct.trim());
        }
        if self.dechirp == Dechirp::Paper {
            c += " --dechirp paper";
        }
        if !self.quantisation_compensation {
            c += " --no-quantisation-compensation";
        }
        match self.autofocus {
            Autofocus::Off => c += " --no-autofocus",
            Autofocus::Pga => c += " --autofocus pga",
            Autofocus::Mpga => {}
        }
        if self.strips != 3 {
            c += &format!(" --space-variant-bands {}", self.strips);
        }
        if self.former == Former::Bp {
            c += " --former bp";
        }
        if self.looks.trim() != "3x3" {
            c += &format!(" --looks {}", self.looks.trim());
        }
        match self.focus {
            Focus::Off => c += " --no-focus",
            Focus::Equalise => c += " --focus equalise",
            Focus::Lasso => c += " --focus lasso",
            Focus::Clean => c += " --focus clean",
            Focus::Auto => {}
        }
        if !self.response.trim().is_empty() {
            c += &format!(" --response {}", self.response.trim());
        }
        if !self.window.trim().is_empty() {
            c += &format!(" --window={}", self.window.trim());
        }
        if !self.grid.trim().is_empty() {
            c += &format!(" --grid {}", self.grid.trim());
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_plain_command() {
        assert_eq!(Settings::new("t.wav").command_line(), "aim process t.wav");
        let mut s = Settings::new("t.wav");
        s.autofocus = Autofocus::Off;
        s.cancel = Cancel::Ce;
        assert_eq!(
            s.command_line(),
            "aim process t.wav --cancel ce --no-autofocus"
        );
        assert!(Settings::new("a.NPY").is_image());
    }
}
