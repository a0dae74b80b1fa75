//! What the process itself measured of its run: its peak resident memory (the reports of
//! `aim process` and `aim bench`).

/// This process's peak resident memory so far, MiB (VmHWM of /proc/self/status; None off Linux).
pub fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}
