//! The TF buffer: every transform of a recording's `/tf` and `/tf_static`, looked up between any
//! two frames at any time, as tf2's `BufferCore::lookupTransform` does.
//!
//! **Convention.** [`TfBuffer::lookup`]`(target, source, t)` returns `target_from_source`: the
//! transform that maps coordinates given in `source` into `target` (`p_in_target =
//! target_from_source * p_in_source`), which is also the pose of `source` in `target`. A
//! `geometry_msgs/TransformStamped` with `header.frame_id = parent` and `child_frame_id =
//! child` is `parent_from_child`.
//!
//! **Storage.** A static transform (`/tf_static`) holds at every time. A dynamic one (`/tf`) is
//! a time series per parent → child edge, sorted by header stamp; a second sample with the same
//! stamp replaces the first (last writer wins) and is counted in [`TfReport::repeated_stamps`].
//! Between two samples, translation is interpolated linearly and rotation by slerp (shortest
//! path), at the ratio of the lookup time between their stamps. Outside an edge's samples, a
//! lookup within [`TfOptions::extrapolation_ns`] of the first or last sample takes that sample
//! (held, not extrapolated); further out it is [`TfError::BeforeFirst`] / [`TfError::AfterLast`].
//!
//! **Chains.** A lookup walks both frames up to the root of their trees, finds the common
//! ancestor, and composes only the edges below it (an edge above the ancestor need not cover
//! the time), inverting the target's side: `target_from_source = ancestor_from_target⁻¹ ·
//! ancestor_from_source`.
//!
//! **Two parents.** tf2 keeps one parent per frame at a time; a recording that gives a frame
//! two parents is collected in [`TfReport::two_parents`] and, at each time, the parent whose
//! edge was written most recently at or before that time wins.
//!
//! **Untrusted input.** A transform with a non-finite value, a quaternion whose squared norm is
//! more than 0.01 from 1 (tf2's `TF_DENORMALIZED_QUATERNION`), an empty frame name or a frame
//! that is its own parent is rejected with a [`TfError::Rejected`] ([`TfBuffer::insert`]) or
//! counted in the report ([`TfBuffer::from_recording`]); nothing is allocated from a field's
//! value, and no input panics.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use crate::ingest::{ReadFilter, Recording};
use crate::model::names::topics;
use crate::msg::{TfMessage, TransformStamped, TypedMessage};

use super::error::{SyncError, is_type, wire_format};

/// How many frames a lookup walks up before it calls the tree a loop (tf2: `MAX_GRAPH_DEPTH`).
const MAX_DEPTH: usize = 1000;

/// Frames listed by name in an unknown-frame error before "and N more".
const LISTED_FRAMES: usize = 8;

/// tf2's limit on `|q|² - 1` before a quaternion is rejected as denormalised.
const QUATERNION_NORM2_TOLERANCE: f64 = 0.01;

/// How the buffer answers and where [`TfBuffer::from_recording`] reads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TfOptions {
    /// How far (ns) before the first or after the last sample of a dynamic edge a lookup still
    /// takes that end sample. 0 (the default): only an exact hit of the end stamp.
    pub extrapolation_ns: i64,
    /// The topic of dynamic transforms (default `/tf`).
    pub tf_topic: String,
    /// The topic of static transforms (default `/tf_static`).
    pub tf_static_topic: String,
}

impl Default for TfOptions {
    fn default() -> Self {
        Self {
            extrapolation_ns: 0,
            tf_topic: topics::TF.to_owned(),
            tf_static_topic: topics::TF_STATIC.to_owned(),
        }
    }
}

/// Why a transform could not be looked up or was not taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TfError {
    /// A frame no transform names.
    #[error("unknown frame \"{frame}\" (known frames: {known})")]
    UnknownFrame { frame: String, known: String },
    /// Two frames in different trees.
    #[error(
        "frames \"{target_frame}\" (tree root \"{target_root}\") and \"{source_frame}\" (tree root \"{source_root}\") are not connected"
    )]
    NotConnected {
        target_frame: String,
        target_root: String,
        source_frame: String,
        source_root: String,
    },
    /// A lookup time before an edge's first sample (beyond the extrapolation tolerance).
    #[error(
        "transform {parent} -> {child}: time {time_ns} ns is {gap_ns} ns before its first sample (samples from {first_ns} to {last_ns} ns)"
    )]
    BeforeFirst {
        parent: String,
        child: String,
        time_ns: i64,
        gap_ns: u64,
        first_ns: i64,
        last_ns: i64,
    },
    /// A lookup time after an edge's last sample (beyond the extrapolation tolerance).
    #[error(
        "transform {parent} -> {child}: time {time_ns} ns is {gap_ns} ns after its last sample (samples from {first_ns} to {last_ns} ns)"
    )]
    AfterLast {
        parent: String,
        child: String,
        time_ns: i64,
        gap_ns: u64,
        first_ns: i64,
        last_ns: i64,
    },
    /// Parents that lead back to a frame already walked.
    #[error("frame \"{frame}\": walking up its parents loops (more than {MAX_DEPTH} steps)")]
    Loop { frame: String },
    /// A transform that is not taken (non-finite, denormalised quaternion, bad frame names).
    #[error("transform \"{parent}\" -> \"{child}\" at {stamp_ns} ns rejected: {reason}")]
    Rejected {
        parent: String,
        child: String,
        stamp_ns: i64,
        reason: String,
    },
}

