//! The scene TOML parser and its limits; a scene that passes is rendered, so a hole in the limits
//! shows as a timeout or an out-of-memory here.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(t) = std::str::from_utf8(data) {
        if let Ok(s) = aim_sim::parse_scene(t) {
            if let Ok(sim) = aim_sim::simulate(&s) {
                assert!(sim.samples.iter().all(|v| v.is_finite()));
            }
        }
    }
});
