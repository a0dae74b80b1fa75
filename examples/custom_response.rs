//! Focus with your own speaker + microphone response: simulate a point seen through a response
//! with a notch, then image it without and with the Lasso focus built from that response.
//! A measured response comes the same way from `Response::parse_csv` (`freq_hz,gain_db` lines).
//! Usage: cargo run --release --example custom_response
use aim_dsp::focus::FocusConfig;
use aim_dsp::metrics::point_score;
use aim_dsp::pipeline::{run, Config};
use aim_dsp::response::Parametric;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A 12 dB notch at 16 kHz, 1.5 kHz wide, and a mild tilt (the paper's Figure 12 shape).
    let notch = Parametric::default();
    let scene = aim_sim::parse_scene(&format!(
        "name = \"point\"\n[[point]]\nx = 0.03\ny = 0.42\n[response]\ndip_depth_db = {}\n\
         dip_centre_hz = {}\ndip_width_hz = {}\ntilt_db_per_khz = {}\ntilt_ref_hz = {}\n",
        notch.dip_depth_db,
        notch.dip_centre_hz,
        notch.dip_width_hz,
        notch.tilt_db_per_khz,
        notch.tilt_ref_hz
    ))?;
    let sim = aim_sim::simulate(&scene)?;
    let mut cfg = Config::new(sim.acq.clone());
    cfg.looks = aim_dsp::pipeline::LooksConfig::new(1, 1);
    for focus in [
        None,
        Some(FocusConfig::new(notch.to_response(5e3, 25e3, 50.0)?)),
    ] {
        let label = if focus.is_some() { "focused" } else { "plain" };
        cfg.focus = focus;
        let p = point_score(&run(&sim.samples, &cfg)?.image);
        let (wx, wy) = (p.width_x_m * 100.0, p.width_y_m * 100.0);
        println!(
            "{label:8} -3 dB widths {wx:.2} x {wy:.2} cm, PSLR {:.1} dB",
            p.pslr_db
        );
    }
    Ok(())
}
