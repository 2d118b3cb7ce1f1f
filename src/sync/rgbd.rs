//! Colour and depth frames paired by header stamp, and each frame's intrinsics from its
//! CameraInfo.
//!
//! Two steps, so that pairing never decodes pixels:
//!
//! 1. [`RgbdIndex::build`] reads the image topics' headers (a raw `Image` is read with its
//!    pixels borrowed, not copied; a `CompressedImage` is not decompressed) and every
//!    CameraInfo, and pairs each colour frame with the depth frame nearest in header stamp
//!    within [`RgbdOptions::tolerance_ns`] ([`pair_by_stamp`], a pure function over
//!    [`FrameMeta`]). A depth frame serves one colour frame at most: when two want it, the
//!    nearer in stamp keeps it. What is left unpaired is listed and counted
//!    ([`PairingReport`]).
//! 2. [`RgbdIndex::decode_pair`] (one pair, random access by log time) or
//!    [`RgbdIndex::decode_pairs`] (all of them in one streaming pass) turns pairs into pixels
//!    through [`crate::msg`].
//!
//! Intrinsics ([`RgbdIndex::intrinsics`]): the CameraInfo on the frame's info topic with the
//! same `frame_id` and the nearest stamp ([`IntrinsicsPolicy::Nearest`], the default), or the
//! latest one stamped at or before the frame ([`IntrinsicsPolicy::LatestBefore`]). CameraInfo
//! messages that repeat the previous one (all but the stamp) are stored once.

use crate::model::camera::{CameraError, PinholeCamera};
use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

use crate::ingest::{Channel, MessageRef, ReadFilter, Recording};
use crate::model::names::topics;
use crate::msg::{
    CameraInfo, CompressedImage, Image, ImageView, Pixels, TypedMessage, WireFormat,
    compressed_pixels, raw_pixels_view,
};

use super::error::{SyncError, is_type, wire_format};

/// Where the frames are and how close in time a pair must be.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbdOptions {
    pub color_topic: String,
    pub depth_topic: String,
    pub color_info_topic: String,
    pub depth_info_topic: String,
    /// Largest header-stamp difference of a pair, ns (default 10 ms: under a third of a
    /// 30 Hz frame period).
    pub tolerance_ns: i64,
    pub intrinsics: IntrinsicsPolicy,
}

impl Default for RgbdOptions {
    fn default() -> Self {
        Self {
            color_topic: topics::COLOR.to_owned(),
            depth_topic: topics::DEPTH.to_owned(),
            color_info_topic: topics::COLOR_INFO.to_owned(),
            depth_info_topic: topics::DEPTH_INFO.to_owned(),
            tolerance_ns: 10_000_000,
            intrinsics: IntrinsicsPolicy::Nearest,
        }
    }
}

/// Which CameraInfo gives a frame its intrinsics (always one with the frame's `frame_id`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IntrinsicsPolicy {
    /// The nearest in header stamp (ties: the earlier).
    #[default]
    Nearest,
    /// The latest stamped at or before the frame.
    LatestBefore,
}

/// The serialized form of an image topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageKind {
    /// `sensor_msgs/Image`.
    Raw,
    /// `sensor_msgs/CompressedImage` (JPEG, PNG, compressedDepth).
    Compressed,
}

/// One image message as pairing sees it: where it is and when, not its pixels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameMeta {
    /// Index into [`Recording::channels`].
    pub channel: usize,
    pub log_time_ns: i64,
    /// Among the messages of this channel with this log time, which one (0 for the first).
    pub rank: u32,
    /// The header stamp, ns.
    pub stamp_ns: i64,
    pub frame_id: Arc<str>,
    pub kind: ImageKind,
}

/// A colour frame and the depth frame paired with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbdPair {
    pub color: FrameMeta,
    pub depth: FrameMeta,
}

impl RgbdPair {
    /// Colour stamp minus depth stamp, ns.
    pub fn stamp_gap_ns(&self) -> i128 {
        i128::from(self.color.stamp_ns) - i128::from(self.depth.stamp_ns)
    }
}