/// Whether a transform came from `/tf_static` (valid at all times) or `/tf`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TfKind {
    Static,
    Dynamic,
}

/// What building the buffer skipped or noticed, without stopping.
#[derive(Debug, Default)]
pub struct TfReport {
    /// `/tf` and `/tf_static` messages read.
    pub messages: u64,
    /// Transforms taken.
    pub transforms: u64,
    /// Transforms rejected (see [`TfError::Rejected`]); the first one is kept.
    pub rejected: u64,
    pub first_rejected: Option<TfError>,
    /// Messages that did not decode; the first error is kept.
    pub undecodable: u64,
    pub first_undecodable: Option<SyncError>,
    /// Dynamic samples replaced by a later one with the same stamp on the same edge.
    pub repeated_stamps: u64,
    /// Frames given more than one parent: child → its parents.
    pub two_parents: BTreeMap<String, BTreeSet<String>>,
}

/// One dynamic sample: `parent_from_child` at `stamp_ns`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    stamp_ns: i64,
    translation: Vector3<f64>,
    rotation: UnitQuaternion<f64>,
}

#[derive(Debug, Clone)]
enum EdgeData {
    Static {
        stamp_ns: i64,
        parent_from_child: Isometry3<f64>,
    },
    /// Sorted by stamp, one sample per stamp (while `sorted`).
    Dynamic { samples: Vec<Sample>, sorted: bool },
}

/// A parent → child edge (stored with the child).
#[derive(Debug, Clone)]
struct Edge {
    parent: usize,
    data: EdgeData,
}

impl Edge {
    fn kind(&self) -> TfKind {
        match self.data {
            EdgeData::Static { .. } => TfKind::Static,
            EdgeData::Dynamic { .. } => TfKind::Dynamic,
        }
    }

    /// The stamp of the latest write at or before `time_ns` (static: its stamp), if any.
    fn written_at_or_before(&self, time_ns: i64) -> Option<i64> {
        match &self.data {
            // Valid at every time, but written (for last-writer-wins) at its stamp.
            EdgeData::Static { stamp_ns, .. } => Some(if *stamp_ns <= time_ns {
                *stamp_ns
            } else {
                i64::MIN
            }),
            EdgeData::Dynamic { samples, .. } => {
                let i = samples.partition_point(|s| s.stamp_ns <= time_ns);
                i.checked_sub(1).map(|i| samples[i].stamp_ns)
            }
        }
    }

    /// Whether a lookup at `time_ns` is answered by this edge.
    fn covers(&self, time_ns: i64, tolerance_ns: i64) -> bool {
        match &self.data {
            EdgeData::Static { .. } => true,
            EdgeData::Dynamic { samples, .. } => match (samples.first(), samples.last()) {
                (Some(first), Some(last)) => {
                    let t = i128::from(time_ns);
                    let tol = i128::from(tolerance_ns.max(0));
                    t >= i128::from(first.stamp_ns) - tol && t <= i128::from(last.stamp_ns) + tol
                }
                _ => false,
            },
        }
    }

    fn last_stamp(&self) -> i64 {
        match &self.data {
            EdgeData::Static { stamp_ns, .. } => *stamp_ns,
            EdgeData::Dynamic { samples, .. } => samples.last().map_or(i64::MIN, |s| s.stamp_ns),
        }
    }
}

/// Every transform of a recording, by frame; see the module doc for the conventions.
#[derive(Debug, Default)]
pub struct TfBuffer {
    options: TfOptions,
    names: Vec<String>,
    ids: BTreeMap<String, usize>,
    /// Per frame, the edges to its parents (usually zero or one).
    parents: Vec<Vec<Edge>>,
    report: TfReport,
}

impl TfBuffer {
    /// An empty buffer.
    pub fn new(options: TfOptions) -> Self {
        Self {
            options,
            ..Self::default()
        }
    }

    /// The buffer of a recording's `options.tf_topic` and `options.tf_static_topic`
    /// (`tf2_msgs/TFMessage`). Rejected transforms and undecodable messages are counted in
    /// [`TfBuffer::report`]; a read error of the recording is the error.
    pub fn from_recording(rec: &Recording, options: TfOptions) -> Result<Self, SyncError> {
        Self::from_recording_and(rec, options, &[], |_, _, _| Ok(()))
    }

