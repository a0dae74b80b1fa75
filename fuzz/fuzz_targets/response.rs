//! The response CSV parser (`--response`), and the curve it gives evaluated over the band.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(t) = std::str::from_utf8(data) {
        if let Ok(r) = aim_dsp::response::Response::parse_csv(t) {
            let _ = r.median_db(10e3, 22e3);
            let _ = r.spread_db(10e3, 22e3);
        }
    }
});
