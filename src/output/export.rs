//! `export`: every selected topic of a recording to its own Parquet table.
//!
//! Channels on one topic share a table when their types map to the same Arrow fields (a ROS 1
//! bag records one connection per publisher). What cannot be exported is skipped with a
//! warning and the rest goes on: a channel without a usable definition (named with the log time
//! of its first message), a second, different type on a topic, a topic whose file name is taken
//! by another topic, a message type with a field called like an export column, and a topic none
//! of whose messages decode. A message that fails to decode is counted in its topic's
//! [`TopicExport::failed`] and warned about once per topic (the first one, with its log time).
//! A time range reaching outside the recording is warned about with the recording's range (and
//! a value that looks like seconds is named as such). [`export_with_progress`] reports the
//! messages read to a [`Progress`].

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use arrow::datatypes::Fields;

use super::error::OutputError;
use super::run_id::run_id;
use super::schema::{TableMeta, message_fields, table_schema};
use super::writer::{BatchLimits, MAX_MESSAGE_BYTES, TopicWriter, WriterStats};
use crate::ingest::{Channel, MessageRef, ReadFilter, Recording};
use crate::msg::{ChannelSchema, Decoder, Registry};
use crate::progress::{NoProgress, Progress};

/// Messages read between two progress reports.
const PROGRESS_STEP: u64 = 64;
/// Below this, a time "in ns" since the Unix epoch is more likely seconds (1e12 ns is 16 min
/// after 1970-01-01; 1e12 s is 31 700 years).
const SECONDS_LIKE_BELOW: i64 = 1_000_000_000_000;

/// What to export.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ExportOptions {
    /// Only these topics; empty means all. A topic the recording lacks is an error.
    pub topics: Vec<String>,
    /// First log time included, ns since the Unix epoch.
    pub start_ns: Option<i64>,
    /// Last log time included, ns since the Unix epoch.
    pub end_ns: Option<i64>,
    pub limits: BatchLimits,
}

/// What became of one topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicExport {
    pub topic: String,
    /// The message type of the table (of its first channel).
    pub message_type: String,
    /// The Parquet file written; `None` when the topic was skipped.
    pub file: Option<PathBuf>,
    /// Messages decoded and written (rows of the table).
    pub rows: u64,
    /// Messages of the table's channels in the range that could not be decoded.
    pub failed: u64,
    /// Why the topic was skipped, when it was.
    pub skipped: Option<String>,
    pub stats: WriterStats,
}

/// What an export did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExportReport {
    /// The run id every row carries.
    pub run_id: String,
    /// One entry per selected topic, in channel order.
    pub topics: Vec<TopicExport>,
    /// Everything skipped, one line each, naming the file and the topic or place.
    pub warnings: Vec<String>,
}

/// The file name of a topic's table: the topic without its leading `/`, every further `/` a
/// `.`, characters other than ASCII letters, digits, `_`, `-` and `.` as `_`, a `_` in front
/// of a name that would start with `.` (or be empty): `/camera/color/image_raw` →
/// `camera.color.image_raw.parquet`. Names over 200 bytes keep 180 and add a hash of the topic.
pub fn file_name(topic: &str) -> String {
    let mut name: String = topic
        .trim_start_matches('/')
        .chars()
        .map(|c| match c {
            '/' => '.',
            c if c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.') => c,
            _ => '_',
        })
        .collect();
    if name.is_empty() || name.starts_with('.') {
        name.insert(0, '_');
    }
    if name.len() > 200 {
        let hash = blake3::hash(topic.as_bytes()).to_hex();
        name.truncate(180);
        name = format!("{name}-{}", &hash[..16]);
    }
    name + ".parquet"
}

/// One table being written.
struct Table {
    report: usize,
    fields: Fields,
    writer: Option<TopicWriter>,
}

/// Where a channel's messages go.
struct Sink {
    decoder: Decoder,
    table: usize,
}

/// The export of one recording, set up channel by channel, then fed message by message.
struct Export<'a> {
    recording: &'a Recording,
    out_dir: &'a Path,
    options: &'a ExportOptions,
    run_id: String,
    topics: Vec<TopicExport>,
    by_topic: HashMap<String, usize>,
    tables: Vec<Table>,
    /// Per channel index.
    sinks: Vec<Option<Sink>>,
    warnings: Vec<String>,
    progress: &'a dyn Progress,
}

