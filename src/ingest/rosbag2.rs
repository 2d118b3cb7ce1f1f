//! ROS 2 bags: a directory with `metadata.yaml` and its storage files (sqlite3 `.db3` or
//! `.mcap`, optionally zstd-compressed per file or per message), or a single `.db3` file.
//!
//! The sqlite files are read with `rusqlite` (bundled SQLite), opened read-only and immutable
//! when no write-ahead log is pending (the fixtures are read-only, and so may a user's bag be).
//! Both layouts are read: the old one (`topics` + `messages`) and the newer one that adds
//! `schema`, `metadata` and `message_definitions`; a topic whose type has no definition row
//! (every old bag) has no schema, and the decoder falls back to the shipped `.msg` files.
//! Channels, counts and times come from the storage files themselves (`metadata.yaml` counts are
//! not trusted: upstream test bags carry stale ones); `metadata.yaml` gives the file list, the
//! compression and the distro. Messages are read in pages of [`PAGE`] rows (or [`PAGE_BYTES`]) ordered by
//! `(timestamp, id)`, so memory does not grow with the bag; files are merged in log-time order.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::rc::Rc;

use rusqlite::{Connection, OpenFlags, OptionalExtension};
use serde::Deserialize;

use super::error::{IngestError, Warnings};
use super::mcap_reader::McapSource;
use super::recording::{Channel, RawMessage, ReadFilter, Schema, Segment, SegmentIter};
use crate::model::yaml::parse_yaml;

/// Rows fetched per query while reading messages.
pub const PAGE: usize = 512;

/// A page also ends once its messages hold this many bytes (big images).
pub const PAGE_BYTES: usize = 8 << 20;

#[derive(Debug, Deserialize, Default)]
struct MetadataFile {
    rosbag2_bagfile_information: RawBagInfo,
}

/// `metadata.yaml` as written: any field may be missing or `~`.
#[derive(Debug, Deserialize, Default)]
#[serde(default)]
struct RawBagInfo {
    version: Option<u32>,
    storage_identifier: Option<String>,
    relative_file_paths: Option<Vec<String>>,
    compression_format: Option<String>,
    compression_mode: Option<String>,
    ros_distro: Option<String>,
    topics_with_message_count: Option<Vec<TopicWithCount>>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(default)]
struct TopicWithCount {
    topic_metadata: TopicMetadata,
}

#[derive(Debug, Deserialize, Default)]
#[serde(default)]
struct TopicMetadata {
    name: Option<String>,
    serialization_format: Option<String>,
}

/// The facts of `metadata.yaml` this reader uses, absent ones empty.
#[derive(Debug, Default)]
struct BagInfo {
    storage_identifier: String,
    relative_file_paths: Vec<String>,
    compression_format: String,
    compression_mode: String,
    ros_distro: String,
    /// Per topic name, its serialization format.
    serialization: Vec<(String, String)>,
}

impl From<RawBagInfo> for BagInfo {
    fn from(r: RawBagInfo) -> Self {
        let serialization = r
            .topics_with_message_count
            .unwrap_or_default()
            .into_iter()
            .filter_map(|t| {
                Some((
                    t.topic_metadata.name?,
                    t.topic_metadata.serialization_format?,
                ))
            })
            .collect();
        BagInfo {
            storage_identifier: r.storage_identifier.unwrap_or_default(),
            relative_file_paths: r.relative_file_paths.unwrap_or_default(),
            compression_format: r.compression_format.unwrap_or_default(),
            compression_mode: r.compression_mode.unwrap_or_default(),
            ros_distro: r.ros_distro.unwrap_or_default(),
            serialization,
        }
    }
}

/// A decompressed copy of a `.zstd` storage file, removed when dropped.
struct TempCopy(PathBuf);

