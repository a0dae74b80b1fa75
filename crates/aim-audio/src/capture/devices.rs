//! Audio hosts and devices through cpal 0.18: listing them with their supported rates, and choosing
//! one by id (`alsa:default`), by bare id (`default`, `hw:1,0`) or by (part of) its name.
//!
//! A phone tethered as a USB audio device shows up here like any sound card and is chosen the same way.
use cpal::traits::{DeviceTrait, HostTrait};
use cpal::{Device, Host, HostId, SupportedStreamConfigRange};
use std::fmt;

/// Rates tried, in order of preference, when a device's range has to be turned into a list.
pub const STANDARD_RATES: [u32; 8] = [
    48_000, 44_100, 96_000, 88_200, 32_000, 22_050, 16_000, 8_000,
];

/// A capture-side error with one line a user can act on.
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureError(pub String);

impl fmt::Display for CaptureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CaptureError {}

impl From<crate::wav::AudioError> for CaptureError {
    fn from(e: crate::wav::AudioError) -> Self {
        CaptureError(e.0)
    }
}

#[cfg(target_os = "linux")]
thread_local! {
    static ALSA_LOG: std::cell::OnceCell<Option<std::rc::Rc<std::cell::RefCell<alsa::Output>>>> =
        const { std::cell::OnceCell::new() };
}

/// Routes alsa-lib's messages on this thread into a buffer instead of stderr (once per thread),
/// so a missing server gives one clear line, not a page of `ALSA lib ...`.
pub fn quiet_alsa() {
    #[cfg(target_os = "linux")]
    ALSA_LOG.with(|c| {
        c.get_or_init(|| alsa::Output::local_error_handler().ok());
    });
}

/// The last message alsa-lib gave on this thread since [`quiet_alsa`], if any.
pub fn alsa_last_message() -> Option<String> {
    #[cfg(target_os = "linux")]
    {
        ALSA_LOG.with(|c| {
            let out = c.get()?.as_ref()?;
            let text = out.borrow().to_string();
            text.lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .map(|l| l.trim().to_string())
        })
    }
    #[cfg(not(target_os = "linux"))]
    None
}

/// A cpal error as a clause: its message without the final full stop.
pub fn clean(e: &cpal::Error) -> String {
    e.to_string().trim_end().trim_end_matches('.').to_string()
}

/// A hint appended to device errors: what alsa-lib said, and where to look.
pub fn hint() -> String {
    let alsa = alsa_last_message()
        .map(|m| format!("; ALSA: {m}"))
        .unwrap_or_default();
    format!("{alsa}; is a sound server running? (`aim devices` lists what there is)")
}

/// Input or output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Recording (microphone).
    Input,
    /// Playback (speaker).
    Output,
}

impl Direction {
    fn word(self) -> &'static str {
        match self {
            Direction::Input => "input",
            Direction::Output => "output",
        }
    }
}

/// What one direction of a device supports.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Support {
    /// Channel counts offered.
    pub channels: Vec<u16>,
    /// Standard rates (from [`STANDARD_RATES`]) inside at least one supported range, Hz.
    pub rates: Vec<u32>,
    /// The full rate span over all ranges, Hz (min, max).
    pub rate_span: Option<(u32, u32)>,
    /// Sample formats offered, as cpal names them (f32, i16, ...).
    pub formats: Vec<String>,
}

impl Support {
    fn from_ranges(ranges: &[SupportedStreamConfigRange]) -> Support {
        let mut s = Support::default();
        for r in ranges {
            if !s.channels.contains(&r.channels()) {
                s.channels.push(r.channels());
            }
            let f = r.sample_format().to_string();
            if !s.formats.contains(&f) {
                s.formats.push(f);
            }
            let (lo, hi) = (r.min_sample_rate(), r.max_sample_rate());
            s.rate_span = Some(match s.rate_span {
                None => (lo, hi),
                Some((a, b)) => (a.min(lo), b.max(hi)),
            });
        }
        s.channels.sort_unstable();
        s.rates = STANDARD_RATES
            .iter()
            .copied()
            .filter(|&f| ranges.iter().any(|r| r.contains_rate(f)))
            .collect();
        s.rates.sort_unstable();
        s
    }

    /// True when the direction is supported at all.
    pub fn is_some(&self) -> bool {
        !self.channels.is_empty()
    }
}