/// Exports `recording` to one Parquet file per topic in `out_dir` (created if missing).
pub fn export(
    recording: &Recording,
    out_dir: &Path,
    options: &ExportOptions,
) -> Result<ExportReport, OutputError> {
    export_with_progress(recording, out_dir, options, &NoProgress)
}

/// [`export`], telling `progress` how many of the selected channels' messages were read.
pub fn export_with_progress(
    recording: &Recording,
    out_dir: &Path,
    options: &ExportOptions,
    progress: &dyn Progress,
) -> Result<ExportReport, OutputError> {
    check_topics(recording, &options.topics)?;
    check_range(recording, options)?;
    let run_id = run_id(recording)?;
    std::fs::create_dir_all(out_dir)
        .map_err(|e| OutputError::io(out_dir, "cannot create the output folder", e))?;
    let mut export = Export {
        recording,
        out_dir,
        options,
        run_id,
        topics: Vec::new(),
        by_topic: HashMap::new(),
        tables: Vec::new(),
        sinks: Vec::new(),
        warnings: recording
            .warnings()
            .as_slice()
            .iter()
            .map(|w| w.to_string())
            .chain(range_warnings(recording, options))
            .collect(),
        progress,
    };
    export.plan()?;
    export.read()?;
    export.finish()
}

fn check_topics(recording: &Recording, topics: &[String]) -> Result<(), OutputError> {
    for topic in topics {
        if recording.channels_on(topic).next().is_none() {
            let mut known: Vec<&str> = recording.channels().iter().map(|c| &*c.topic).collect();
            known.sort_unstable();
            known.dedup();
            return Err(OutputError::UnknownTopic {
                path: recording.path().to_path_buf(),
                topic: topic.clone(),
                known: known.join(", "),
            });
        }
    }
    Ok(())
}

fn check_range(recording: &Recording, options: &ExportOptions) -> Result<(), OutputError> {
    match (options.start_ns, options.end_ns) {
        (Some(start_ns), Some(end_ns)) if start_ns > end_ns => Err(OutputError::EmptyRange {
            path: recording.path().to_path_buf(),
            start_ns,
            end_ns,
        }),
        _ => Ok(()),
    }
}

/// A warning for each end of the time range that lies outside the recording's first to last
/// log time, with that range; a value that looks like seconds (below 1e12 while the recording
/// is dated after 1e12 ns) is named as such.
fn range_warnings(recording: &Recording, options: &ExportOptions) -> Vec<String> {
    let (Some(first), Some(last)) = (recording.start_ns(), recording.end_ns()) else {
        return Vec::new();
    };
    [("start", options.start_ns), ("end", options.end_ns)]
        .into_iter()
        .filter_map(|(which, value)| Some((which, value?)))
        .filter(|&(_, value)| value < first || value > last)
        .map(|(which, value)| {
            let mut line = format!(
                "{}: export {which} {value} ns lies outside the recording, which spans {first} to {last} ns",
                recording.path().display()
            );
            if value.abs() < SECONDS_LIKE_BELOW && first >= SECONDS_LIKE_BELOW {
                line.push_str(&format!(
                    "; {value} looks like seconds, not nanoseconds ({value} s is {} ns)",
                    i128::from(value) * 1_000_000_000
                ));
            }
            line
        })
        .collect()
}

fn channel_schema(ch: &Channel) -> ChannelSchema<'_> {
    ChannelSchema {
        type_name: &ch.message_type,
        message_encoding: &ch.message_encoding,
        schema_encoding: ch.schema.as_ref().map_or("", |s| s.encoding.as_str()),
        schema: ch.schema.as_ref().map_or(&[], |s| s.data.as_slice()),
    }
}

/// `first message at log time T ns`, or `no messages`.
fn first_time(ch: &Channel) -> String {
    ch.first_log_time_ns.map_or_else(
        || "no messages".into(),
        |t| format!("first message at log time {t} ns"),
    )
}