    /// [`TfBuffer::from_recording`], handing every message of `also` (other topics) to `visit`
    /// (channel index, log time, data) in the same pass over the recording.
    pub fn from_recording_and(
        rec: &Recording,
        options: TfOptions,
        also: &[String],
        mut visit: impl FnMut(usize, i64, &[u8]) -> Result<(), SyncError>,
    ) -> Result<Self, SyncError> {
        let mut buffer = Self::new(options);
        let topics = [
            buffer.options.tf_topic.clone(),
            buffer.options.tf_static_topic.clone(),
        ];
        let mut formats = Vec::with_capacity(rec.channels().len());
        for ch in rec.channels() {
            let wanted = topics.contains(&ch.topic);
            if wanted && !is_type(&ch.message_type, TfMessage::TYPE_NAME) {
                return Err(SyncError::WrongType {
                    path: rec.path().to_path_buf(),
                    topic: ch.topic.clone(),
                    found: ch.message_type.clone(),
                    expected: TfMessage::TYPE_NAME,
                });
            }
            formats.push(if wanted {
                Some(wire_format(rec, ch)?)
            } else {
                None
            });
        }
        let mut wanted = topics.to_vec();
        wanted.extend(also.iter().cloned());
        let filter = ReadFilter {
            topics: wanted,
            ..ReadFilter::all()
        };
        rec.messages(&filter).try_for_each_ref(|m| {
            let ch = &rec.channels()[m.channel];
            let Some(Some(format)) = formats.get(m.channel) else {
                return visit(m.channel, m.log_time_ns, m.data);
            };
            buffer.report.messages += 1;
            match TfMessage::decode(m.data, *format) {
                Ok(msg) => {
                    let kind = if ch.topic == buffer.options.tf_static_topic {
                        TfKind::Static
                    } else {
                        TfKind::Dynamic
                    };
                    for t in &msg.transforms {
                        buffer.take(t, kind, false);
                    }
                }
                Err(error) => {
                    buffer.report.undecodable += 1;
                    buffer
                        .report
                        .first_undecodable
                        .get_or_insert_with(|| SyncError::Decode {
                            path: rec.path().to_path_buf(),
                            topic: ch.topic.clone(),
                            log_time_ns: m.log_time_ns,
                            error: Box::new(error),
                        });
                }
            }
            Ok(())
        })?;
        buffer.sort_samples();
        Ok(buffer)
    }