/// Why a colour frame has no depth frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unpaired {
    /// No depth frame within the tolerance.
    NoDepthInTolerance,
    /// Its nearest depth frame went to a colour frame nearer in stamp.
    DepthTaken,
}

/// The result of pairing: pairs by colour stamp, and what was left.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Pairing {
    /// Sorted by colour stamp (ties: log order).
    pub pairs: Vec<RgbdPair>,
    /// Colour frames without depth, with the reason, in colour stamp order.
    pub unpaired_color: Vec<(FrameMeta, Unpaired)>,
    /// Depth frames no colour frame took, in stamp order.
    pub unpaired_depth: Vec<FrameMeta>,
}

/// Counts of one [`RgbdIndex::build`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PairingReport {
    pub color_frames: usize,
    pub depth_frames: usize,
    pub paired: usize,
    pub unpaired_color: usize,
    pub unpaired_depth: usize,
    pub camera_infos: usize,
    /// Image and CameraInfo messages that did not decode (skipped; the first error is kept,
    /// [`RgbdIndex::first_undecodable`]).
    pub undecodable: usize,
    /// Distinct CameraInfo contents stored (all but the stamp).
    pub distinct_camera_infos: usize,
    /// Largest |colour stamp − depth stamp| over the pairs, ns.
    pub max_gap_ns: i128,
}

/// A frame's camera, from its CameraInfo: the shared pinhole model ([`PinholeCamera`], from `K`,
/// `width` and `height`), and what that model leaves out (the distortion the driver reported,
/// the frame and the stamp).
#[derive(Debug, Clone, PartialEq)]
pub struct Intrinsics {
    pub camera: PinholeCamera,
    pub distortion_model: String,
    pub distortion: Vec<f64>,
    pub frame_id: String,
    /// The CameraInfo's stamp, ns.
    pub stamp_ns: i64,
}

/// The CameraInfos of one topic, by frame id: (stamp, index into `distinct`) sorted by stamp.
#[derive(Debug, Default)]
struct InfoSeries {
    topic: String,
    distinct: Vec<CameraInfo>,
    by_frame: BTreeMap<Arc<str>, Vec<(i64, usize)>>,
    count: usize,
}

impl InfoSeries {
    fn push(&mut self, mut info: CameraInfo, frame_id: Arc<str>) {
        let stamp_ns = info.header.stamp_nanos;
        info.header.stamp_nanos = 0;
        info.header.seq = None;
        let series = self.by_frame.entry(frame_id).or_default();
        let same_as_last = series
            .last()
            .is_some_and(|&(_, i)| self.distinct[i] == info);
        let index = match series.last() {
            Some(&(_, i)) if same_as_last => i,
            _ => {
                self.distinct.push(info);
                self.distinct.len() - 1
            }
        };
        series.push((stamp_ns, index));
        self.count += 1;
    }

    fn sort(&mut self) {
        for series in self.by_frame.values_mut() {
            series.sort_by_key(|&(stamp, _)| stamp);
        }
    }

    /// The CameraInfo for a frame of `frame_id` at `stamp_ns`, and its stamp.
    fn find(
        &self,
        frame_id: &str,
        stamp_ns: i64,
        policy: IntrinsicsPolicy,
    ) -> Option<(&CameraInfo, i64)> {
        let series = self.by_frame.get(frame_id)?;
        let after = series.partition_point(|&(s, _)| s <= stamp_ns);
        let at = match policy {
            IntrinsicsPolicy::LatestBefore => after.checked_sub(1)?,
            IntrinsicsPolicy::Nearest => nearest(series, after, stamp_ns, |&(s, _)| s)?,
        };
        let (stamp, index) = series[at];
        Some((&self.distinct[index], stamp))
    }
}

/// Of `sorted[after - 1]` (the last at or before `t`) and `sorted[after]` (the first after),
/// the nearer to `t` (ties: the earlier).
fn nearest<T>(sorted: &[T], after: usize, t: i64, stamp: impl Fn(&T) -> i64) -> Option<usize> {
    let gap = |i: usize| (i128::from(t) - i128::from(stamp(&sorted[i]))).abs();
    match (
        after.checked_sub(1),
        (after < sorted.len()).then_some(after),
    ) {
        (Some(b), Some(a)) => Some(if gap(b) <= gap(a) { b } else { a }),
        (b, a) => b.or(a),
    }
}

