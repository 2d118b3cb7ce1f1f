//! Memory figures of the running process from `/proc/self/status` (Linux), for the examples
//! that measure memory.

/// A `/proc/self/status` field in kB (0 where it cannot be read).
pub fn status_kb(field: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find_map(|l| {
                l.strip_prefix(field)?
                    .trim()
                    .strip_suffix("kB")?
                    .trim()
                    .parse()
                    .ok()
            })
        })
        .unwrap_or(0)
}