    /// Adds one transform (kept sorted as it goes: cheap for transforms in stamp order).
    pub fn insert(&mut self, t: &TransformStamped, kind: TfKind) -> Result<(), TfError> {
        match self.take(t, kind, true) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// What building the buffer skipped or noticed.
    pub fn report(&self) -> &TfReport {
        &self.report
    }

    pub fn options(&self) -> &TfOptions {
        &self.options
    }

    /// The frames the buffer knows, sorted by name.
    pub fn frames(&self) -> impl Iterator<Item = &str> {
        self.ids.keys().map(String::as_str)
    }

    /// The first and last stamp of the dynamic edge `parent -> child`, if there is one.
    pub fn edge_range(&self, parent: &str, child: &str) -> Option<(i64, i64)> {
        let (p, c) = (*self.ids.get(parent)?, *self.ids.get(child)?);
        self.parents[c].iter().find_map(|e| match &e.data {
            EdgeData::Dynamic { samples, .. } if e.parent == p => {
                Some((samples.first()?.stamp_ns, samples.last()?.stamp_ns))
            }
            _ => None,
        })
    }

    /// `target_from_source` at `time_ns`: maps coordinates in `source` into `target` (tf2's
    /// `lookupTransform(target, source, time)`).
    pub fn lookup(
        &self,
        target: &str,
        source: &str,
        time_ns: i64,
    ) -> Result<Isometry3<f64>, TfError> {
        let target_id = self.id(target)?;
        let source_id = self.id(source)?;
        if target_id == source_id {
            return Ok(Isometry3::identity());
        }
        let target_chain = self.chain_up(target_id, time_ns)?;
        let source_chain = self.chain_up(source_id, time_ns)?;
        let (target_root, source_root) = (last(&target_chain), last(&source_chain));
        if target_root != source_root {
            return Err(TfError::NotConnected {
                target_frame: target.to_owned(),
                target_root: self.names[target_root].clone(),
                source_frame: source.to_owned(),
                source_root: self.names[source_root].clone(),
            });
        }
        let Some(below) = source_chain.iter().position(|f| target_chain.contains(f)) else {
            // Unreachable: both chains end at the same root.
            return Err(TfError::NotConnected {
                target_frame: target.to_owned(),
                target_root: self.names[target_root].clone(),
                source_frame: source.to_owned(),
                source_root: self.names[source_root].clone(),
            });
        };
        let ancestor = source_chain[below];
        let above_target = target_chain
            .iter()
            .position(|&f| f == ancestor)
            .unwrap_or(0);
        let ancestor_from_source = self.compose_up(&source_chain[..=below], time_ns)?;
        let ancestor_from_target = self.compose_up(&target_chain[..=above_target], time_ns)?;
        Ok(ancestor_from_target.inverse() * ancestor_from_source)
    }

    fn id(&self, frame: &str) -> Result<usize, TfError> {
        self.ids
            .get(frame)
            .copied()
            .ok_or_else(|| TfError::UnknownFrame {
                frame: frame.to_owned(),
                known: self.known_frames(),
            })
    }

    fn known_frames(&self) -> String {
        let mut list: Vec<&str> = self.frames().take(LISTED_FRAMES).collect();
        if list.is_empty() {
            return "none".to_owned();
        }
        let more = self.ids.len().saturating_sub(LISTED_FRAMES);
        let more = (more > 0).then(|| format!("and {more} more"));
        list.extend(more.as_deref());
        list.join(", ")
    }

    /// `frame`, its parent, its parent's parent, ... up to the root, at `time_ns`.
    fn chain_up(&self, frame: usize, time_ns: i64) -> Result<Vec<usize>, TfError> {
        let mut chain = vec![frame];
        let mut at = frame;
        while let Some(edge) = self.parent_edge(at, time_ns) {
            if chain.len() > MAX_DEPTH || chain.contains(&edge.parent) {
                return Err(TfError::Loop {
                    frame: self.names[frame].clone(),
                });
            }
            at = edge.parent;
            chain.push(at);
        }
        Ok(chain)
    }

    /// `chain[last]_from_chain[0]`, composing each frame's edge to the next.
    fn compose_up(&self, chain: &[usize], time_ns: i64) -> Result<Isometry3<f64>, TfError> {
        let mut top_from_frame = Isometry3::identity();
        for pair in chain.windows(2) {
            let edge = self
                .parent_edge(pair[0], time_ns)
                .filter(|e| e.parent == pair[1]);
            let Some(edge) = edge else {
                return Err(TfError::Loop {
                    frame: self.names[pair[0]].clone(),
                });
            };
            top_from_frame = self.edge_at(edge, pair[0], time_ns)? * top_from_frame;
        }
        Ok(top_from_frame)
    }

    /// The edge to `frame`'s parent at `time_ns`: its only one, or among several, one that
    /// covers the time and was written last (else the one written last).
    fn parent_edge(&self, frame: usize, time_ns: i64) -> Option<&Edge> {
        let edges = &self.parents[frame];
        if edges.len() <= 1 {
            return edges.first();
        }
        let tol = self.options.extrapolation_ns;
        edges
            .iter()
            .filter(|e| e.covers(time_ns, tol))
            .max_by_key(|e| e.written_at_or_before(time_ns))
            .or_else(|| edges.iter().max_by_key(|e| e.last_stamp()))
    }

    /// `parent_from_child` of one edge at `time_ns`.
    fn edge_at(&self, edge: &Edge, child: usize, time_ns: i64) -> Result<Isometry3<f64>, TfError> {
        let samples = match &edge.data {
            EdgeData::Static {
                parent_from_child, ..
            } => return Ok(*parent_from_child),
            EdgeData::Dynamic { samples, .. } => samples,
        };
        let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
            return Err(self.out_of_range(edge.parent, child, time_ns, 0, 0, true));
        };
        let i = samples.partition_point(|s| s.stamp_ns < time_ns);
        let tol = i128::from(self.options.extrapolation_ns.max(0));
        // Outside the samples: the end sample held within the tolerance, else an error.
        let hold_end = |end, gap: i128, before: bool| {
            if gap <= tol {
                Ok(isometry(end))
            } else {
                Err(self.out_of_range(
                    edge.parent,
                    child,
                    time_ns,
                    first.stamp_ns,
                    last.stamp_ns,
                    before,
                ))
            }
        };
        if i == 0 {
            return hold_end(
                first,
                i128::from(first.stamp_ns) - i128::from(time_ns),
                true,
            );
        }
        let Some(next) = samples.get(i) else {
            return hold_end(last, i128::from(time_ns) - i128::from(last.stamp_ns), false);
        };
        if next.stamp_ns == time_ns {
            return Ok(isometry(next));
        }
        Ok(interpolate(&samples[i - 1], next, time_ns))
    }

    fn out_of_range(
        &self,
        parent: usize,
        child: usize,
        time_ns: i64,
        first_ns: i64,
        last_ns: i64,
        before: bool,
    ) -> TfError {
        let (parent, child) = (self.names[parent].clone(), self.names[child].clone());
        if before {
            TfError::BeforeFirst {
                parent,
                child,
                time_ns,
                gap_ns: gap(first_ns, time_ns),
                first_ns,
                last_ns,
            }
        } else {
            TfError::AfterLast {
                parent,
                child,
                time_ns,
                gap_ns: gap(time_ns, last_ns),
                first_ns,
                last_ns,
            }
        }
    }

