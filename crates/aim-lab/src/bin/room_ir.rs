//! The room model's impulse response and early arrivals, for `scripts/room/check_pra.py`.
//! Usage: cargo run --release -p aim-lab --bin room_ir -- size=4,5,2.7 device=2,1.5,1.2
//!   (rt60=0.5 | absorption=0.2) [mic=0.005,0] [fs=48000] [length=0.6] [seed=1] out=PREFIX
//! Writes PREFIX.ir.txt (one sample a line, speaker amplitude 1 at 1 m, as pyroomacoustics'
//! beta^k / r; no direct path) and PREFIX.early.txt (delay s, amplitude,
//! reflections of every image under `early_ms`, 20 ms).
use aim_dsp::geometry::Acquisition;
use aim_sim::room::{early_arrivals, impulse_response, resolve, RoomSpec};
use std::fmt::Write;

fn nums(v: &str) -> Vec<f64> {
    v.split(',').map(|x| x.parse().expect("a number")).collect()
}

fn main() {
    let mut spec = RoomSpec {
        size_m: [4.0, 5.0, 2.7],
        device_m: [2.0, 1.5, 1.2],
        rt60_s: None,
        absorption: None,
        early_ms: None,
        length_s: None,
        density_per_s: None,
    };
    let mut acq = Acquisition::default();
    let (mut seed, mut out) = (1u64, String::from("room"));
    for a in std::env::args().skip(1) {
        let (k, v) = a.split_once('=').expect("key=value");
        match k {
            "size" => spec.size_m = nums(v).try_into().expect("three sizes"),
            "device" => spec.device_m = nums(v).try_into().expect("three coordinates"),
            "rt60" => spec.rt60_s = Some(nums(v)[0]),
            "absorption" => spec.absorption = Some(nums(v)[0]),
            "length" => spec.length_s = Some(nums(v)[0]),
            "density" => spec.density_per_s = Some(nums(v)[0]),
            "mic" => acq.mic_offset_m = nums(v).try_into().expect("two offsets"),
            "fs" => acq.sample_rate = nums(v)[0],
            "c" => acq.sound_speed = nums(v)[0],
            "seed" => seed = v.parse().expect("a seed"),
            "out" => out = v.to_string(),
            _ => panic!("unknown key {k}"),
        }
    }
    // The acquisition's swipe is irrelevant to one response: a zero aperture passes the check.
    acq.aperture_m = 0.0;
    acq.range_m = 0.01;
    let room = resolve(&spec, &acq).unwrap_or_else(|e| panic!("{e}"));
    let a1 = 1.0;
    let h = impulse_response(&room, &acq, a1, seed);
    let mut s = String::new();
    for v in &h {
        writeln!(s, "{v:e}").unwrap();
    }
    std::fs::write(format!("{out}.ir.txt"), s).unwrap();
    let mut s = String::new();
    for (t, a, k) in early_arrivals(&room, &acq, a1) {
        writeln!(s, "{t:.9e} {a:.6e} {k}").unwrap();
    }
    std::fs::write(format!("{out}.early.txt"), s).unwrap();
    println!(
        "alpha {:.4} eyring {:.3} s sabine {:.3} s length {:.3} s",
        room.alpha,
        room.rt60_eyring(acq.sound_speed),
        room.rt60_sabine(acq.sound_speed),
        room.length_s
    );
}