/// Pairs each colour frame with the depth frame nearest in stamp within `tolerance_ns`; a
/// depth frame goes to one colour frame at most, the nearer (ties: the earlier colour frame).
pub fn pair_by_stamp(color: &[FrameMeta], depth: &[FrameMeta], tolerance_ns: i64) -> Pairing {
    let mut color: Vec<&FrameMeta> = color.iter().collect();
    let mut depth: Vec<&FrameMeta> = depth.iter().collect();
    color.sort_by_key(|f| f.stamp_ns);
    depth.sort_by_key(|f| f.stamp_ns);
    let tolerance = i128::from(tolerance_ns.max(0));
    // Per colour frame: its nearest depth frame within the tolerance, and the gap.
    let wants: Vec<Option<(usize, i128)>> = color
        .iter()
        .map(|c| {
            let after = depth.partition_point(|d| d.stamp_ns <= c.stamp_ns);
            let d = nearest(&depth, after, c.stamp_ns, |d| d.stamp_ns)?;
            let gap = (i128::from(c.stamp_ns) - i128::from(depth[d].stamp_ns)).abs();
            (gap <= tolerance).then_some((d, gap))
        })
        .collect();
    // Per depth frame: the colour frame that keeps it.
    let mut keeper: Vec<Option<(usize, i128)>> = vec![None; depth.len()];
    for (c, want) in wants.iter().enumerate() {
        if let Some((d, gap)) = *want
            && keeper[d].is_none_or(|(_, kept_gap)| gap < kept_gap)
        {
            keeper[d] = Some((c, gap));
        }
    }
    let mut pairing = Pairing::default();
    for (c, want) in wants.iter().enumerate() {
        match *want {
            None => pairing
                .unpaired_color
                .push((color[c].clone(), Unpaired::NoDepthInTolerance)),
            Some((d, _)) if keeper[d].is_some_and(|(k, _)| k == c) => {
                pairing.pairs.push(RgbdPair {
                    color: color[c].clone(),
                    depth: depth[d].clone(),
                });
            }
            Some(_) => pairing
                .unpaired_color
                .push((color[c].clone(), Unpaired::DepthTaken)),
        }
    }
    pairing.unpaired_depth = keeper
        .iter()
        .zip(&depth)
        .filter(|(k, _)| k.is_none())
        .map(|(_, d)| (*d).clone())
        .collect();
    pairing
}

/// The frames of a recording's colour and depth topics, paired, with their CameraInfos.
#[derive(Debug)]
pub struct RgbdIndex {
    options: RgbdOptions,
    pairing: Pairing,
    report: PairingReport,
    color_infos: InfoSeries,
    depth_infos: InfoSeries,
    formats: Vec<Option<WireFormat>>,
    first_undecodable: Option<SyncError>,
}

/// Which of the four topics a channel carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Color(ImageKind),
    Depth(ImageKind),
    ColorInfo,
    DepthInfo,
}

/// Decoded pixels of one pair, with the stamps they were taken at.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbdFrame {
    pub color: Pixels,
    pub depth: Pixels,
    pub color_stamp_ns: i64,
    pub depth_stamp_ns: i64,
}