    /// Validates and stores one transform; returns the rejection, which is also counted.
    /// `keep_sorted`: insert in place (else append and sort once at the end).
    fn take(&mut self, t: &TransformStamped, kind: TfKind, keep_sorted: bool) -> Option<TfError> {
        let sample = match validate(t) {
            Ok(s) => s,
            Err(e) => {
                self.report.rejected += 1;
                self.report.first_rejected.get_or_insert_with(|| e.clone());
                return Some(e);
            }
        };
        self.report.transforms += 1;
        let parent = self.intern(&t.header.frame_id);
        let child = self.intern(&t.child_frame_id);
        let edge = self.edge_mut(parent, child, kind, sample.stamp_ns);
        match &mut edge.data {
            EdgeData::Static {
                stamp_ns,
                parent_from_child,
            } => {
                *stamp_ns = sample.stamp_ns;
                *parent_from_child = isometry(&sample);
            }
            EdgeData::Dynamic { samples, sorted } => {
                let repeated = if keep_sorted && *sorted {
                    insert_sorted(samples, sample)
                } else {
                    *sorted &= samples.last().is_none_or(|l| l.stamp_ns < sample.stamp_ns);
                    samples.push(sample);
                    false
                };
                self.report.repeated_stamps += u64::from(repeated);
            }
        }
        None
    }

    /// The edge `parent -> child` of `kind`, made if new (and a second parent noted).
    fn edge_mut(&mut self, parent: usize, child: usize, kind: TfKind, stamp_ns: i64) -> &mut Edge {
        let edges = &self.parents[child];
        if let Some(i) = edges
            .iter()
            .position(|e| e.parent == parent && e.kind() == kind)
        {
            return &mut self.parents[child][i];
        }
        if edges.iter().any(|e| e.parent != parent) {
            let all = edges
                .iter()
                .map(|e| self.names[e.parent].clone())
                .chain([self.names[parent].clone()]);
            self.report
                .two_parents
                .entry(self.names[child].clone())
                .or_default()
                .extend(all);
        }
        let data = match kind {
            TfKind::Static => EdgeData::Static {
                stamp_ns,
                parent_from_child: Isometry3::identity(),
            },
            TfKind::Dynamic => EdgeData::Dynamic {
                samples: Vec::new(),
                sorted: true,
            },
        };
        let edges = &mut self.parents[child];
        edges.push(Edge { parent, data });
        let last = edges.len() - 1;
        &mut edges[last]
    }

    fn intern(&mut self, frame: &str) -> usize {
        if let Some(&id) = self.ids.get(frame) {
            return id;
        }
        let id = self.names.len();
        self.names.push(frame.to_owned());
        self.ids.insert(frame.to_owned(), id);
        self.parents.push(Vec::new());
        id
    }

    /// Sorts every edge appended out of order; equal stamps keep the last written.
    fn sort_samples(&mut self) {
        let mut repeated = 0;
        for edge in self.parents.iter_mut().flatten() {
            if let EdgeData::Dynamic { samples, sorted } = &mut edge.data
                && !*sorted
            {
                repeated += sort_last_wins(samples);
                *sorted = true;
            }
        }
        self.report.repeated_stamps += repeated;
    }
}

/// `later - earlier` for `later > earlier` (any two `i64` differ by less than `2^64`).
fn gap(later: i64, earlier: i64) -> u64 {
    u64::try_from(i128::from(later) - i128::from(earlier)).unwrap_or(u64::MAX)
}

fn last(chain: &[usize]) -> usize {
    chain.last().copied().unwrap_or(0)
}

/// Inserts `sample` at its stamp; a sample already there is replaced (returns true).
fn insert_sorted(samples: &mut Vec<Sample>, sample: Sample) -> bool {
    let i = samples.partition_point(|s| s.stamp_ns < sample.stamp_ns);
    match samples.get_mut(i) {
        Some(s) if s.stamp_ns == sample.stamp_ns => {
            *s = sample;
            true
        }
        _ => {
            samples.insert(i, sample);
            false
        }
    }
}

/// Stable sort by stamp, then keep the last written of each stamp; returns how many were
/// dropped.
fn sort_last_wins(samples: &mut Vec<Sample>) -> u64 {
    samples.sort_by_key(|s| s.stamp_ns);
    let before = samples.len();
    samples.reverse();
    // `dedup_by_key` keeps the first of a run: after the reverse, the last written.
    samples.dedup_by_key(|s| s.stamp_ns);
    samples.reverse();
    (before - samples.len()) as u64
}

