//! The WAV reader (aim's own RIFF walker and decoders) on arbitrary bytes: Ok or Err, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(w) = aim_audio::wav::read_wav_bytes(data, std::path::Path::new("fuzz.wav")) {
        // Every decoded sample is finite and every channel as long as the first.
        for ch in &w.channels {
            assert_eq!(ch.len(), w.channels[0].len());
            assert!(ch.iter().all(|v| v.is_finite()));
        }
    }
});
