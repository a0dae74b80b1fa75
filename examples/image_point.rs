//! Image a simulated point in a few lines: build a scene, render it, run the pipeline, measure.
use aim_dsp::metrics::point_score;
use aim_dsp::pipeline::{run, Config, LooksConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = aim_sim::parse_scene("name = \"point\"\n[[point]]\nx = 0.03\ny = 0.42\n")?;
    let sim = aim_sim::simulate(&scene)?;
    let mut cfg = Config::new(sim.acq.clone());
    cfg.looks = LooksConfig::new(1, 1); // full resolution: one look
    let out = run(&sim.samples, &cfg)?;
    let p = point_score(&out.image);
    println!(
        "peak at ({:.1}, {:.1}) cm, -3 dB widths {:.2} x {:.2} cm, PSLR {:.1} dB",
        p.peak_m[0] * 100.0,
        p.peak_m[1] * 100.0,
        p.width_x_m * 100.0,
        p.width_y_m * 100.0,
        p.pslr_db
    );
    Ok(())
}
