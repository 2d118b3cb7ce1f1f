//! What `duplo-batch inspect` shows about a recording — the facts of `ros2 bag info` and
//! `mcap info` — as a serializable value (the `--json` contract, documented in README.md
//! under `## inspect`) and as text.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use super::Recording;

/// One topic (channel) line.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TopicReport {
    pub topic: String,
    #[serde(rename = "type")]
    pub message_type: String,
    /// Message encoding: `cdr`, `ros1`, ...
    pub encoding: String,
    /// Definition encoding: `ros2msg`, `ros2idl`, `ros1msg`, or `null` when the file has none.
    pub schema_encoding: Option<String>,
    pub count: u64,
    pub first_ns: Option<i64>,
    pub last_ns: Option<i64>,
    /// Messages per second between first and last message; `null` below two messages.
    pub frequency_hz: Option<f64>,
}

/// One attachment line.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AttachmentReport {
    pub name: String,
    pub media_type: String,
    pub size_bytes: u64,
    pub log_time_ns: i64,
}

/// One metadata record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetadataReport {
    pub name: String,
    pub entries: BTreeMap<String, String>,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InspectReport {
    pub path: String,
    /// `mcap`, `rosbag2` or `rosbag1`.
    pub format: &'static str,
    /// `mcap`, `sqlite3` or `rosbag1`.
    pub storage: String,
    pub files: Vec<String>,
    pub size_bytes: u64,
    pub start_ns: Option<i64>,
    /// Log time of the last message (inclusive).
    pub end_ns: Option<i64>,
    pub duration_ns: Option<i64>,
    pub messages: u64,
    /// Compressions met (chunk compression, rosbag2 file compression); `none` for uncompressed.
    pub compression: Vec<String>,
    pub chunks: u64,
    pub library: String,
    pub profile: String,
    pub topics: Vec<TopicReport>,
    pub attachments: Vec<AttachmentReport>,
    pub metadata: Vec<MetadataReport>,
    pub warnings: Vec<String>,
}

fn frequency_hz(count: u64, first: Option<i64>, last: Option<i64>) -> Option<f64> {
    let (first, last) = (first?, last?);
    (count > 1 && last > first).then(|| (count - 1) as f64 / ((last - first) as f64 * 1e-9))
}

impl InspectReport {
    /// The report of an open recording (from what opening learnt; no message is read).
    pub fn of(rec: &Recording) -> Self {
        let info = rec.info();
        let topics = rec
            .channels()
            .iter()
            .map(|c| TopicReport {
                topic: c.topic.clone(),
                message_type: c.message_type.clone(),
                encoding: c.message_encoding.clone(),
                schema_encoding: c.schema.as_ref().map(|s| s.encoding.clone()),
                count: c.message_count,
                first_ns: c.first_log_time_ns,
                last_ns: c.last_log_time_ns,
                frequency_hz: frequency_hz(
                    c.message_count,
                    c.first_log_time_ns,
                    c.last_log_time_ns,
                ),
            })
            .collect();
        let (start_ns, end_ns) = (rec.start_ns(), rec.end_ns());
        InspectReport {
            path: rec.path().display().to_string(),
            format: rec.format().name(),
            storage: info.storage.clone(),
            files: info.files.iter().map(|f| f.display().to_string()).collect(),
            size_bytes: info.size_bytes,
            start_ns,
            end_ns,
            duration_ns: start_ns.zip(end_ns).map(|(s, e)| e - s),
            messages: rec.message_count(),
            compression: info
                .compression
                .iter()
                .map(|c| {
                    if c.is_empty() {
                        "none".to_string()
                    } else {
                        c.clone()
                    }
                })
                .collect(),
            chunks: info.chunk_count,
            library: info.library.clone(),
            profile: info.profile.clone(),
            topics,
            attachments: rec
                .attachments()
                .iter()
                .map(|a| AttachmentReport {
                    name: a.name.clone(),
                    media_type: a.media_type.clone(),
                    size_bytes: a.data.len() as u64,
                    log_time_ns: a.log_time_ns,
                })
                .collect(),
            metadata: rec
                .metadata()
                .iter()
                .map(|m| MetadataReport {
                    name: m.name.clone(),
                    entries: m.entries.clone(),
                })
                .collect(),
            warnings: rec
                .warnings()
                .as_slice()
                .iter()
                .map(|w| w.message.clone())
                .collect(),
        }
    }

