//! `aim demo`: simulate the built-in scene (the paper's rectangle at 0.40 m), image it, write a PNG,
//! print the similarity and each stage's time. Nothing to set up.
use crate::app::process::{outline_line, process};
use crate::app::trace::{load_scene, write_trace_from};
use crate::cli::demo::DemoArgs;
use crate::cli::process::ProcessArgs;

/// Runs the demo.
pub fn run(a: &DemoArgs) -> Result<(), String> {
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let scene = match &a.scene {
        Some(p) => load_scene(p)?,
        None => aim_sim::default_scene(),
    };
    let wav = a.out.join("aim-demo.wav");
    let t = std::time::Instant::now();
    let inputs: Vec<&std::path::Path> = a.scene.iter().map(|p| p.as_path()).collect();
    write_trace_from(&scene, &wav, false, &inputs)?;
    let t_sim = t.elapsed().as_secs_f64() * 1e3;
    let png = a.out.join("aim-demo.png");
    let mut pa = ProcessArgs::defaults(wav.clone());
    pa.png = Some(png.clone());
    pa.report = Some(a.out.join("aim-demo.report.json"));
    pa.looks = a.looks.clone();
    pa.quiet = true;
    let p = process(&pa)?;
    println!("scene: {} (simulated in {:.0} ms)", scene.name, t_sim);
    if let Some(s) = p.report["truth"]["similarity"].as_f64() {
        println!(
            "similarity {:.3}  height error {:.3}  width error {:.3}  ratio error {:.3}",
            s,
            p.report["truth"]["height_error"].as_f64().unwrap_or(0.0),
            p.report["truth"]["width_error"].as_f64().unwrap_or(0.0),
            p.report["truth"]["ratio_error"].as_f64().unwrap_or(0.0)
        );
    }
    if let Some(line) = outline_line(&p.report["outline"]) {
        println!("{line}");
    }
    if let Some(t) = p.report["timings_ms"].as_object() {
        let parts: Vec<String> = t
            .iter()
            .map(|(k, v)| format!("{k} {:.1} ms", v.as_f64().unwrap_or(0.0)))
            .collect();
        println!("stages: {}", parts.join(", "));
        // With the start known the recording checks ran beside the chain: say what they took.
        let serial = t.get("check").and_then(|v| v.as_f64()).unwrap_or(0.0);
        if let Some(c) = p.report["recording"]["check_ms"].as_f64() {
            if c > serial + 0.05 {
                println!("recording checks: {c:.1} ms, beside the chain on another core");
            }
        }
    }
    println!("image: {}", png.display());
    for w in p.report["warnings"].as_array().into_iter().flatten() {
        println!("note: {}", w.as_str().unwrap_or_default());
    }
    Ok(())
}