impl RgbdIndex {
    /// Reads the headers of `options`' image topics and every CameraInfo, and pairs them.
    /// A message that does not decode is skipped and counted ([`PairingReport::undecodable`]);
    /// a read error of the recording, or a topic of another type, is the error.
    pub fn build(rec: &Recording, options: &RgbdOptions) -> Result<Self, SyncError> {
        let roles = roles(rec, options)?;
        let mut formats = Vec::with_capacity(rec.channels().len());
        for (ch, role) in rec.channels().iter().zip(&roles) {
            formats.push(match role {
                Some(_) => Some(wire_format(rec, ch)?),
                None => None,
            });
        }
        let mut color = Vec::new();
        let mut depth = Vec::new();
        let mut color_infos = InfoSeries {
            topic: options.color_info_topic.clone(),
            ..InfoSeries::default()
        };
        let mut depth_infos = InfoSeries {
            topic: options.depth_info_topic.clone(),
            ..InfoSeries::default()
        };
        let mut frame_ids: BTreeMap<String, Arc<str>> = BTreeMap::new();
        let mut intern = |s: &str| -> Arc<str> {
            frame_ids
                .entry(s.to_owned())
                .or_insert_with(|| Arc::from(s))
                .clone()
        };
        let mut last_seen: HashMap<usize, (i64, u32)> = HashMap::new();
        let (mut undecodable, mut first_undecodable) = (0, None);
        let filter = ReadFilter {
            topics: vec![
                options.color_topic.clone(),
                options.depth_topic.clone(),
                options.color_info_topic.clone(),
                options.depth_info_topic.clone(),
            ],
            ..ReadFilter::all()
        };
        rec.messages(&filter).try_for_each_ref(|m| {
            let (Some(Some(role)), Some(Some(format))) =
                (roles.get(m.channel), formats.get(m.channel))
            else {
                return Ok::<(), SyncError>(());
            };
            let rank = next_rank(&mut last_seen, m.channel, m.log_time_ns);
            let decoded = match *role {
                Role::Color(kind) | Role::Depth(kind) => {
                    image_header(&m, kind, *format).map(|header| {
                        let meta = FrameMeta {
                            channel: m.channel,
                            log_time_ns: m.log_time_ns,
                            rank,
                            stamp_ns: header.stamp_nanos,
                            frame_id: intern(&header.frame_id),
                            kind,
                        };
                        match role {
                            Role::Color(_) => color.push(meta),
                            _ => depth.push(meta),
                        }
                    })
                }
                Role::ColorInfo | Role::DepthInfo => {
                    CameraInfo::decode(m.data, *format).map(|info| {
                        let frame_id = intern(&info.header.frame_id);
                        match role {
                            Role::ColorInfo => color_infos.push(info, frame_id),
                            _ => depth_infos.push(info, frame_id),
                        }
                    })
                }
            };
            if let Err(error) = decoded {
                undecodable += 1;
                first_undecodable.get_or_insert_with(|| SyncError::Decode {
                    path: rec.path().to_path_buf(),
                    topic: rec.channels()[m.channel].topic.clone(),
                    log_time_ns: m.log_time_ns,
                    error: Box::new(error),
                });
            }
            Ok(())
        })?;
        color_infos.sort();
        depth_infos.sort();
        let pairing = pair_by_stamp(&color, &depth, options.tolerance_ns);
        let report = PairingReport {
            color_frames: color.len(),
            depth_frames: depth.len(),
            paired: pairing.pairs.len(),
            unpaired_color: pairing.unpaired_color.len(),
            unpaired_depth: pairing.unpaired_depth.len(),
            camera_infos: color_infos.count + depth_infos.count,
            undecodable,
            distinct_camera_infos: color_infos.distinct.len() + depth_infos.distinct.len(),
            max_gap_ns: pairing
                .pairs
                .iter()
                .map(|p| p.stamp_gap_ns().abs())
                .max()
                .unwrap_or(0),
        };
        Ok(Self {
            options: options.clone(),
            pairing,
            report,
            color_infos,
            depth_infos,
            formats,
            first_undecodable,
        })
    }

    /// The pairs, by colour stamp.
    pub fn pairs(&self) -> &[RgbdPair] {
        &self.pairing.pairs
    }

    /// Pairs and what was left unpaired.
    pub fn pairing(&self) -> &Pairing {
        &self.pairing
    }

    pub fn report(&self) -> &PairingReport {
        &self.report
    }

    /// The first image or CameraInfo message that did not decode, if any.
    pub fn first_undecodable(&self) -> Option<&SyncError> {
        self.first_undecodable.as_ref()
    }

    pub fn options(&self) -> &RgbdOptions {
        &self.options
    }