impl Drop for TempCopy {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// One sqlite storage file.
pub(crate) struct Db3File {
    path: PathBuf,
    conn: Connection,
    /// rosbag2 topic id → recording channel index.
    topic_index: BTreeMap<i64, usize>,
}

/// Channels gathered over several files, merged by topic and type.
#[derive(Default)]
pub(crate) struct ChannelMerger {
    pub channels: Vec<Channel>,
    by_key: HashMap<(String, String), usize>,
}

impl ChannelMerger {
    /// Adds a file's channel; returns its index in the merged list.
    pub(crate) fn add(&mut self, ch: &Channel) -> usize {
        let key = (ch.topic.clone(), ch.message_type.clone());
        if let Some(&i) = self.by_key.get(&key) {
            let m = &mut self.channels[i];
            m.message_count += ch.message_count;
            m.first_log_time_ns = min_opt(m.first_log_time_ns, ch.first_log_time_ns);
            m.last_log_time_ns = max_opt(m.last_log_time_ns, ch.last_log_time_ns);
            if m.schema.is_none() {
                m.schema = ch.schema.clone();
            }
            return i;
        }
        let i = self.channels.len();
        let mut c = ch.clone();
        c.index = i;
        self.channels.push(c);
        self.by_key.insert(key, i);
        i
    }
}

fn min_opt(a: Option<i64>, b: Option<i64>) -> Option<i64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

fn max_opt(a: Option<i64>, b: Option<i64>) -> Option<i64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    }
}

/// What a ROS 2 bag holds, gathered at open.
pub(crate) struct Rosbag2Contents {
    pub channels: Vec<Channel>,
    pub files: Vec<PathBuf>,
    pub storage: String,
    pub compression: Vec<String>,
    pub distro: String,
    pub serialization: String,
    pub chunk_count: u64,
    pub mcap_attachments: Vec<super::Attachment>,
    pub mcap_metadata: Vec<super::MetadataRecord>,
    pub warnings: Warnings,
}

/// An open ROS 2 bag: its storage files in order.
pub(crate) struct Rosbag2Source {
    db3: Vec<Db3File>,
    mcap: Vec<McapSource>,
    message_zstd: bool,
    _temps: Vec<TempCopy>,
}

fn table_exists(conn: &Connection, name: &str) -> rusqlite::Result<bool> {
    conn.query_row(
        "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = ?1",
        [name],
        |r| r.get::<_, i64>(0),
    )
    .map(|n| n > 0)
}

fn open_sqlite(path: &Path) -> Result<Connection, IngestError> {
    let wal = PathBuf::from(format!("{}-wal", path.display()));
    let pending_wal = std::fs::metadata(&wal)
        .map(|m| m.len() > 0)
        .unwrap_or(false);
    let mode = if pending_wal { "ro" } else { "ro&immutable=1" };
    let uri = format!("file:{}?mode={mode}", uri_escape(&path.to_string_lossy()));
    let flags = OpenFlags::SQLITE_OPEN_READ_ONLY
        | OpenFlags::SQLITE_OPEN_URI
        | OpenFlags::SQLITE_OPEN_NO_MUTEX;
    Connection::open_with_flags(uri, flags).map_err(|e| IngestError::sqlite(path, e))
}

/// Percent-escapes what a sqlite URI path may not hold literally.
fn uri_escape(p: &str) -> String {
    let mut out = String::with_capacity(p.len());
    for b in p.bytes() {
        match b {
            b'%' | b'?' | b'#' => out.push_str(&format!("%{b:02X}")),
            _ => out.push(b as char),
        }
    }
    out
}

struct TopicRow {
    id: i64,
    name: String,
    message_type: String,
    serialization: String,
    qos: String,
}

fn read_topics(conn: &Connection) -> rusqlite::Result<Vec<TopicRow>> {
    let mut stmt = conn.prepare(
        "SELECT id, name, type, serialization_format, offered_qos_profiles FROM topics ORDER BY id",
    )?;
    let rows = stmt.query_map([], |r| {
        Ok(TopicRow {
            id: r.get(0)?,
            name: r.get(1)?,
            message_type: r.get(2)?,
            serialization: r.get(3)?,
            qos: r.get(4)?,
        })
    })?;
    rows.collect()
}

