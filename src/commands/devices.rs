//! `aim devices`: the audio hosts and devices with the rates they support.
use crate::cli::capture::DevicesArgs;
use aim_audio::capture::devices::{format_listing, list_devices};

/// `aim devices`.
pub fn run(_a: &DevicesArgs) -> Result<(), String> {
    let hosts = list_devices();
    print!("{}", format_listing(&hosts));
    if hosts.iter().all(|h| h.devices.is_empty()) {
        eprintln!("no audio devices found: is a sound server running, or a sound card present?");
    }
    Ok(())
}
