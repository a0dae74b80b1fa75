//! `aim bench` flags.
use std::path::PathBuf;

/// Flags of `aim bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Repetitions of each measurement.
    #[arg(long, default_value_t = 20)]
    pub runs: usize,
    /// Benchmark this recording (read with its sidecar, as `aim process` reads it) instead of the
    /// built-in 5 s swipe; the peers and the batch run on it too (not `--memory`, which makes
    /// its own recordings).
    #[arg(long, value_name = "WAV", conflicts_with = "memory")]
    pub trace: Option<PathBuf>,
    /// Working directory for the benchmark trace and outputs.
    #[arg(long, default_value = "out/bench")]
    pub dir: PathBuf,
    /// Speckle looks for the whole-process runs, as for `aim process`.
    #[arg(long, default_value_t = crate::cli::process::default_looks())]
    pub looks: String,
    /// Also run the numpy peers (scripts/peers/*.py) in alternation with aim and print the ratios.
    #[arg(long)]
    pub peers: bool,
    /// Where the peer scripts are.
    #[arg(long, default_value = "scripts/peers")]
    pub peers_dir: PathBuf,
    /// Python interpreter for the peers.
    #[arg(long, default_value = "python3")]
    pub python: String,
    /// Also time a batch of this many traces (`aim process ... --out-dir`), in parallel against
    /// one thread (RAYON_NUM_THREADS=1), and print the throughput ratio (0 = skip).
    #[arg(long, default_value_t = 0)]
    pub batch: usize,
    /// Another `aim` binary (e.g. a build of an earlier commit) whose `aim process` runs in
    /// alternation with this one's, for a before/after table of the whole process and each stage.
    #[arg(long)]
    pub baseline: Option<PathBuf>,
    /// Also time the two-mic run (`aim process ... --height-npy`: the height map from channels 0
    /// and 1) in alternation with the one-channel run, and print their ratio (issue 27's bar:
    /// at most 2x).
    #[arg(long)]
    pub height: bool,
    /// Peak resident memory of `aim process` (whole) and `aim process --stream` on recordings
    /// of the 5 s swipe after a lead-in of noise, lasting these minutes (e.g. `--memory 1,10`).
    #[arg(long, value_delimiter = ',', value_name = "MINUTES")]
    pub memory: Vec<f64>,
    /// Extra flags passed to every `aim process` child (after `--`), e.g. `-- --no-cancel`.
    #[arg(last = true)]
    pub process_args: Vec<String>,
}
