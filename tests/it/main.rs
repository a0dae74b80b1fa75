//! The one integration-test harness of `aim` (ripgrep style): imaging against independent
//! references, the CLI end to end, and bad input.
mod ambient;
mod bad_input;
mod batch;
mod calibrate_response;
mod cli;
mod eval;
mod focus;
mod gaps;
mod height;
mod imaging;
mod interference;
mod motion;
mod phone;
#[path = "../common/pulse.rs"]
mod pulse;
mod real_data;
mod room_auto;
mod stream;
mod two_mic_loopback;
mod util;
