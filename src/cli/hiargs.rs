//! ripgrep's low-args/high-args split for `aim process`: clap parses the flags into
//! [`ProcessArgs`] (low args), and [`config`] turns them, with the acquisition, into the library's
//! [`Config`] (high args), checking that no two flags contradict each other. Every default lives in
//! `Config` (and `FocusConfig`): the clap defaults (`crate::cli::process`) are read from there.
use crate::cli::process::{
    parse_grid, parse_looks, AutofocusArg, CancelArg, DechirpArg, FocusArg, FormerArg, ProcessArgs,
};
use aim_dsp::autofocus::AutofocusMethod;
use aim_dsp::cancel::CancelMethod;
use aim_dsp::dechirp::DechirpMode;
use aim_dsp::focus::{FocusConfig, FocusMethod};
use aim_dsp::geometry::Acquisition;
use aim_dsp::pipeline::{Config, Former};
use aim_dsp::response::Response;

/// Flags that say opposite things, as one error naming every pair given.
fn contradictions(a: &ProcessArgs) -> Result<(), String> {
    let mut bad = Vec::new();
    if a.no_cancel && a.cancel.is_some() {
        bad.push("--no-cancel with --cancel");
    }
    if a.no_autofocus && a.autofocus.is_some() {
        bad.push("--no-autofocus with --autofocus");
    }
    if a.rma_midpoint && a.former == FormerArg::Bp {
        bad.push("--rma-midpoint with --former bp");
    }
    if bad.is_empty() {
        Ok(())
    } else {
        Err(format!("contradictory flags: {}", bad.join(", ")))
    }
}

/// The pipeline's configuration for these flags and acquisition (the direct-path recording and
/// the response, which need files read, are set by the caller: see [`focus_config`]).
pub fn config(a: &ProcessArgs, acq: Acquisition) -> Result<Config, String> {
    contradictions(a)?;
    let mut cfg = Config::new(acq);
    if let Some(w) = &a.window {
        if w.len() != 4 {
            return Err(format!(
                "--window takes x0,x1,y0,y1 in m, 4 values (got {})",
                w.len()
            ));
        }
        cfg.window.x_m = [w[0], w[1]];
        cfg.window.y_m = [w[2], w[3]];
    }
    if let Some(g) = &a.grid {
        let (c, r) = parse_grid(g)?;
        cfg.window.cols = c;
        cfg.window.rows = r;
    }
    crate::cli::limits::check_window(&cfg.window, &cfg.acq)?;
    cfg.window.validate().map_err(|e| e.to_string())?;
    (cfg.looks.sub_bands, cfg.looks.sub_apertures) = parse_looks(&a.looks)?;
    if let Some(m) = a.denoise {
        cfg.denoise.method = m;
    }
    cfg.former.method = match a.former {
        // Config::new chose from the mic offset; the midpoint approximation is an RMA's.
        FormerArg::Auto if a.rma_midpoint => Former::Rma,
        FormerArg::Auto => cfg.former.method,
        FormerArg::Rma => Former::Rma,
        FormerArg::Bp => Former::Bp,
    };
    cfg.former.bistatic_exact = !a.rma_midpoint;
    if a.no_cancel {
        cfg.cancel.method = None;
    } else if let Some(c) = a.cancel {
        cfg.cancel.method = Some(match c {
            CancelArg::Sub => CancelMethod::Sub,
            CancelArg::Ce => CancelMethod::Ce,
            CancelArg::S1 => CancelMethod::S1,
            CancelArg::S1s2 => CancelMethod::S1S2,
        });
    }
    if let Some(amb) = a.ambient {
        cfg.ambient = amb;
    }
    cfg.dechirp = match a.dechirp {
        DechirpArg::Exact => DechirpMode::Exact,
        DechirpArg::Paper => DechirpMode::Paper,
    };
    if a.no_autofocus {
        cfg.autofocus = None;
    } else if let Some(m) = a.autofocus {
        cfg.set_autofocus(Some(match m {
            AutofocusArg::Pga => AutofocusMethod::Pga,
            AutofocusArg::Mpga => AutofocusMethod::Mpga,
            AutofocusArg::Entropy => AutofocusMethod::Entropy,
            AutofocusArg::MapDrift => AutofocusMethod::MapDrift,
            AutofocusArg::MpgaEntropy => AutofocusMethod::MpgaEntropy,
        }));
    }
    if let Some(o) = cfg.autofocus.as_mut() {
        o.quantisation = !a.no_quantisation_compensation;
        o.space_variant_bands = a.space_variant_bands as usize;
    }
    Ok(cfg)
}