fn read_definitions(conn: &Connection) -> rusqlite::Result<BTreeMap<String, Schema>> {
    let mut out = BTreeMap::new();
    if !table_exists(conn, "message_definitions")? {
        return Ok(out);
    }
    let mut stmt = conn.prepare(
        "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions",
    )?;
    let rows = stmt.query_map([], |r| {
        Ok((
            r.get::<_, String>(0)?,
            r.get::<_, String>(1)?,
            r.get::<_, String>(2)?,
        ))
    })?;
    for row in rows {
        let (name, encoding, text) = row?;
        if text.is_empty() || encoding == "unknown" {
            continue;
        }
        out.insert(
            name.clone(),
            Schema {
                id: 0,
                name,
                encoding,
                data: text.into_bytes(),
            },
        );
    }
    Ok(out)
}

fn read_counts(conn: &Connection) -> rusqlite::Result<BTreeMap<i64, (u64, i64, i64)>> {
    let mut stmt = conn.prepare(
        "SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) FROM messages GROUP BY topic_id",
    )?;
    let rows = stmt.query_map([], |r| {
        Ok((
            r.get::<_, i64>(0)?,
            (r.get::<_, i64>(1)? as u64, r.get(2)?, r.get(3)?),
        ))
    })?;
    rows.collect()
}

fn read_distro(conn: &Connection) -> rusqlite::Result<String> {
    if !table_exists(conn, "schema")? {
        return Ok(String::new());
    }
    Ok(conn
        .query_row("SELECT ros_distro FROM schema LIMIT 1", [], |r| r.get(0))
        .optional()?
        .unwrap_or_default())
}

/// An opened `.db3`: the connection, its channels, topic id → channel index, the distro.
type OpenedDb3 = (Connection, Vec<Channel>, BTreeMap<i64, usize>, String);

/// Opens one `.db3` and lists its channels (indexes local to the file).
fn open_db3(path: &Path) -> Result<OpenedDb3, IngestError> {
    let conn = open_sqlite(path)?;
    let sql = |e| IngestError::sqlite(path, e);
    if !table_exists(&conn, "topics").map_err(sql)?
        || !table_exists(&conn, "messages").map_err(sql)?
    {
        return Err(IngestError::NotRecording {
            path: path.to_path_buf(),
            reason: "an sqlite file without rosbag2 topics and messages tables".into(),
        });
    }
    let topics = read_topics(&conn).map_err(sql)?;
    let defs = read_definitions(&conn).map_err(sql)?;
    let counts = read_counts(&conn).map_err(sql)?;
    let distro = read_distro(&conn).map_err(sql)?;
    let mut channels = Vec::new();
    let mut index = BTreeMap::new();
    for t in topics {
        let (n, first, last) = counts
            .get(&t.id)
            .map_or((0, None, None), |&(n, f, l)| (n, Some(f), Some(l)));
        let mut metadata = BTreeMap::new();
        if !t.qos.is_empty() {
            metadata.insert("offered_qos_profiles".to_string(), t.qos.clone());
        }
        index.insert(t.id, channels.len());
        channels.push(Channel {
            index: channels.len(),
            source_id: u32::try_from(t.id).unwrap_or(u32::MAX),
            schema: defs.get(&t.message_type).cloned(),
            topic: t.name,
            message_type: t.message_type,
            message_encoding: t.serialization,
            metadata,
            message_count: n,
            first_log_time_ns: first,
            last_log_time_ns: last,
        });
    }
    if let Some(id) = counts.keys().find(|id| !index.contains_key(id)) {
        return Err(IngestError::BadBag {
            path: path.to_path_buf(),
            reason: format!("messages on topic id {id}, which is not in the topics table"),
        });
    }
    Ok((conn, channels, index, distro))
}

/// Numbers the temporary copies of this process.
static TEMP_COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

fn decompress_file(path: &Path) -> Result<TempCopy, IngestError> {
    let n = TEMP_COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = std::env::temp_dir().join(format!("duplo-batch-{}-{n}-{name}", std::process::id()));
    let copy = TempCopy(tmp);
    let input = std::fs::File::open(path).map_err(|e| IngestError::io(path, e))?;
    let mut output = std::fs::File::create(&copy.0).map_err(|e| IngestError::io(&copy.0, e))?;
    zstd::stream::copy_decode(input, &mut output).map_err(|e| {
        IngestError::corrupt(path, 0, format!("zstd file decompression failed: {e}"))
    })?;
    Ok(copy)
}