/// One device as listed by `aim devices`.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceInfo {
    /// Full id, `host:device` (parseable back by [`find_device`]).
    pub id: String,
    /// Human-readable name.
    pub name: String,
    /// What it can record.
    pub input: Support,
    /// What it can play.
    pub output: Support,
    /// This host's default input device.
    pub default_input: bool,
    /// This host's default output device.
    pub default_output: bool,
}

/// One host (ALSA, JACK, ...) and its devices.
#[derive(Debug, Clone, PartialEq)]
pub struct HostInfo {
    /// Host name as cpal gives it.
    pub name: String,
    /// Its devices; empty when the host has none.
    pub devices: Vec<DeviceInfo>,
    /// Why the host could not be listed, if it could not.
    pub error: Option<String>,
}

/// The id string (`host:device`) of a device, or a placeholder when the backend cannot say.
pub fn device_id(d: &Device) -> String {
    d.id().map(|i| i.to_string()).unwrap_or_else(|_| "?".into())
}

/// The human-readable name of a device.
pub fn device_name(d: &Device) -> String {
    d.description()
        .map(|x| x.name().to_string())
        .unwrap_or_else(|_| d.to_string())
}

/// Devices not probed for formats: ALSA's JACK plugin contacts the JACK server, and libjack
/// prints a page to stderr when there is none (use cpal's JACK host for JACK instead).
fn skip_probe(d: &Device) -> bool {
    d.id()
        .is_ok_and(|i| i.host().name() == "ALSA" && i.id() == "jack")
}

fn host_devices(host: &Host) -> Result<Vec<Device>, CaptureError> {
    host.devices()
        .map(|it| it.collect())
        .map_err(|e| CaptureError(format!("cannot list {} devices: {e}", host.id().name())))
}

/// Lists every available host with its devices, default markers and supported rates.
pub fn list_devices() -> Vec<HostInfo> {
    quiet_alsa();
    let mut out = Vec::new();
    for hid in cpal::available_hosts() {
        let mut info = HostInfo {
            name: hid.name().to_string(),
            devices: Vec::new(),
            error: None,
        };
        let host = match cpal::host_from_id(hid) {
            Ok(h) => h,
            Err(e) => {
                info.error = Some(e.to_string());
                out.push(info);
                continue;
            }
        };
        let din = host.default_input_device().map(|d| device_id(&d));
        let dout = host.default_output_device().map(|d| device_id(&d));
        match host_devices(&host) {
            Ok(devs) => {
                for d in devs.into_iter().filter(|d| !skip_probe(d)) {
                    let input: Vec<_> = d
                        .supported_input_configs()
                        .map(|i| i.collect())
                        .unwrap_or_default();
                    let output: Vec<_> = d
                        .supported_output_configs()
                        .map(|i| i.collect())
                        .unwrap_or_default();
                    let id = device_id(&d);
                    info.devices.push(DeviceInfo {
                        name: device_name(&d),
                        input: Support::from_ranges(&input),
                        output: Support::from_ranges(&output),
                        default_input: din.as_deref() == Some(id.as_str()),
                        default_output: dout.as_deref() == Some(id.as_str()),
                        id,
                    });
                }
            }
            Err(e) => info.error = Some(e.0),
        }
        out.push(info);
    }
    out
}

fn supports(d: &Device, dir: Direction) -> bool {
    if skip_probe(d) {
        return false;
    }
    match dir {
        Direction::Input => d.supports_input(),
        Direction::Output => d.supports_output(),
    }
}

fn default_for(host: &Host, dir: Direction) -> Option<Device> {
    match dir {
        Direction::Input => host.default_input_device(),
        Direction::Output => host.default_output_device(),
    }
}

fn no_default(dir: Direction) -> CaptureError {
    CaptureError(format!("no default {} device{}", dir.word(), hint()))
}