/// The focus stage's configuration for a measured response, with `--focus`'s method.
pub fn focus_config(a: &ProcessArgs, response: Response) -> FocusConfig {
    let mut fc = FocusConfig::new(response);
    fc.method = match a.focus {
        FocusArg::Auto => FocusMethod::Auto,
        FocusArg::Lasso => FocusMethod::Lasso,
        FocusArg::Equalise => FocusMethod::Equalise,
        FocusArg::Clean => FocusMethod::Clean,
    };
    fc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::process::defaults;
    use aim_dsp::pipeline::LooksConfig;

    fn args(flags: &[&str]) -> ProcessArgs {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Wrap {
            #[command(flatten)]
            a: ProcessArgs,
        }
        // As the binary parses them: the comma form of --window split first.
        let all = ["process", "trace.wav"]
            .iter()
            .chain(flags)
            .map(|f| f.into());
        Wrap::try_parse_from(crate::cli::split_window(all))
            .unwrap()
            .a
    }

    fn cfg(flags: &[&str]) -> Result<Config, String> {
        config(&args(flags), Acquisition::default())
    }

    #[test]
    fn no_flags_give_the_library_defaults() {
        // Every field, the whole Config at once.
        assert_eq!(cfg(&[]).unwrap(), defaults());
        let fc = focus_config(&args(&[]), Response::flat());
        assert_eq!(fc, FocusConfig::new(Response::flat()));
    }

    /// `--former auto` (the default) keeps the library's choice from the mic offset: RMA for a
    /// monostatic device, back-projection for a pair; `--former rma` and `--rma-midpoint` force RMA.
    #[test]
    fn the_default_former_follows_the_mic_offset() {
        let pair = Acquisition {
            mic_offset_m: [0.30, 0.05],
            ..Acquisition::default()
        };
        let with = |flags: &[&str]| config(&args(flags), pair.clone()).unwrap().former;
        assert_eq!(cfg(&[]).unwrap().former.method, Former::Rma);
        assert_eq!(with(&[]).method, Former::Bp);
        assert_eq!(with(&["--former", "rma"]).method, Former::Rma);
        let mid = with(&["--rma-midpoint"]);
        assert_eq!((mid.method, mid.bistatic_exact), (Former::Rma, false));
    }

    #[test]
    fn each_flag_sets_its_field() {
        let af = |flags: &[&str]| cfg(flags).unwrap().autofocus;
        let c = cfg(&["--window", "-0.1,0.1,0.3,0.5", "--grid", "21x31"]).unwrap();
        assert_eq!((c.window.x_m, c.window.y_m), ([-0.1, 0.1], [0.3, 0.5]));
        assert_eq!((c.window.cols, c.window.rows), (21, 31));
        let c = cfg(&["--looks", "2x1"]).unwrap();
        assert_eq!((c.looks.sub_bands, c.looks.sub_apertures), (2, 1));
        assert_eq!(c.looks.overlap, defaults().looks.overlap);
        assert_eq!(
            cfg(&["--looks", "4"]).unwrap().looks,
            LooksConfig::new(4, 1)
        );
        assert_eq!(cfg(&["--former", "bp"]).unwrap().former.method, Former::Bp);
        assert!(!cfg(&["--rma-midpoint"]).unwrap().former.bistatic_exact);
        assert_eq!(cfg(&["--no-cancel"]).unwrap().cancel.method, None);
        for (flag, m) in [
            ("sub", CancelMethod::Sub),
            ("ce", CancelMethod::Ce),
            ("s1", CancelMethod::S1),
            ("s1s2", CancelMethod::S1S2),
        ] {
            assert_eq!(cfg(&["--cancel", flag]).unwrap().cancel.method, Some(m));
        }
        assert_eq!(af(&["--no-autofocus"]), None);
        assert_eq!(
            af(&["--autofocus", "pga"]).unwrap().method,
            AutofocusMethod::Pga
        );
        assert_eq!(
            af(&["--autofocus", "mpga"]).unwrap().method,
            AutofocusMethod::Mpga
        );
        for (flag, m) in [
            ("entropy", AutofocusMethod::Entropy),
            ("map-drift", AutofocusMethod::MapDrift),
            ("mpga-entropy", AutofocusMethod::MpgaEntropy),
        ] {
            assert_eq!(af(&["--autofocus", flag]).unwrap().method, m);
        }
        let sv = af(&["--space-variant-bands", "0"]).unwrap();
        assert_eq!(sv.space_variant_bands, 0);
        let d = cfg(&["--dechirp", "paper"]).unwrap();
        assert_eq!(d.dechirp, DechirpMode::Paper);
        assert!(
            !af(&["--no-quantisation-compensation"])
                .unwrap()
                .quantisation
        );
        for (flag, m) in [
            ("lasso", FocusMethod::Lasso),
            ("equalise", FocusMethod::Equalise),
            ("clean", FocusMethod::Clean),
            ("auto", FocusMethod::Auto),
        ] {
            assert_eq!(
                focus_config(&args(&["--focus", flag]), Response::flat()).method,
                m
            );
        }
    }

    #[test]
    fn contradictory_flags_give_one_error_naming_them() {
        for (flags, name) in [
            (
                &["--no-cancel", "--cancel", "ce"][..],
                "--no-cancel with --cancel",
            ),
            (
                &["--no-autofocus", "--autofocus", "pga"][..],
                "--no-autofocus with --autofocus",
            ),
            (
                &["--rma-midpoint", "--former", "bp"][..],
                "--rma-midpoint with --former bp",
            ),
        ] {
            let e = cfg(flags).unwrap_err();
            assert!(
                e.starts_with("contradictory flags: ") && e.contains(name),
                "{e}"
            );
            assert_eq!(e.lines().count(), 1);
        }
        let e = cfg(&[
            "--no-cancel",
            "--cancel",
            "ce",
            "--no-autofocus",
            "--autofocus",
            "pga",
        ])
        .unwrap_err();
        assert!(e.contains("--cancel") && e.contains("--autofocus"), "{e}");
        assert_eq!(e.lines().count(), 1);
    }

    #[test]
    fn bad_values_are_errors_not_panics() {
        assert!(cfg(&["--looks", "0"]).is_err());
        assert!(cfg(&["--grid", "ax3"]).is_err());
        assert!(cfg(&["--window", "0.1,-0.1,0.3,0.5"]).is_err());
    }

    #[test]
    fn ambient_levers_are_set_one_by_one_or_all() {
        assert!(!cfg(&[]).unwrap().ambient.any(), "off by default");
        let a = cfg(&["--ambient", "weight, tones"]).unwrap().ambient;
        assert!(a.weight && a.tones && !a.whiten && !a.excise);
        let all = cfg(&["--ambient", "all"]).unwrap().ambient;
        assert_eq!(all, aim_dsp::ambient::AmbientConfig::all());
        assert!(!cfg(&["--ambient", "none"]).unwrap().ambient.any());
        let e = aim_dsp::ambient::AmbientConfig::parse("weigth").unwrap_err();
        assert!(e.contains("unknown lever 'weigth'"), "{e}");
    }
}