impl Rosbag2Source {
    /// Opens a single `.db3` file.
    pub(crate) fn open_db3_file(
        path: &Path,
    ) -> Result<(Rosbag2Source, Rosbag2Contents), IngestError> {
        let mut bag = Builder::default();
        bag.add_db3(path, path)?;
        Ok(bag.finish("sqlite3".into(), Vec::new(), false))
    }

    /// Opens a bag directory through its `metadata.yaml`.
    pub(crate) fn open_dir(
        dir: &Path,
        strict: bool,
    ) -> Result<(Rosbag2Source, Rosbag2Contents), IngestError> {
        let meta_path = dir.join("metadata.yaml");
        let text =
            std::fs::read_to_string(&meta_path).map_err(|e| IngestError::io(&meta_path, e))?;
        let info = parse_yaml::<MetadataFile>(&text)
            .map_err(|e| IngestError::bad_bag(&meta_path, format!("bad metadata.yaml: {e}")))?
            .rosbag2_bagfile_information;
        let info = BagInfo::from(info);
        let files = bag_files(dir, &meta_path, &info)?;
        let file_zstd = !info.compression_format.is_empty()
            && info.compression_mode.eq_ignore_ascii_case("file");
        let message_zstd = !info.compression_format.is_empty()
            && info.compression_mode.eq_ignore_ascii_case("message");
        if !info.compression_format.is_empty() && info.compression_format != "zstd" {
            return Err(IngestError::bad_bag(
                &meta_path,
                format!("unknown compression_format {:?}", info.compression_format),
            ));
        }
        let mut bag = Builder {
            distro: info.ros_distro.clone(),
            ..Builder::default()
        };
        for file in &files {
            let shown = file.clone();
            let real = if file_zstd {
                let copy = decompress_file(file)?;
                let p = copy.0.clone();
                bag.temps.push(copy);
                p
            } else {
                file.clone()
            };
            bag.add_storage(&real, &shown, strict)?;
        }
        let mut compression = Vec::new();
        if !info.compression_format.is_empty() {
            compression.push(format!(
                "{} ({})",
                info.compression_format,
                info.compression_mode.to_lowercase()
            ));
        }
        bag.apply_serialization(&info);
        let storage = if info.storage_identifier.is_empty() {
            bag.storage_seen()
        } else {
            info.storage_identifier.clone()
        };
        Ok(bag.finish(storage, compression, message_zstd))
    }

    /// The bag's MCAP storage files, and whether it has sqlite files besides.
    pub(crate) fn mcap_files(&self) -> (&[McapSource], bool) {
        (&self.mcap, !self.db3.is_empty())
    }

    /// The segments to merge for `filter`.
    pub(crate) fn segments<'a>(
        &'a self,
        selected: &Rc<[bool]>,
        filter: &ReadFilter,
    ) -> Vec<Segment<'a>> {
        let mut out = Vec::new();
        for (n, f) in self.mcap.iter().enumerate() {
            for mut s in f.segments(selected, filter) {
                s.order = file_order(n, s.order);
                out.push(s);
            }
        }
        for (n, f) in self.db3.iter().enumerate() {
            out.extend(f.segment(n, selected, filter, self.message_zstd));
        }
        out
    }
}

/// Ties in log time across files keep the files' order.
fn file_order(file: usize, offset: u64) -> u64 {
    ((file as u64) << 40) | (offset & ((1 << 40) - 1))
}

fn bag_files(dir: &Path, meta_path: &Path, info: &BagInfo) -> Result<Vec<PathBuf>, IngestError> {
    if !info.relative_file_paths.is_empty() {
        let mut out = Vec::new();
        for rel in &info.relative_file_paths {
            let p = dir.join(rel);
            let p = if p.exists() {
                p
            } else {
                dir.join(Path::new(rel).file_name().unwrap_or_default())
            };
            if !p.is_file() {
                return Err(IngestError::bad_bag(
                    meta_path,
                    format!("lists {rel}, which is not in the bag directory"),
                ));
            }
            out.push(p);
        }
        return Ok(out);
    }
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| IngestError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "db3" || x == "mcap"))
        .collect();
    out.sort();
    if out.is_empty() {
        return Err(IngestError::bad_bag(
            meta_path,
            "no relative_file_paths and no .db3 or .mcap file beside it",
        ));
    }
    Ok(out)
}