/// A transform checked as tf2 checks it, its quaternion normalised.
fn validate(t: &TransformStamped) -> Result<Sample, TfError> {
    let reject = |reason: String| TfError::Rejected {
        parent: t.header.frame_id.clone(),
        child: t.child_frame_id.clone(),
        stamp_ns: t.header.stamp_nanos,
        reason,
    };
    if t.header.frame_id.is_empty() || t.child_frame_id.is_empty() {
        return Err(reject("an empty frame name".into()));
    }
    if t.header.frame_id == t.child_frame_id {
        return Err(reject("a frame cannot be its own parent".into()));
    }
    if !t.translation.iter().all(|v| v.is_finite()) {
        return Err(reject(format!(
            "translation {:?} is not finite",
            t.translation
        )));
    }
    let [x, y, z, w] = t.rotation;
    let q = Quaternion::new(w, x, y, z);
    let norm2 = q.norm_squared();
    if !norm2.is_finite() || !t.rotation.iter().all(|v| v.is_finite()) {
        return Err(reject(format!("rotation {:?} is not finite", t.rotation)));
    }
    if (norm2 - 1.0).abs() > QUATERNION_NORM2_TOLERANCE {
        return Err(reject(format!(
            "rotation {:?} is not a unit quaternion (squared norm {norm2})",
            t.rotation
        )));
    }
    Ok(Sample {
        stamp_ns: t.header.stamp_nanos,
        translation: Vector3::from(t.translation),
        rotation: UnitQuaternion::from_quaternion(q),
    })
}

fn isometry(s: &Sample) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(s.translation), s.rotation)
}

/// The pose between two samples at `time_ns` (strictly between their stamps): translation
/// linear, rotation slerp along the shortest path.
fn interpolate(a: &Sample, b: &Sample, time_ns: i64) -> Isometry3<f64> {
    let span = (i128::from(b.stamp_ns) - i128::from(a.stamp_ns)) as f64;
    let ratio = (i128::from(time_ns) - i128::from(a.stamp_ns)) as f64 / span;
    let translation = a.translation + (b.translation - a.translation) * ratio;
    Isometry3::from_parts(
        Translation3::from(translation),
        slerp(&a.rotation, &b.rotation, ratio),
    )
}