/// Finds a device for `dir`: `None` or `"default"` gives the default host's default device;
/// otherwise a full id (`alsa:hw:1,0`), a bare id (`hw:1,0`), an exact name, or a unique
/// case-insensitive part of a name. Errors say what was looked for and what exists.
pub fn find_device(spec: Option<&str>, dir: Direction) -> Result<(Host, Device), CaptureError> {
    quiet_alsa();
    let spec = spec.map(str::trim).filter(|s| !s.is_empty());
    let Some(spec) = spec.filter(|s| *s != "default") else {
        let host = cpal::default_host();
        let d = default_for(&host, dir).ok_or_else(|| no_default(dir))?;
        return Ok((host, d));
    };
    // A full "host:device" id.
    if let Ok(id) = spec.parse::<cpal::DeviceId>() {
        if let Ok(host) = cpal::host_from_id(id.host()) {
            if let Some(d) = host.device_by_id(&id) {
                if !supports(&d, dir) {
                    return Err(CaptureError(format!(
                        "device {spec} cannot do {}",
                        dir.word()
                    )));
                }
                return Ok((host, d));
            }
        }
    }
    let hosts: Vec<HostId> = cpal::available_hosts();
    let mut candidates: Vec<(HostId, Device, String, String)> = Vec::new();
    for hid in hosts {
        let Ok(host) = cpal::host_from_id(hid) else {
            continue;
        };
        let Ok(devs) = host_devices(&host) else {
            continue;
        };
        for d in devs {
            let id = device_id(&d);
            let bare = d.id().map(|i| i.id().to_string()).unwrap_or_default();
            let name = device_name(&d);
            if bare == spec || id == spec || name == spec {
                if !supports(&d, dir) {
                    return Err(CaptureError(format!(
                        "device {id} ({name}) cannot do {}",
                        dir.word()
                    )));
                }
                let host = cpal::host_from_id(hid).map_err(|e| CaptureError(e.to_string()))?;
                return Ok((host, d));
            }
            candidates.push((hid, d, id, name));
        }
    }
    let needle = spec.to_lowercase();
    let mut hits: Vec<_> = candidates
        .into_iter()
        .filter(|(_, d, id, name)| {
            (name.to_lowercase().contains(&needle) || id.to_lowercase().contains(&needle))
                && supports(d, dir)
        })
        .collect();
    match hits.len() {
        0 => Err(CaptureError(format!(
            "no {} device matches \"{spec}\" (`aim devices` lists the ids and names)",
            dir.word()
        ))),
        1 => {
            let (hid, d, _, _) = hits.remove(0);
            let host = cpal::host_from_id(hid).map_err(|e| CaptureError(e.to_string()))?;
            Ok((host, d))
        }
        n => {
            let ids: Vec<String> = hits.iter().take(6).map(|h| h.2.clone()).collect();
            Err(CaptureError(format!(
                "\"{spec}\" matches {n} {} devices ({}{}): give a full id",
                dir.word(),
                ids.join(", "),
                if n > 6 { ", ..." } else { "" }
            )))
        }
    }
}

/// Channel counts as runs: 1/2/4-8.
fn runs(v: &[u16]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j + 1 < v.len() && v[j + 1] == v[j] + 1 {
            j += 1;
        }
        if j > i + 1 {
            out.push(format!("{}-{}", v[i], v[j]));
        } else {
            out.extend(v[i..=j].iter().map(|c| c.to_string()));
        }
        i = j + 1;
    }
    out.join("/")
}

/// Formats the listing as `aim devices` prints it.
pub fn format_listing(hosts: &[HostInfo]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    if hosts.is_empty() {
        s.push_str("no audio hosts available\n");
    }
    let rates = |x: &Support| -> String {
        let mut r: Vec<String> = x.rates.iter().map(|f| f.to_string()).collect();
        if let Some((lo, hi)) = x.rate_span {
            if r.is_empty() || lo != hi {
                r.push(format!("(range {lo}-{hi})"));
            }
        }
        format!(
            "{} Hz, {} ch, {}",
            r.join(" "),
            runs(&x.channels),
            x.formats.join("/")
        )
    };
    for h in hosts {
        let _ = writeln!(s, "host {}", h.name);
        if let Some(e) = &h.error {
            let _ = writeln!(s, "  (cannot list: {e})");
        }
        if h.devices.is_empty() && h.error.is_none() {
            let _ = writeln!(s, "  (no devices)");
        }
        for d in &h.devices {
            let mut marks = Vec::new();
            if d.default_input {
                marks.push("default input");
            }
            if d.default_output {
                marks.push("default output");
            }
            let marks = if marks.is_empty() {
                String::new()
            } else {
                format!("  [{}]", marks.join(", "))
            };
            let _ = writeln!(s, "  {}  \"{}\"{marks}", d.id, d.name);
            if d.input.is_some() {
                let _ = writeln!(s, "      input:  {}", rates(&d.input));
            }
            if d.output.is_some() {
                let _ = writeln!(s, "      output: {}", rates(&d.output));
            }
        }
    }
    s
}