#[derive(Default)]
struct Builder {
    merger: ChannelMerger,
    db3: Vec<Db3File>,
    mcap: Vec<McapSource>,
    files: Vec<PathBuf>,
    temps: Vec<TempCopy>,
    distro: String,
    serialization: String,
    chunk_count: u64,
    chunk_compression: Vec<String>,
    attachments: Vec<super::Attachment>,
    metadata: Vec<super::MetadataRecord>,
    warnings: Warnings,
}

impl Builder {
    fn add_db3(&mut self, real: &Path, shown: &Path) -> Result<(), IngestError> {
        let (conn, channels, local, distro) = open_db3(real).map_err(|e| rename(e, real, shown))?;
        if self.distro.is_empty() {
            self.distro = distro;
        }
        let topic_index = local
            .into_iter()
            .map(|(id, i)| (id, self.merger.add(&channels[i])))
            .collect();
        if let Some(c) = channels.first() {
            self.serialization = c.message_encoding.clone();
        }
        self.db3.push(Db3File {
            path: shown.to_path_buf(),
            conn,
            topic_index,
        });
        self.files.push(shown.to_path_buf());
        Ok(())
    }

    fn add_storage(&mut self, real: &Path, shown: &Path, strict: bool) -> Result<(), IngestError> {
        let mut head = [0u8; 16];
        let n = std::fs::File::open(real)
            .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
            .map_err(|e| IngestError::io(shown, e))?;
        if head[..n].starts_with(super::mcap_reader::MAGIC) {
            let (mut source, contents) = McapSource::open(real, strict)?;
            for i in source.channel_index.values_mut() {
                *i = self.merger.add(&contents.channels[*i]);
            }
            self.chunk_count += contents.chunk_count;
            self.chunk_compression.extend(
                contents
                    .compressions
                    .into_iter()
                    .map(|c| if c.is_empty() { "none".into() } else { c }),
            );
            self.attachments.extend(contents.attachments);
            self.metadata.extend(contents.metadata);
            self.warnings.extend(contents.warnings);
            self.mcap.push(source);
            self.files.push(shown.to_path_buf());
            return Ok(());
        }
        self.add_db3(real, shown)
    }

    /// `metadata.yaml` describes the bag: its serialization format per topic wins over the
    /// storage file's, as when `ros2 bag play` opens the directory.
    fn apply_serialization(&mut self, info: &BagInfo) {
        for (name, format) in &info.serialization {
            if format.is_empty() {
                continue;
            }
            for c in self.merger.channels.iter_mut().filter(|c| c.topic == *name) {
                c.message_encoding = format.clone();
            }
        }
    }

    fn storage_seen(&self) -> String {
        if self.mcap.is_empty() {
            "sqlite3".into()
        } else {
            "mcap".into()
        }
    }

    fn finish(
        self,
        storage: String,
        mut compression: Vec<String>,
        message_zstd: bool,
    ) -> (Rosbag2Source, Rosbag2Contents) {
        compression.extend(self.chunk_compression);
        compression.sort();
        compression.dedup();
        let contents = Rosbag2Contents {
            channels: self.merger.channels,
            files: self.files,
            storage,
            compression,
            distro: self.distro,
            serialization: self.serialization,
            chunk_count: self.chunk_count,
            mcap_attachments: self.attachments,
            mcap_metadata: self.metadata,
            warnings: self.warnings,
        };
        (
            Rosbag2Source {
                db3: self.db3,
                mcap: self.mcap,
                message_zstd,
                _temps: self.temps,
            },
            contents,
        )
    }
}

/// Errors from a decompressed temporary copy name the file of the bag.
fn rename(e: IngestError, real: &Path, shown: &Path) -> IngestError {
    if real == shown {
        return e;
    }
    match e {
        IngestError::Sqlite { error, .. } => IngestError::sqlite(shown, error),
        other => other,
    }
}

