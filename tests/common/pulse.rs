//! PulseAudio modules for the loopback tests of both test binaries (tests/it, tests/hostile):
//! one loader and one guard, included by `#[path]` since test binaries share no crate.
use std::process::Command;

/// `pactl load-module ARGS`: the module's index, or pactl's own words.
pub fn pactl_load(args: &[&str]) -> Result<String, String> {
    let o = Command::new("pactl")
        .arg("load-module")
        .args(args)
        .output()
        .map_err(|e| format!("pactl: {e}"))?;
    if !o.status.success() {
        return Err(format!(
            "pactl load-module {}: {}",
            args[0],
            String::from_utf8_lossy(&o.stderr).trim()
        ));
    }
    Ok(String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// Pulse modules a test loaded, unloaded (last first) when dropped or asked to.
pub struct PulseModules(pub Vec<String>);

impl PulseModules {
    /// Unload every module now, last loaded first (a source before the sink it feeds).
    pub fn unload(&mut self) {
        while let Some(m) = self.0.pop() {
            let _ = Command::new("pactl").args(["unload-module", &m]).status();
        }
    }
}

impl Drop for PulseModules {
    fn drop(&mut self) {
        self.unload();
    }
}