/// Slerp on the shortest path; nearly equal rotations (where slerp's `sin` vanishes) are
/// interpolated linearly and renormalised, which agrees with slerp there.
pub(crate) fn slerp(
    a: &UnitQuaternion<f64>,
    b: &UnitQuaternion<f64>,
    ratio: f64,
) -> UnitQuaternion<f64> {
    a.try_slerp(b, ratio, 1e-12).unwrap_or_else(|| {
        let b = if a.coords.dot(&b.coords) < 0.0 {
            -b.into_inner()
        } else {
            b.into_inner()
        };
        UnitQuaternion::new_normalize(a.into_inner().lerp(&b, ratio))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::Header;
    use std::f64::consts::PI;

    fn tf(parent: &str, child: &str, stamp: i64, xyz: [f64; 3], yaw: f64) -> TransformStamped {
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        TransformStamped {
            header: Header {
                stamp_nanos: stamp,
                frame_id: parent.into(),
                seq: None,
            },
            child_frame_id: child.into(),
            translation: xyz,
            rotation: [q.i, q.j, q.k, q.w],
        }
    }

    fn buffer(transforms: &[(TransformStamped, TfKind)]) -> TfBuffer {
        let mut b = TfBuffer::new(TfOptions::default());
        for (t, k) in transforms {
            b.insert(t, *k).expect("valid transform");
        }
        b
    }

    fn close(a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
        (a.translation.vector - b.translation.vector).norm() < 1e-12
            && a.rotation.angle_to(&b.rotation) < 1e-12
    }

    #[test]
    fn halfway_between_two_samples_is_the_mean_translation_and_half_the_turn() {
        let b = buffer(&[
            (tf("a", "b", 100, [0.0, 0.0, 0.0], 0.0), TfKind::Dynamic),
            (
                tf("a", "b", 200, [2.0, 4.0, 0.0], PI / 2.0),
                TfKind::Dynamic,
            ),
        ]);
        let got = b.lookup("a", "b", 150).unwrap();
        let want = Isometry3::from_parts(
            Translation3::new(1.0, 2.0, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, PI / 4.0),
        );
        assert!(close(&got, &want), "{got}");
    }

    #[test]
    fn the_inverse_lookup_is_the_inverse() {
        let b = buffer(&[
            (tf("a", "b", 0, [1.0, 0.0, 0.0], 0.3), TfKind::Static),
            (tf("b", "c", 0, [0.0, 1.0, 0.0], 0.0), TfKind::Dynamic),
            (tf("b", "c", 10, [0.0, 2.0, 0.5], 1.0), TfKind::Dynamic),
        ]);
        let ac = b.lookup("a", "c", 7).unwrap();
        let ca = b.lookup("c", "a", 7).unwrap();
        assert!(close(&(ac * ca), &Isometry3::identity()));
        // a_from_c = a_from_b * b_from_c.
        let ab = b.lookup("a", "b", 7).unwrap();
        let bc = b.lookup("b", "c", 7).unwrap();
        assert!(close(&ac, &(ab * bc)));
    }

    #[test]
    fn siblings_chain_through_their_common_parent_only() {
        // root -> mid is dynamic with one sample at 5; below mid two static siblings. A lookup
        // between the siblings at time 1000 must not need root -> mid.
        let b = buffer(&[
            (tf("root", "mid", 5, [9.0, 0.0, 0.0], 0.0), TfKind::Dynamic),
            (tf("mid", "x", 0, [1.0, 0.0, 0.0], 0.0), TfKind::Static),
            (tf("mid", "y", 0, [0.0, 1.0, 0.0], PI), TfKind::Static),
        ]);
        let x_from_y = b.lookup("x", "y", 1000).unwrap();
        let p = x_from_y * nalgebra::Point3::origin();
        assert!(
            (p.coords - Vector3::new(-1.0, 1.0, 0.0)).norm() < 1e-12,
            "{p}"
        );
        assert!(matches!(
            b.lookup("root", "y", 1000),
            Err(TfError::AfterLast { .. })
        ));
    }

    #[test]
    fn end_stamps_hit_exactly_and_the_tolerance_holds_the_end_sample() {
        let samples = [
            (tf("a", "b", 100, [1.0, 0.0, 0.0], 0.0), TfKind::Dynamic),
            (tf("a", "b", 200, [2.0, 0.0, 0.0], 0.0), TfKind::Dynamic),
        ];
        let b = buffer(&samples);
        assert_eq!(b.lookup("a", "b", 100).unwrap().translation.x, 1.0);
        assert_eq!(b.lookup("a", "b", 200).unwrap().translation.x, 2.0);
        assert_eq!(
            b.lookup("a", "b", 99).unwrap_err().to_string(),
            "transform a -> b: time 99 ns is 1 ns before its first sample (samples from 100 to 200 ns)"
        );
        assert_eq!(
            b.lookup("a", "b", 203).unwrap_err().to_string(),
            "transform a -> b: time 203 ns is 3 ns after its last sample (samples from 100 to 200 ns)"
        );
        let mut tolerant = TfBuffer::new(TfOptions {
            extrapolation_ns: 3,
            ..TfOptions::default()
        });
        for (t, k) in &samples {
            tolerant.insert(t, *k).unwrap();
        }
        assert_eq!(tolerant.lookup("a", "b", 203).unwrap().translation.x, 2.0);
        assert_eq!(tolerant.lookup("a", "b", 97).unwrap().translation.x, 1.0);
        assert!(tolerant.lookup("a", "b", 204).is_err());
    }

    #[test]
    fn extreme_times_are_errors_not_overflows() {
        let b = buffer(&[(tf("a", "b", 0, [0.0; 3], 0.0), TfKind::Dynamic)]);
        for t in [i64::MIN, i64::MAX] {
            assert!(b.lookup("a", "b", t).is_err());
        }
        let mut wide = TfBuffer::new(TfOptions {
            extrapolation_ns: i64::MAX,
            ..TfOptions::default()
        });
        wide.insert(&tf("a", "b", i64::MIN, [0.0; 3], 0.0), TfKind::Dynamic)
            .unwrap();
        wide.insert(
            &tf("a", "b", i64::MAX, [1.0, 0.0, 0.0], 0.0),
            TfKind::Dynamic,
        )
        .unwrap();
        let mid = wide.lookup("a", "b", 0).unwrap();
        assert!((mid.translation.x - 0.5).abs() < 1e-9);
    }

    #[test]
    fn bad_transforms_are_rejected_with_their_reason() {
        let mut b = TfBuffer::new(TfOptions::default());
        let mut nan = tf("a", "b", 1, [0.0; 3], 0.0);
        nan.rotation = [f64::NAN, 0.0, 0.0, 1.0];
        assert_eq!(
            b.insert(&nan, TfKind::Dynamic).unwrap_err().to_string(),
            "transform \"a\" -> \"b\" at 1 ns rejected: rotation [NaN, 0.0, 0.0, 1.0] is not finite"
        );
        let mut zero = tf("a", "b", 1, [0.0; 3], 0.0);
        zero.rotation = [0.0; 4];
        assert!(matches!(
            b.insert(&zero, TfKind::Dynamic),
            Err(TfError::Rejected { .. })
        ));
        let mut inf = tf("a", "b", 1, [0.0; 3], 0.0);
        inf.translation[2] = f64::INFINITY;
        assert!(b.insert(&inf, TfKind::Static).is_err());
        assert!(
            b.insert(&tf("a", "a", 1, [0.0; 3], 0.0), TfKind::Static)
                .is_err()
        );
        assert!(
            b.insert(&tf("", "a", 1, [0.0; 3], 0.0), TfKind::Static)
                .is_err()
        );
        assert_eq!(b.report().rejected, 5);
        assert_eq!(b.frames().count(), 0, "nothing rejected is known");
    }

    #[test]
    fn a_slightly_denormalised_quaternion_is_normalised() {
        let mut t = tf("a", "b", 1, [0.0; 3], 0.0);
        t.rotation = [0.0, 0.0, 0.0, 1.004];
        let b = buffer(&[(t, TfKind::Static)]);
        let r = b.lookup("a", "b", 0).unwrap().rotation;
        assert!((r.into_inner().norm() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_repeated_stamp_keeps_the_last_written() {
        let mut b = buffer(&[
            (tf("a", "b", 10, [1.0, 0.0, 0.0], 0.0), TfKind::Dynamic),
            (tf("a", "b", 20, [2.0, 0.0, 0.0], 0.0), TfKind::Dynamic),
        ]);
        b.insert(&tf("a", "b", 10, [5.0, 0.0, 0.0], 0.0), TfKind::Dynamic)
            .unwrap();
        assert_eq!(b.lookup("a", "b", 10).unwrap().translation.x, 5.0);
        assert_eq!(b.report().repeated_stamps, 1);
        let mut samples: Vec<Sample> = [30, 10, 30, 20, 10]
            .iter()
            .enumerate()
            .map(|(i, &stamp_ns)| Sample {
                stamp_ns,
                translation: Vector3::new(i as f64, 0.0, 0.0),
                rotation: UnitQuaternion::identity(),
            })
            .collect();
        assert_eq!(sort_last_wins(&mut samples), 2);
        let kept: Vec<(i64, f64)> = samples
            .iter()
            .map(|s| (s.stamp_ns, s.translation.x))
            .collect();
        assert_eq!(kept, [(10, 4.0), (20, 3.0), (30, 2.0)]);
    }

    #[test]
    fn a_second_parent_is_reported_and_the_latest_written_wins() {
        let b = buffer(&[
            (tf("p1", "c", 0, [1.0, 0.0, 0.0], 0.0), TfKind::Dynamic),
            (tf("p1", "c", 100, [1.0, 0.0, 0.0], 0.0), TfKind::Dynamic),
            (tf("p2", "c", 50, [2.0, 0.0, 0.0], 0.0), TfKind::Dynamic),
            (tf("p2", "c", 100, [2.0, 0.0, 0.0], 0.0), TfKind::Dynamic),
        ]);
        let parents: Vec<&str> = b.report().two_parents["c"]
            .iter()
            .map(String::as_str)
            .collect();
        assert_eq!(parents, ["p1", "p2"]);
        // At 20 only p1 covers the time; at 60 p2's sample at 50 is the latest write.
        assert!(b.lookup("p1", "c", 20).is_ok());
        assert!(matches!(
            b.lookup("p2", "c", 20),
            Err(TfError::NotConnected { .. })
        ));
        assert!(b.lookup("p2", "c", 60).is_ok());
    }

    #[test]
    fn a_static_second_parent_wins_only_once_written() {
        let b = buffer(&[
            (tf("p2", "c", 0, [2.0, 0.0, 0.0], 0.0), TfKind::Dynamic),
            (tf("p2", "c", 2000, [2.0, 0.0, 0.0], 0.0), TfKind::Dynamic),
            (tf("p1", "c", 1000, [1.0, 0.0, 0.0], 0.0), TfKind::Static),
        ]);
        assert!(b.lookup("p2", "c", 500).is_ok());
        assert!(b.lookup("p1", "c", 500).is_err());
        assert!(b.lookup("p1", "c", 1500).is_ok());
        assert!(b.lookup("p2", "c", 1500).is_err());
    }

    #[test]
    fn a_loop_of_parents_is_an_error() {
        let b = buffer(&[
            (tf("a", "b", 0, [0.0; 3], 0.0), TfKind::Static),
            (tf("b", "a", 0, [0.0; 3], 0.0), TfKind::Static),
            (tf("b", "c", 0, [0.0; 3], 0.0), TfKind::Static),
        ]);
        assert!(matches!(b.lookup("c", "b", 0), Err(TfError::Loop { .. })));
    }

    #[test]
    fn unknown_frames_list_a_few_known_ones() {
        let mut b = TfBuffer::new(TfOptions::default());
        assert_eq!(
            b.lookup("x", "y", 0).unwrap_err().to_string(),
            "unknown frame \"x\" (known frames: none)"
        );
        for i in 0..10 {
            b.insert(
                &tf("root", &format!("f{i}"), 0, [0.0; 3], 0.0),
                TfKind::Static,
            )
            .unwrap();
        }
        assert_eq!(
            b.lookup("root", "nope", 0).unwrap_err().to_string(),
            "unknown frame \"nope\" (known frames: f0, f1, f2, f3, f4, f5, f6, f7, and 3 more)"
        );
    }

    #[test]
    fn slerp_takes_the_shortest_path_and_survives_equal_and_opposite_signs() {
        let a = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.1);
        let b = UnitQuaternion::new_unchecked(-a.into_inner());
        let m = slerp(&a, &b, 0.5);
        assert!(m.angle_to(&a) < 1e-12);
        assert!(slerp(&a, &a, 0.3).angle_to(&a) < 1e-12);
        let c = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.1 + 3.0);
        let half = slerp(&a, &c, 0.5);
        assert!((half.angle_to(&a) - 1.5).abs() < 1e-12);
    }
}