impl Db3File {
    fn segment<'a>(
        &'a self,
        n: usize,
        selected: &Rc<[bool]>,
        filter: &ReadFilter,
        message_zstd: bool,
    ) -> Option<Segment<'a>> {
        let ids: Vec<String> = self
            .topic_index
            .iter()
            .filter(|(_, i)| selected.get(**i).copied().unwrap_or(false))
            .map(|(id, _)| id.to_string())
            .collect();
        if ids.is_empty() {
            return None;
        }
        let mut cond = format!("topic_id IN ({})", ids.join(","));
        if let Some(s) = filter.start_ns {
            cond.push_str(&format!(" AND timestamp >= {s}"));
        }
        if let Some(e) = filter.end_ns {
            cond.push_str(&format!(" AND timestamp < {e}"));
        }
        let start: Option<i64> = self
            .conn
            .query_row(
                &format!("SELECT MIN(timestamp) FROM messages WHERE {cond}"),
                [],
                |r| r.get(0),
            )
            .ok()
            .flatten();
        let start = start?;
        let sql = format!(
            "SELECT id, topic_id, timestamp, data FROM messages WHERE {cond} AND (timestamp, id) > (?1, ?2) ORDER BY timestamp, id LIMIT {PAGE}"
        );
        Some(Segment {
            start_ns: start,
            order: file_order(n, 0),
            load: Box::new(move |_| {
                let pages = Pages {
                    file: self,
                    sql,
                    after: (i64::MIN, i64::MIN),
                    page: VecDeque::new(),
                    done: false,
                    message_zstd,
                };
                Ok(Box::new(pages.map(|r| r.map(Into::into))) as SegmentIter<'a>)
            }),
        })
    }
}

/// Messages of one sqlite file, fetched a page at a time in `(timestamp, id)` order.
struct Pages<'a> {
    file: &'a Db3File,
    sql: String,
    after: (i64, i64),
    page: VecDeque<RawMessage>,
    done: bool,
    message_zstd: bool,
}

impl Pages<'_> {
    fn fetch(&mut self) -> Result<(), IngestError> {
        let path = &self.file.path;
        let sql = |e| IngestError::sqlite(path, e);
        let mut stmt = self.file.conn.prepare_cached(&self.sql).map_err(sql)?;
        let mut rows = stmt
            .query(rusqlite::params![self.after.0, self.after.1])
            .map_err(sql)?;
        let (mut n, mut bytes) = (0, 0);
        while let Some(row) = rows.next().map_err(sql)? {
            n += 1;
            let (id, topic_id, t): (i64, i64, i64) = (
                row.get(0).map_err(sql)?,
                row.get(1).map_err(sql)?,
                row.get(2).map_err(sql)?,
            );
            let mut data: Vec<u8> = row.get(3).map_err(sql)?;
            self.after = (t, id);
            let Some(&channel) = self.file.topic_index.get(&topic_id) else {
                return Err(IngestError::BadRow {
                    path: path.clone(),
                    row: id,
                    reason: format!("unknown topic id {topic_id}"),
                });
            };
            if self.message_zstd {
                data =
                    zstd::stream::decode_all(data.as_slice()).map_err(|e| IngestError::BadRow {
                        path: path.clone(),
                        row: id,
                        reason: format!("zstd decompression failed: {e}"),
                    })?;
            }
            bytes += data.len();
            self.page.push_back(RawMessage {
                channel,
                log_time_ns: t,
                publish_time_ns: t,
                sequence: 0,
                data,
            });
            if bytes >= PAGE_BYTES {
                // The next page resumes after (t, id); the rest of this one is not fetched.
                return Ok(());
            }
        }
        self.done = n < PAGE;
        Ok(())
    }
}

impl Iterator for Pages<'_> {
    type Item = Result<RawMessage, IngestError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.page.is_empty()
            && !self.done
            && let Err(e) = self.fetch()
        {
            self.done = true;
            return Some(Err(e));
        }
        self.page.pop_front().map(Ok)
    }
}