impl Export<'_> {
    fn selected(&self, ch: &Channel) -> bool {
        self.options.topics.is_empty() || self.options.topics.contains(&ch.topic)
    }

    fn warn(&mut self, topic: &str, what: impl std::fmt::Display) {
        self.warnings.push(format!(
            "{}: topic {topic}: {what}",
            self.recording.path().display()
        ));
    }

    /// The report entry of `ch`'s topic, made on first sight.
    fn topic_entry(&mut self, ch: &Channel) -> usize {
        if let Some(&i) = self.by_topic.get(&ch.topic) {
            return i;
        }
        self.topics.push(TopicExport {
            topic: ch.topic.clone(),
            message_type: ch.message_type.clone(),
            file: None,
            rows: 0,
            failed: 0,
            skipped: None,
            stats: WriterStats::default(),
        });
        self.by_topic
            .insert(ch.topic.clone(), self.topics.len() - 1);
        self.topics.len() - 1
    }

    /// Sets up a decoder and a table for every selected channel that can have one.
    fn plan(&mut self) -> Result<(), OutputError> {
        let recording = self.recording;
        for ch in recording.channels() {
            let sink = if self.selected(ch) {
                self.plan_channel(ch)?
            } else {
                None
            };
            self.sinks.push(sink);
        }
        Ok(())
    }

    fn plan_channel(&mut self, ch: &Channel) -> Result<Option<Sink>, OutputError> {
        let report = self.topic_entry(ch);
        let decoder = match Registry::shared().and_then(|r| r.decoder_for(&channel_schema(ch))) {
            Ok(d) => d,
            Err(e) => {
                let why = format!(
                    "channel of {} ({}) cannot be decoded: {e}; skipped",
                    ch.message_type,
                    first_time(ch)
                );
                self.skip_if_alone(report, &why);
                self.warn(&ch.topic, why);
                return Ok(None);
            }
        };
        let fields = message_fields(decoder.layout());
        if let Some(table) = self.tables.iter().position(|t| t.report == report) {
            if self.tables[table].fields == fields {
                return Ok(Some(Sink { decoder, table }));
            }
            let first = self.topics[report].message_type.clone();
            self.warn(
                &ch.topic,
                format!(
                    "a channel of {} whose fields differ from the table's ({first}); skipped",
                    ch.message_type
                ),
            );
            return Ok(None);
        }
        match self.create_table(ch, report, &decoder, fields)? {
            Some(table) => Ok(Some(Sink { decoder, table })),
            None => Ok(None),
        }
    }

    /// Marks a topic skipped unless it already has a table.
    fn skip_if_alone(&mut self, report: usize, why: &str) {
        if !self.tables.iter().any(|t| t.report == report) {
            self.topics[report]
                .skipped
                .get_or_insert_with(|| why.to_owned());
        }
    }

    fn create_table(
        &mut self,
        ch: &Channel,
        report: usize,
        decoder: &Decoder,
        fields: Fields,
    ) -> Result<Option<usize>, OutputError> {
        let path = self.out_dir.join(file_name(&ch.topic));
        if let Some(other) = self.topics.iter().find(|t| t.file.as_ref() == Some(&path)) {
            let why = format!(
                "its file name {} is taken by topic {}; skipped",
                path.display(),
                other.topic
            );
            self.topics[report].skipped = Some(why.clone());
            self.warn(&ch.topic, why);
            return Ok(None);
        }
        let meta = self.table_meta(ch);
        let schema = match table_schema(decoder.layout(), &meta) {
            Ok(s) => s,
            Err(clash) => {
                let why = format!("{clash}; skipped");
                self.topics[report].skipped = Some(why.clone());
                self.warn(&ch.topic, why);
                return Ok(None);
            }
        };
        let writer =
            TopicWriter::create(&path, schema, decoder.layout(), &meta, self.options.limits)?;
        self.topics[report].file = Some(path);
        self.topics[report].skipped = None;
        self.tables.push(Table {
            report,
            fields,
            writer: Some(writer),
        });
        Ok(Some(self.tables.len() - 1))
    }

    fn table_meta(&self, ch: &Channel) -> TableMeta {
        let (definition, encoding) = match &ch.schema {
            Some(s) if !s.data.is_empty() => (
                String::from_utf8_lossy(&s.data).into_owned(),
                s.encoding.clone(),
            ),
            _ => (String::new(), "shipped".to_owned()),
        };
        TableMeta {
            topic: ch.topic.clone(),
            ros_type: ch.message_type.clone(),
            message_encoding: ch.message_encoding.clone(),
            definition,
            definition_encoding: encoding,
            run_id: self.run_id.clone(),
        }
    }

    fn filter(&self) -> ReadFilter {
        let mut topics: Vec<String> = self
            .tables
            .iter()
            .map(|t| self.topics[t.report].topic.clone())
            .collect();
        topics.dedup();
        ReadFilter {
            topics,
            start_ns: self.options.start_ns,
            end_ns: self.options.end_ns.and_then(|e| e.checked_add(1)),
        }
    }

    /// Reads every selected message into its table.
    fn read(&mut self) -> Result<(), OutputError> {
        if self.tables.is_empty() {
            return Ok(());
        }
        let recording = self.recording;
        let total = self.selected_messages();
        self.progress.start(total, "export");
        let mut messages = recording.messages(&self.filter());
        let mut read = 0u64;
        // Lent messages: no payload copy (images are most of a recording's bytes).
        while let Some(message) = messages.next_ref() {
            self.take(message?)?;
            read += 1;
            if read.is_multiple_of(PROGRESS_STEP) {
                self.progress.advance(PROGRESS_STEP);
            }
        }
        self.progress.advance(read % PROGRESS_STEP);
        self.progress.finish();
        let warnings = messages.into_warnings();
        self.warnings
            .extend(warnings.as_slice().iter().map(|w| w.to_string()));
        Ok(())
    }

    /// Messages on the channels that have a table (all of them: the time range is not known
    /// before reading), the length of the progress bar.
    fn selected_messages(&self) -> u64 {
        let channels = self.recording.channels().iter();
        channels
            .zip(&self.sinks)
            .filter(|(_, sink)| sink.is_some())
            .map(|(ch, _)| ch.message_count)
            .sum()
    }

    fn take(&mut self, message: MessageRef<'_>) -> Result<(), OutputError> {
        let Some(Some(sink)) = self.sinks.get(message.channel) else {
            return Ok(());
        };
        let table = sink.table;
        let decoded = if message.data.len() > MAX_MESSAGE_BYTES {
            Err(format!(
                "{} bytes, over the {MAX_MESSAGE_BYTES} a table row takes",
                message.data.len()
            ))
        } else {
            sink.decoder.decode(message.data).map_err(|e| e.to_string())
        };
        match decoded {
            Ok(value) => {
                if let Some(writer) = self.tables[table].writer.as_mut() {
                    writer.append(
                        message.log_time_ns,
                        message.publish_time_ns,
                        &value,
                        message.data.len(),
                    )?;
                }
                self.topics[self.tables[table].report].rows += 1;
            }
            Err(e) => self.count_failure(table, message.log_time_ns, &e),
        }
        Ok(())
    }

    fn count_failure(&mut self, table: usize, log_time_ns: i64, error: &str) {
        let report = self.tables[table].report;
        self.topics[report].failed += 1;
        if self.topics[report].failed == 1 {
            let topic = self.topics[report].topic.clone();
            self.warn(
                &topic,
                format!(
                    "message at log time {log_time_ns} ns cannot be decoded: {error}; \
                     left out (further failures on this topic are only counted)"
                ),
            );
        }
    }

    /// Closes every table: renamed into place, or removed when nothing in it decoded.
    fn finish(mut self) -> Result<ExportReport, OutputError> {
        for i in 0..self.tables.len() {
            let report = self.tables[i].report;
            let Some(writer) = self.tables[i].writer.take() else {
                continue;
            };
            let entry = &self.topics[report];
            if entry.rows == 0 && entry.failed > 0 {
                drop(writer);
                let why = format!(
                    "none of its {} messages could be decoded; skipped",
                    entry.failed
                );
                let topic = entry.topic.clone();
                self.topics[report].file = None;
                self.topics[report].skipped = Some(why.clone());
                self.warn(&topic, why);
                continue;
            }
            self.topics[report].stats = writer.finish()?;
        }
        Ok(ExportReport {
            run_id: self.run_id,
            topics: self.topics,
            warnings: self.warnings,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topics_become_file_names() {
        assert_eq!(
            file_name("/camera/color/image_raw"),
            "camera.color.image_raw.parquet"
        );
        assert_eq!(file_name("joint_states"), "joint_states.parquet");
        assert_eq!(file_name("/tf"), "tf.parquet");
        assert_eq!(file_name("/"), "_.parquet");
        assert_eq!(file_name("/../x"), "_...x.parquet");
        assert_eq!(file_name("/a b/é"), "a_b._.parquet");
        let long = format!("/{}", "x".repeat(300));
        let name = file_name(&long);
        assert_eq!(name.len(), 180 + 1 + 16 + ".parquet".len());
        assert_ne!(name, file_name(&format!("{long}y")));
    }
}