    /// The intrinsics of a frame (colour or depth, by its topic's CameraInfo) under the
    /// options' policy.
    pub fn intrinsics(&self, rec: &Recording, frame: &FrameMeta) -> Result<Intrinsics, SyncError> {
        let infos = match rec.channels().get(frame.channel) {
            Some(ch) if ch.topic == self.options.depth_topic => &self.depth_infos,
            _ => &self.color_infos,
        };
        let policy = self.options.intrinsics;
        let Some((info, stamp_ns)) = infos.find(&frame.frame_id, frame.stamp_ns, policy) else {
            return Err(SyncError::NoCameraInfo {
                path: rec.path().to_path_buf(),
                topic: infos.topic.clone(),
                frame_id: frame.frame_id.to_string(),
                when: match policy {
                    IntrinsicsPolicy::Nearest => String::new(),
                    IntrinsicsPolicy::LatestBefore => {
                        format!(" at or before {} ns", frame.stamp_ns)
                    }
                },
            });
        };
        intrinsics_of(info, stamp_ns).map_err(|e| SyncError::BadIntrinsics {
            path: rec.path().to_path_buf(),
            topic: infos.topic.clone(),
            stamp_ns,
            error: Box::new(e),
        })
    }

    /// The pixels of one pair, each message found again by its log time (random access: for a
    /// few pairs; [`RgbdIndex::decode_pairs`] reads them all in one pass).
    pub fn decode_pair(&self, rec: &Recording, pair: &RgbdPair) -> Result<RgbdFrame, SyncError> {
        Ok(RgbdFrame {
            color: self.decode_frame(rec, &pair.color)?,
            depth: self.decode_frame(rec, &pair.depth)?,
            color_stamp_ns: pair.color.stamp_ns,
            depth_stamp_ns: pair.depth.stamp_ns,
        })
    }

    /// Calls `f` with every pair's pixels, in the order the second of its two messages comes
    /// in log time, reading the image topics once. A decoded half waits only until its
    /// partner arrives, so memory follows the log-time gap within pairs, not the recording.
    pub fn decode_pairs<E: From<SyncError>>(
        &self,
        rec: &Recording,
        mut f: impl FnMut(&RgbdPair, RgbdFrame) -> Result<(), E>,
    ) -> Result<(), E> {
        self.decode_pairs_where(rec, |_, _| true, |_, pair, frame| f(pair, frame))
    }

    /// [`RgbdIndex::decode_pairs`] for the pairs `keep(index, pair)` selects (index into
    /// [`RgbdIndex::pairs`], also handed to `f`); the others are not decoded.
    pub fn decode_pairs_where<E: From<SyncError>>(
        &self,
        rec: &Recording,
        keep: impl Fn(usize, &RgbdPair) -> bool,
        f: impl FnMut(usize, &RgbdPair, RgbdFrame) -> Result<(), E>,
    ) -> Result<(), E> {
        self.decode_pairs_alongside(rec, keep, &[], |_| Ok(()), f)
    }

