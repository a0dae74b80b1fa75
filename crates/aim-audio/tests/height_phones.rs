//! The height stage on real stereo phone recordings (`fixtures/phones/`: each phone's two mics
//! hearing its own loudspeaker play a slow sweep, with the hand and the room; no object, no chirp
//! train). Read as a swipe with the default acquisition, the pair must give no height: "no
//! coherent scatterers", not an invented surface.
use aim_audio::wav::read_wav;
use aim_dsp::fft::Fft;
use aim_dsp::geometry::{Acquisition, Window};
use aim_dsp::height::{from_recordings, HeightConfig};
use std::path::Path;

#[test]
fn phone_recordings_without_an_object_give_no_coherent_scatterers() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/phones");
    for name in [
        "s4_mic_onhand.wav",
        "s5_mic_onhand.wav",
        "nexus6p_mic_onhand.wav",
    ] {
        let wav = read_wav(&dir.join(name)).unwrap();
        assert_eq!(wav.channels.len(), 2, "{name}");
        // 38 chirp periods of 100 ms fit the 4 s recording after 0.05 s.
        let acq = Acquisition {
            n_chirps: 38,
            ..Acquisition::default()
        };
        let w = Window::default_for(acq.range_m);
        let map = from_recordings(
            &wav.channels[0],
            &wav.channels[1],
            [[0.0, 0.0, 0.0], [0.0, 0.0, 0.14]],
            &acq,
            0.05,
            &w,
            &HeightConfig::default(),
            &mut Fft::new(),
        )
        .unwrap();
        assert!(
            map.confident == 0
                && map
                    .warnings
                    .iter()
                    .any(|w| w.contains("no coherent scatterers")),
            "{name}: {} confident pixels, {:?}",
            map.confident,
            map.warnings
        );
    }
}