    /// The report as aligned text, one fact per line.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let mut line = |k: &str, v: String| {
            let _ = writeln!(s, "{:<13} {v}", format!("{k}:"));
        };
        line("Files", self.files.join(", "));
        line(
            "Format",
            format!("{} (storage {})", self.format, self.storage),
        );
        if !self.library.is_empty() || !self.profile.is_empty() {
            line(
                "Writer",
                format!("library {:?}, profile {:?}", self.library, self.profile),
            );
        }
        line(
            "Size",
            format!(
                "{} ({} bytes)",
                human_bytes(self.size_bytes),
                self.size_bytes
            ),
        );
        line(
            "Duration",
            self.duration_ns
                .map_or("-".into(), |d| format!("{:.9} s", d as f64 * 1e-9)),
        );
        line("Start", self.start_ns.map_or("-".into(), stamp));
        line("End", self.end_ns.map_or("-".into(), stamp));
        line("Messages", self.messages.to_string());
        line(
            "Compression",
            if self.compression.is_empty() {
                "none".into()
            } else {
                self.compression.join(", ")
            },
        );
        line("Chunks", self.chunks.to_string());
        self.topics_text(&mut s);
        let _ = writeln!(s, "Attachments:  {}", self.attachments.len());
        for a in &self.attachments {
            let _ = writeln!(
                s,
                "  {}  {}  {} bytes  at {}",
                a.name,
                a.media_type,
                a.size_bytes,
                stamp(a.log_time_ns)
            );
        }
        let _ = writeln!(s, "Metadata:     {}", self.metadata.len());
        for m in &self.metadata {
            let entries: Vec<String> = m.entries.iter().map(|(k, v)| format!("{k}={v}")).collect();
            let _ = writeln!(s, "  {}: {}", m.name, entries.join(", "));
        }
        s
    }

    fn topics_text(&self, s: &mut String) {
        let _ = writeln!(s, "Topics:       {}", self.topics.len());
        let tw = self.topics.iter().map(|t| t.topic.len()).max().unwrap_or(0);
        let yw = self
            .topics
            .iter()
            .map(|t| t.message_type.len())
            .max()
            .unwrap_or(0);
        for t in &self.topics {
            let hz = t.frequency_hz.map_or("-".into(), |f| format!("{f:.2} Hz"));
            let schema = t.schema_encoding.as_deref().unwrap_or("no definition");
            let _ = writeln!(
                s,
                "  {:<tw$}  {:<yw$}  {:>8} msgs  {:>12}  {} / {}",
                t.topic, t.message_type, t.count, hz, t.encoding, schema
            );
        }
    }
}

fn human_bytes(n: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = n as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// `YYYY-MM-DD hh:mm:ss.nnnnnnnnn UTC (N ns)`.
pub fn stamp(ns: i64) -> String {
    let secs = ns.div_euclid(1_000_000_000);
    let nanos = ns.rem_euclid(1_000_000_000);
    let (days, tod) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let (y, m, d) = civil_from_days(days);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}.{nanos:09} UTC ({ns} ns)",
        tod / 3600,
        tod / 60 % 60,
        tod % 60
    )
}

/// Days since 1970-01-01 to (year, month, day) in the proleptic Gregorian calendar
/// (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_are_utc_calendar_dates() {
        assert_eq!(stamp(0), "1970-01-01 00:00:00.000000000 UTC (0 ns)");
        assert_eq!(
            stamp(1_586_406_456_763_032_325),
            "2020-04-09 04:27:36.763032325 UTC (1586406456763032325 ns)"
        );
        assert_eq!(stamp(-1), "1969-12-31 23:59:59.999999999 UTC (-1 ns)");
    }

    #[test]
    fn frequency_needs_two_messages() {
        assert_eq!(frequency_hz(1, Some(0), Some(0)), None);
        assert_eq!(frequency_hz(11, Some(0), Some(1_000_000_000)), Some(10.0));
    }

    #[test]
    fn sizes_read_as_humans_write_them() {
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(1536), "1.5 KiB");
    }
}