    /// [`RgbdIndex::decode_pairs_where`], handing every message of the topics `also` to
    /// `visit` in the same pass (one decompression of the recording for images and, say, a
    /// per-frame label image), in log-time order with the pairs' messages.
    pub fn decode_pairs_alongside<E: From<SyncError>>(
        &self,
        rec: &Recording,
        keep: impl Fn(usize, &RgbdPair) -> bool,
        also: &[String],
        mut visit: impl FnMut(&MessageRef<'_>) -> Result<(), E>,
        mut f: impl FnMut(usize, &RgbdPair, RgbdFrame) -> Result<(), E>,
    ) -> Result<(), E> {
        let image_topics = [&self.options.color_topic, &self.options.depth_topic];
        let is_image: Vec<bool> = rec
            .channels()
            .iter()
            .map(|c| image_topics.contains(&&c.topic))
            .collect();
        let pairs = &self.pairing.pairs;
        let mut wanted: HashMap<(usize, i64, u32), (usize, bool)> =
            HashMap::with_capacity(2 * pairs.len());
        for (i, p) in pairs.iter().enumerate().filter(|(i, p)| keep(*i, p)) {
            wanted.insert(key(&p.color), (i, true));
            wanted.insert(key(&p.depth), (i, false));
        }
        let mut waiting: HashMap<usize, (bool, Pixels)> = HashMap::new();
        let mut last_seen: HashMap<usize, (i64, u32)> = HashMap::new();
        let mut topics = vec![
            self.options.color_topic.clone(),
            self.options.depth_topic.clone(),
        ];
        topics.extend(also.iter().cloned());
        let filter = ReadFilter {
            topics,
            ..ReadFilter::all()
        };
        let mut messages = rec.messages(&filter);
        while let Some(m) = messages.next_ref() {
            let m = m.map_err(SyncError::from)?;
            if !is_image.get(m.channel).copied().unwrap_or(false) {
                visit(&m)?;
                continue;
            }
            let rank = next_rank(&mut last_seen, m.channel, m.log_time_ns);
            let Some(&(i, is_color)) = wanted.get(&(m.channel, m.log_time_ns, rank)) else {
                continue;
            };
            let pair = &pairs[i];
            let meta = if is_color { &pair.color } else { &pair.depth };
            let pixels = self.pixels(rec, &m, meta.kind)?;
            let Some((_, other)) = waiting.remove(&i) else {
                waiting.insert(i, (is_color, pixels));
                continue;
            };
            let (color, depth) = if is_color {
                (pixels, other)
            } else {
                (other, pixels)
            };
            f(
                i,
                pair,
                RgbdFrame {
                    color,
                    depth,
                    color_stamp_ns: pair.color.stamp_ns,
                    depth_stamp_ns: pair.depth.stamp_ns,
                },
            )?;
        }
        Ok(())
    }

    fn decode_frame(&self, rec: &Recording, frame: &FrameMeta) -> Result<Pixels, SyncError> {
        let ch = channel(rec, frame.channel)?;
        let filter = ReadFilter {
            topics: vec![ch.topic.clone()],
            start_ns: Some(frame.log_time_ns),
            end_ns: Some(frame.log_time_ns.saturating_add(1)),
        };
        let mut rank = 0;
        let mut messages = rec.messages(&filter);
        while let Some(m) = messages.next_ref() {
            let m = m?;
            if m.channel != frame.channel || m.log_time_ns != frame.log_time_ns {
                continue;
            }
            if rank == frame.rank {
                return self.pixels(rec, &m, frame.kind);
            }
            rank += 1;
        }
        Err(SyncError::MessageGone {
            path: rec.path().to_path_buf(),
            topic: ch.topic.clone(),
            log_time_ns: frame.log_time_ns,
            rank: frame.rank,
        })
    }

    fn pixels(
        &self,
        rec: &Recording,
        m: &MessageRef<'_>,
        kind: ImageKind,
    ) -> Result<Pixels, SyncError> {
        let ch = channel(rec, m.channel)?;
        let format = match self.formats.get(m.channel) {
            Some(Some(f)) => *f,
            _ => wire_format(rec, ch)?,
        };
        let decode_err = |error| SyncError::Decode {
            path: rec.path().to_path_buf(),
            topic: ch.topic.clone(),
            log_time_ns: m.log_time_ns,
            error: Box::new(error),
        };
        let pixels = match kind {
            ImageKind::Raw => {
                raw_pixels_view(&ImageView::decode(m.data, format).map_err(decode_err)?)
            }
            ImageKind::Compressed => {
                compressed_pixels(&CompressedImage::decode(m.data, format).map_err(decode_err)?)
            }
        };
        pixels.map_err(|error| SyncError::Image {
            path: rec.path().to_path_buf(),
            topic: ch.topic.clone(),
            log_time_ns: m.log_time_ns,
            error: Box::new(error),
        })
    }
}

fn key(f: &FrameMeta) -> (usize, i64, u32) {
    (f.channel, f.log_time_ns, f.rank)
}

fn channel(rec: &Recording, index: usize) -> Result<&Channel, SyncError> {
    rec.channels()
        .get(index)
        .ok_or_else(|| SyncError::MessageGone {
            path: rec.path().to_path_buf(),
            topic: String::new(),
            log_time_ns: 0,
            rank: 0,
        })
}

/// The rank of a message among those of its channel with the same log time (messages come in
/// log-time order).
fn next_rank(last_seen: &mut HashMap<usize, (i64, u32)>, channel: usize, log_time_ns: i64) -> u32 {
    let entry = last_seen.entry(channel).or_insert((log_time_ns, 0));
    if entry.0 == log_time_ns {
        let rank = entry.1;
        entry.1 = entry.1.saturating_add(1);
        rank
    } else {
        *entry = (log_time_ns, 1);
        0
    }
}

/// The role of each channel, checking that each of the four topics holds its type.
fn roles(rec: &Recording, options: &RgbdOptions) -> Result<Vec<Option<Role>>, SyncError> {
    rec.channels()
        .iter()
        .map(|ch| {
            let image_kind = || {
                if is_type(&ch.message_type, Image::TYPE_NAME) {
                    Ok(ImageKind::Raw)
                } else if is_type(&ch.message_type, CompressedImage::TYPE_NAME) {
                    Ok(ImageKind::Compressed)
                } else {
                    Err(wrong_type(
                        rec,
                        ch,
                        "sensor_msgs/msg/Image or CompressedImage",
                    ))
                }
            };
            let info = || {
                if is_type(&ch.message_type, CameraInfo::TYPE_NAME) {
                    Ok(())
                } else {
                    Err(wrong_type(rec, ch, CameraInfo::TYPE_NAME))
                }
            };
            Ok(if ch.topic == options.color_topic {
                Some(Role::Color(image_kind()?))
            } else if ch.topic == options.depth_topic {
                Some(Role::Depth(image_kind()?))
            } else if ch.topic == options.color_info_topic {
                info()?;
                Some(Role::ColorInfo)
            } else if ch.topic == options.depth_info_topic {
                info()?;
                Some(Role::DepthInfo)
            } else {
                None
            })
        })
        .collect()
}

fn wrong_type(rec: &Recording, ch: &Channel, expected: &'static str) -> SyncError {
    SyncError::WrongType {
        path: rec.path().to_path_buf(),
        topic: ch.topic.clone(),
        found: ch.message_type.clone(),
        expected,
    }
}

/// The header of an image message, without copying (raw) or decompressing (compressed) pixels.
fn image_header(
    m: &MessageRef<'_>,
    kind: ImageKind,
    format: WireFormat,
) -> Result<crate::msg::Header, crate::msg::DecodeError> {
    let type_name = match kind {
        ImageKind::Raw => Image::TYPE_NAME,
        ImageKind::Compressed => CompressedImage::TYPE_NAME,
    };
    crate::msg::typed::leading_header(m.data, format, type_name)
}

/// The camera of a CameraInfo, or why [`PinholeCamera::from_camera_info`] rejects it (a focal
/// length that is not finite and positive, a principal point that is not finite, a `K` that is
/// not a pinhole matrix, an image size out of range).
fn intrinsics_of(info: &CameraInfo, stamp_ns: i64) -> Result<Intrinsics, CameraError> {
    let camera = PinholeCamera::from_camera_info(info)?;
    Ok(Intrinsics {
        camera,
        distortion_model: info.distortion_model.clone(),
        distortion: info.d.clone(),
        frame_id: info.header.frame_id.clone(),
        stamp_ns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(stamps: &[i64]) -> Vec<FrameMeta> {
        stamps
            .iter()
            .enumerate()
            .map(|(i, &stamp_ns)| FrameMeta {
                channel: 0,
                log_time_ns: i as i64,
                rank: 0,
                stamp_ns,
                frame_id: Arc::from("cam"),
                kind: ImageKind::Raw,
            })
            .collect()
    }

    fn stamps(pairing: &Pairing) -> Vec<(i64, i64)> {
        pairing
            .pairs
            .iter()
            .map(|p| (p.color.stamp_ns, p.depth.stamp_ns))
            .collect()
    }

    #[test]
    fn each_colour_frame_takes_the_nearest_depth_frame_within_the_tolerance() {
        let p = pair_by_stamp(&frames(&[100, 200, 300]), &frames(&[104, 195, 330]), 10);
        assert_eq!(stamps(&p), [(100, 104), (200, 195)]);
        assert_eq!(p.unpaired_color.len(), 1);
        assert_eq!(p.unpaired_color[0].0.stamp_ns, 300);
        assert_eq!(p.unpaired_color[0].1, Unpaired::NoDepthInTolerance);
        assert_eq!(p.unpaired_depth.len(), 1);
        assert_eq!(p.unpaired_depth[0].stamp_ns, 330);
    }

    #[test]
    fn the_tolerance_is_inclusive_and_a_tie_takes_the_earlier_depth() {
        let p = pair_by_stamp(&frames(&[100]), &frames(&[90, 110]), 10);
        assert_eq!(stamps(&p), [(100, 90)]);
        let p = pair_by_stamp(&frames(&[100]), &frames(&[89, 111]), 10);
        assert!(p.pairs.is_empty());
    }

    #[test]
    fn a_depth_frame_serves_one_colour_frame_the_nearer() {
        let p = pair_by_stamp(&frames(&[100, 106]), &frames(&[105]), 10);
        assert_eq!(stamps(&p), [(106, 105)]);
        assert_eq!(p.unpaired_color[0].0.stamp_ns, 100);
        assert_eq!(p.unpaired_color[0].1, Unpaired::DepthTaken);
        assert!(p.unpaired_depth.is_empty());
    }

    #[test]
    fn unsorted_input_pairs_the_same_and_extreme_stamps_do_not_overflow() {
        let p = pair_by_stamp(&frames(&[300, 100, 200]), &frames(&[200, 300, 100]), 0);
        assert_eq!(stamps(&p), [(100, 100), (200, 200), (300, 300)]);
        let p = pair_by_stamp(&frames(&[i64::MIN]), &frames(&[i64::MAX]), i64::MAX);
        assert!(p.pairs.is_empty());
        assert!(pair_by_stamp(&[], &frames(&[1]), 5).pairs.is_empty());
    }

    fn info(stamp: i64, fx: f64) -> CameraInfo {
        let mut i = CameraInfo::default();
        i.header.stamp_nanos = stamp;
        i.header.frame_id = "cam".into();
        i.k = [fx, 0.0, 160.0, 0.0, fx, 120.0, 0.0, 0.0, 1.0];
        (i.width, i.height) = (320, 240);
        i
    }

    #[test]
    fn camera_infos_are_found_by_frame_and_stamp_and_repeats_stored_once() {
        let mut s = InfoSeries::default();
        for (stamp, fx) in [(100, 500.0), (200, 500.0), (300, 600.0)] {
            s.push(info(stamp, fx), Arc::from("cam"));
        }
        s.sort();
        assert_eq!(s.distinct.len(), 2);
        let fx = |stamp, policy| s.find("cam", stamp, policy).map(|(i, at)| (i.k[0], at));
        assert_eq!(fx(260, IntrinsicsPolicy::Nearest), Some((600.0, 300)));
        assert_eq!(fx(260, IntrinsicsPolicy::LatestBefore), Some((500.0, 200)));
        assert_eq!(fx(50, IntrinsicsPolicy::Nearest), Some((500.0, 100)));
        assert_eq!(fx(50, IntrinsicsPolicy::LatestBefore), None);
        assert!(s.find("other", 100, IntrinsicsPolicy::Nearest).is_none());
    }

    #[test]
    fn unusable_intrinsics_are_refused() {
        assert!(intrinsics_of(&info(0, 500.0), 0).is_ok());
        assert!(intrinsics_of(&info(0, 0.0), 0).is_err());
        assert!(intrinsics_of(&info(0, f64::NAN), 0).is_err());
        let mut sizeless = info(0, 500.0);
        sizeless.width = 0;
        assert!(intrinsics_of(&sizeless, 0).is_err());
    }
}
