//! The sidecar (JSON beside a trace), read from a file as `aim process` reads it (bounded text
//! read, serde), then its acquisition validated.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    thread_local! {
        static DIR: std::path::PathBuf = {
            let d = std::env::temp_dir().join(format!("aim-cargo-fuzz-sidecar-{}", std::process::id()));
            std::fs::create_dir_all(&d).expect("scratch folder");
            d
        };
    }
    DIR.with(|d| {
        let trace = d.join("t.wav");
        std::fs::write(d.join("t.json"), data).expect("scratch write");
        if let Ok(Some(s)) = aim_audio::Sidecar::load_for(&trace) {
            let _ = s.acquisition.validate();
        }
    });
});
