//! `aim eval` flags.
use std::path::PathBuf;

/// Flags of `aim eval`.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    /// Suite: "paper", "quick" or a suite TOML file (docs/eval.md).
    #[arg(long, default_value = "quick")]
    pub suite: String,
    /// Output folder: eval.md, eval.csv, eval.json, montage.png (or pareto.md, pareto.png).
    #[arg(long, default_value = "out/eval")]
    pub out: PathBuf,
    /// Traces imaged at once [default: all cores].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Seeds 1..=K [default: the suite's].
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Accuracy against time: the suite (default quick) under every configuration (pareto.md,
    /// pareto.png).
    #[arg(long)]
    pub pareto: bool,
    /// With --pareto: timed runs of each trace and configuration (the least is reported: load only adds time).
    #[arg(long, default_value_t = 3)]
    pub runs: usize,
    /// Keep the simulated traces (WAV, sidecar, calibration) in OUT/traces.
    #[arg(long)]
    pub keep_traces: bool,
    /// Also image every trace with each of these `--denoise` methods (comma-separated) and write
    /// methods.md, a column per method beside the default; with `none` among them, the montage
    /// of the images before the denoise too (montage_before.png).
    #[arg(long, value_delimiter = ',', value_parser = crate::cli::process::parse_denoise)]
    pub methods: Vec<aim_dsp::denoise::DenoiseMethod>,
}
