//! `process` on arbitrary bytes: the WAV reader, then the imaging chain (sync, cancellation,
//! dechirp, RMA) of aim-dsp on its first channel with 10 chirps from 0.05 s, as
//! `aim process FILE --chirps 10 --start-s 0.05 --looks 1` runs it.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(w) = aim_audio::wav::read_wav_bytes(data, std::path::Path::new("fuzz.wav")) else {
        return;
    };
    let Ok(rec) = w.channel(0) else {
        return;
    };
    let mut acq = aim_dsp::geometry::Acquisition {
        sample_rate: f64::from(w.sample_rate),
        n_chirps: 10,
        start_s: Some(0.05),
        ..Default::default()
    };
    acq.aperture_m = 0.05;
    if acq.validate().is_err() {
        return;
    }
    let mut cfg = aim_dsp::pipeline::Config::new(acq);
    cfg.looks = aim_dsp::pipeline::LooksConfig::new(1, 1);
    if let Ok(out) = aim_dsp::pipeline::run(rec, &cfg) {
        assert!(out.image.data.iter().all(|v| v.is_finite()));
    }
});
