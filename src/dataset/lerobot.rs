//! `--format lerobot`: the recordings as a LeRobot dataset, format v3.0 (what `lerobot`'s
//! `LeRobotDataset` 0.4 and later read; scripts/bench-lerobot-loader loads one with it), one
//! episode per recording.
//!
//! # Layout (under OUT, or OUT/shard-I-of-N with `--shard I/N`)
//! - `meta/info.json`: `codebase_version` `v3.0`, `fps`, `features` (dtype, shape, names),
//!   the totals, `chunks_size` 1000, `data_files_size_in_mb` 100, `video_files_size_in_mb` 200,
//!   `data_path` `data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet`, `video_path`
//!   (`videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4` with `--video`,
//!   else null), `robot_type` (the first recording's arm), `splits` `{"train": "0:N"}`;
//! - `meta/stats.json`: every feature's statistics over the dataset (see [`stats`]);
//! - `meta/tasks.parquet`: the task texts as the (pandas) index, `task_index`;
//! - `meta/episodes/chunk-000/file-000.parquet`: per episode `episode_index`, `tasks`, `length`,
//!   `data/chunk_index`, `data/file_index`, `dataset_from_index`, `dataset_to_index`, the
//!   video's `videos/<key>/{chunk_index,file_index,from_timestamp,to_timestamp}` with
//!   `--video`, `stats/<feature>/<stat>`, `meta/episodes/{chunk_index,file_index}`;
//! - `data/chunk-000/file-000.parquet` (a new file once one passes 100 MB, at an episode's
//!   start): one row per frame, in the features' order; its schema metadata `huggingface` holds
//!   the Hugging Face `datasets` features, so image columns (struct `{bytes, path}`) decode as
//!   `datasets.Image`;
//! - with `--video`: `videos/observation.images.color/chunk-000/file-000.mp4`, all episodes
//!   one after another (a new file past 200 MB), see [`video`].
//!
//! # Features
//! - `observation.state` (float32): the arm's joint positions (rad) in the robot's joint order
//!   ([`crate::robot`]: UR5 `shoulder_pan_joint`…`wrist_3_joint`, Panda
//!   `panda_joint1`…`panda_joint7`), then `gripper_width` (m, between the fingers), from
//!   `/joint_states` interpolated linearly at the frame's tick;
//! - `action` (float32, same length): what the robot is commanded to reach by the next frame.
//!   A recording has measured joint states only, so the arm's part is the next frame's joint
//!   positions (`action[t] = observation.state[t + 1]`, arm joints; the last frame its own)
//!   and the last value, `gripper_command`, is 1 when the gripper is closing or closed and 0
//!   when opening or open at the next frame's tick, from the width's trend (the width against
//!   the width 0.1 s before: 1 mm narrower is closing, 1 mm wider opening, so slower than
//!   10 mm/s is no movement (a slow pre-shaping of the fingers is not a grasp), else the command
//!   holds; before the first movement the state that movement leaves; see
//!   [`state::set_gripper_commands`]);
//! - `observation.images.color` (`image` in the data files, `video` with `--video`;
//!   shape `[height, width, 3]`): the colour frame, PNG;
//! - `observation.images.depth` with `--depth` (`image`, shape `[height, width, 1]`, info
//!   `is_depth_map` true, `depth_unit` `mm`): the depth registered to colour as a 16-bit
//!   grey PNG in millimetres (0 where there is no measurement), also with `--video` (a lossy
//!   video would lose the millimetres);
//! - `timestamp` (float32, s from the episode's first frame), `frame_index` (within the
//!   episode), `episode_index`, `index` (within the dataset), `task_index` (int64).
//!
//! # Time line
//! Frame k of an episode is at k / fps s after its first frame: each tick takes the frame
//! nearest to it (see [`state::Ticker`]) and the state is sampled at the tick. `fps` is
//! `--fps` (a whole number: LeRobot's fps is an integer) or else the rate of the frames the
//! first episode is given (after `--every`), rounded to a whole number; later episodes are put
//! on the same rate.
//!
//! # One shape per feature
//! LeRobot keeps one shape per feature, so every recording of a dataset must be of the same
//! arm and camera size: a recording of another arm (the Panda's 7 joints among the UR5's 6)
//! or another image size is an error naming its file.
//!
//! # Shards
//! `meta/` spans the episodes, so with `--shard I/N` each shard writes a complete dataset of
//! its own recordings under `OUT/shard-I-of-N/` (episode indices from 0 in each; LeRobot's
//! `aggregate_datasets` merges them). The dataset is staged in `<root>/.staging` and moved
//! into place by [`DatasetWriter::finish`]; a root that already holds `meta/`, `data/` or
//! `videos/` is refused.

mod state;
pub mod stats;
mod video;

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{
    ArrayRef, BinaryArray, FixedSizeListArray, Float32Array, Float64Array, Float64Builder,
    Int64Array, Int64Builder, ListBuilder, StringArray, StringBuilder, StructArray,
};
use arrow::datatypes::{DataType, Field, Fields, Schema, SchemaRef};
use arrow::record_batch::RecordBatch;
use image::codecs::png::FilterType;
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;
use rayon::prelude::*;
use serde::Serialize;
use serde_json::{Value, json};

use super::{
    DatasetError, DatasetWriter, LabeledFrame, RecordingInfo, WriteSummary, WriterOptions,
};
use crate::ingest::Recording;
use crate::model::catalog::Catalog;
use crate::robot::RobotModel;

pub use state::{JointTrack, Pick, Ticker};
use stats::{ChannelHistograms, QUANTILES, Stats};
use video::{Encoder, VideoFile};

/// The format version written.
pub const CODEBASE_VERSION: &str = "v3.0";
/// Files per chunk folder (LeRobot's default).
pub const CHUNKS_SIZE: u64 = 1000;
/// A data file is closed once it is this large (MB), at an episode's start.
pub const DATA_FILES_SIZE_IN_MB: u64 = 100;
/// A video file is closed once it is this large (MB), at an episode's start.
pub const VIDEO_FILES_SIZE_IN_MB: u64 = 200;
pub const DATA_PATH: &str = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet";
pub const VIDEO_PATH: &str = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4";
pub const COLOR_KEY: &str = "observation.images.color";
pub const DEPTH_KEY: &str = "observation.images.depth";
/// Frames gathered to estimate the rate when `--fps` is not given.
const FPS_SAMPLE_FRAMES: usize = 8;

/// Where a file is among the chunked files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FileIndex {
    pub chunk: u64,
    pub file: u64,
}

impl FileIndex {
    /// The next file (a new chunk after [`CHUNKS_SIZE`] files).
    pub fn next(self) -> FileIndex {
        if self.file + 1 == CHUNKS_SIZE {
            FileIndex {
                chunk: self.chunk + 1,
                file: 0,
            }
        } else {
            FileIndex {
                chunk: self.chunk,
                file: self.file + 1,
            }
        }
    }

    /// `chunk-CCC/file-FFF`.
    pub fn stem(self) -> String {
        format!("chunk-{:03}/file-{:03}", self.chunk, self.file)
    }
}

/// What every episode of the dataset shares: the arm (so the state's length) and the image
/// size, fixed by the first recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub robot: RobotModel,
    pub joint_names: &'static [&'static str],
    /// `None` until the first frame.
    pub image_size: Option<[u32; 2]>,
}

impl Layout {
    /// Length of `observation.state` and `action`.
    pub fn dims(&self) -> usize {
        self.joint_names.len() + 1
    }
}

/// A JSON object that keeps its keys in the order given.
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    Value(Value),
    Object(Vec<(String, Node)>),
}

impl Serialize for Node {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        match self {
            Node::Value(v) => v.serialize(s),
            Node::Object(entries) => {
                let mut m = s.serialize_map(Some(entries.len()))?;
                for (k, v) in entries {
                    m.serialize_entry(k, v)?;
                }
                m.end()
            }
        }
    }
}

fn obj(entries: Vec<(&str, Node)>) -> Node {
    Node::Object(
        entries
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
    )
}

fn val(v: Value) -> Node {
    Node::Value(v)
}

/// The video settings recorded in a video feature's `info`.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoInfo {
    pub codec: &'static str,
    pub fps: u32,
    pub crf: u32,
    pub preset: Option<&'static str>,
}

/// The LeRobot features (`meta/info.json`'s `features`), in the order of the data files'
/// columns.
pub fn features(layout: &Layout, depth: bool, video: Option<&VideoInfo>) -> Node {
    let [w, h] = layout.image_size.unwrap_or([0, 0]);
    let mut state_names: Vec<&str> = layout.joint_names.to_vec();
    state_names.push("gripper_width");
    let mut action_names: Vec<&str> = layout.joint_names.to_vec();
    action_names.push("gripper_command");
    let vector = |names: Vec<&str>| {
        obj(vec![
            ("dtype", val(json!("float32"))),
            ("shape", val(json!([names.len()]))),
            ("names", val(json!(names))),
        ])
    };
    let image_names = || val(json!(["height", "width", "channels"]));
    let color = match video {
        None => obj(vec![
            ("dtype", val(json!("image"))),
            ("shape", val(json!([h, w, 3]))),
            ("names", image_names()),
        ]),
        Some(v) => obj(vec![
            ("dtype", val(json!("video"))),
            ("shape", val(json!([h, w, 3]))),
            ("names", image_names()),
            (
                "info",
                obj(vec![
                    ("video.height", val(json!(h))),
                    ("video.width", val(json!(w))),
                    ("video.codec", val(json!(v.codec))),
                    ("video.pix_fmt", val(json!("yuv420p"))),
                    ("video.fps", val(json!(v.fps))),
                    ("video.channels", val(json!(3))),
                    ("has_audio", val(json!(false))),
                    ("video.g", val(json!(video::GOP))),
                    ("video.crf", val(json!(v.crf))),
                    ("video.preset", val(json!(v.preset))),
                    ("video.fast_decode", val(json!(0))),
                    ("video.extra_options", val(json!({}))),
                    ("is_depth_map", val(json!(false))),
                ]),
            ),
        ]),
    };
    let scalar = |dtype: &str| {
        obj(vec![
            ("dtype", val(json!(dtype))),
            ("shape", val(json!([1]))),
            ("names", val(Value::Null)),
        ])
    };
    let mut entries = vec![
        ("observation.state", vector(state_names)),
        ("action", vector(action_names)),
        (COLOR_KEY, color),
    ];
    if depth {
        entries.push((
            DEPTH_KEY,
            obj(vec![
                ("dtype", val(json!("image"))),
                ("shape", val(json!([h, w, 1]))),
                ("names", image_names()),
                (
                    "info",
                    obj(vec![
                        ("is_depth_map", val(json!(true))),
                        ("depth_unit", val(json!("mm"))),
                    ]),
                ),
            ]),
        ));
    }
    entries.extend([
        ("timestamp", scalar("float32")),
        ("frame_index", scalar("int64")),
        ("episode_index", scalar("int64")),
        ("index", scalar("int64")),
        ("task_index", scalar("int64")),
    ]);
    obj(entries)
}

/// `meta/info.json`.
pub fn info_json(
    layout: &Layout,
    fps: u32,
    depth: bool,
    video: Option<&VideoInfo>,
    episodes: u64,
    frames: u64,
    tasks: u64,
) -> Node {
    obj(vec![
        ("codebase_version", val(json!(CODEBASE_VERSION))),
        ("robot_type", val(json!(layout.robot.name()))),
        ("total_episodes", val(json!(episodes))),
        ("total_frames", val(json!(frames))),
        ("total_tasks", val(json!(tasks))),
        ("chunks_size", val(json!(CHUNKS_SIZE))),
        ("data_files_size_in_mb", val(json!(DATA_FILES_SIZE_IN_MB))),
        ("video_files_size_in_mb", val(json!(VIDEO_FILES_SIZE_IN_MB))),
        ("fps", val(json!(fps))),
        (
            "splits",
            obj(vec![("train", val(json!(format!("0:{episodes}"))))]),
        ),
        ("data_path", val(json!(DATA_PATH))),
        (
            "video_path",
            val(if video.is_some() {
                json!(VIDEO_PATH)
            } else {
                Value::Null
            }),
        ),
        ("features", features(layout, depth, video)),
    ])
}

/// The Hugging Face `datasets` features of the data files (the `huggingface` schema metadata).
pub fn hf_features_json(layout: &Layout, depth: bool, video: bool) -> Value {
    let list = |n: usize| json!({"feature": {"dtype": "float32", "_type": "Value"}, "length": n, "_type": "List"});
    let mut f = serde_json::Map::new();
    f.insert("observation.state".into(), list(layout.dims()));
    f.insert("action".into(), list(layout.dims()));
    if !video {
        f.insert(COLOR_KEY.into(), json!({"_type": "Image"}));
    }
    if depth {
        f.insert(DEPTH_KEY.into(), json!({"_type": "Image"}));
    }
    f.insert(
        "timestamp".into(),
        json!({"dtype": "float32", "_type": "Value"}),
    );
    for k in ["frame_index", "episode_index", "index", "task_index"] {
        f.insert(k.into(), json!({"dtype": "int64", "_type": "Value"}));
    }
    json!({"info": {"features": Value::Object(f)}})
}

/// The `huggingface` metadata text with the keys in the columns' order (`datasets` reads the
/// features in the order of the JSON).
fn hf_metadata_text(layout: &Layout, depth: bool, video: bool) -> String {
    let feats = hf_features_json(layout, depth, video);
    let order = data_columns(depth, video);
    let entries = order
        .iter()
        .map(|k| (k.to_string(), val(feats["info"]["features"][*k].clone())))
        .collect();
    let node = obj(vec![(
        "info",
        obj(vec![("features", Node::Object(entries))]),
    )]);
    serde_json::to_string(&node).unwrap_or_default()
}

/// The data files' columns, in order.
fn data_columns(depth: bool, video: bool) -> Vec<&'static str> {
    let mut c = vec!["observation.state", "action"];
    if !video {
        c.push(COLOR_KEY);
    }
    if depth {
        c.push(DEPTH_KEY);
    }
    c.extend([
        "timestamp",
        "frame_index",
        "episode_index",
        "index",
        "task_index",
    ]);
    c
}

/// The Arrow type of an embedded image (`datasets.Image`).
fn image_struct_fields() -> Fields {
    Fields::from(vec![
        Field::new("bytes", DataType::Binary, true),
        Field::new("path", DataType::Utf8, true),
    ])
}

/// The data files' schema.
fn data_schema(layout: &Layout, depth: bool, video: bool) -> SchemaRef {
    let list = DataType::FixedSizeList(
        Arc::new(Field::new("element", DataType::Float32, true)),
        layout.dims() as i32,
    );
    let image = DataType::Struct(image_struct_fields());
    let fields: Vec<Field> = data_columns(depth, video)
        .into_iter()
        .map(|c| match c {
            "observation.state" | "action" => Field::new(c, list.clone(), true),
            COLOR_KEY | DEPTH_KEY => Field::new(c, image.clone(), true),
            "timestamp" => Field::new(c, DataType::Float32, true),
            _ => Field::new(c, DataType::Int64, true),
        })
        .collect();
    let metadata: std::collections::HashMap<String, String> = [(
        "huggingface".to_string(),
        hf_metadata_text(layout, depth, video),
    )]
    .into_iter()
    .collect();
    Arc::new(Schema::new_with_metadata(fields, metadata))
}

/// One row of the data files.
#[derive(Debug, Clone, PartialEq)]
struct Row {
    tick: u64,
    t_ns: i64,
    state: Vec<f32>,
    action: Vec<f32>,
    color_png: Option<Vec<u8>>,
    depth_png: Option<Vec<u8>>,
}

/// What a frame becomes, encoded in parallel.
struct Encoded {
    color_png: Option<Vec<u8>>,
    depth_png: Option<Vec<u8>>,
    color_hist: ChannelHistograms,
    depth_hist: Option<ChannelHistograms>,
}

/// The filter of LeRobot's PNGs (colour and depth).
const PNG_FILTER: FilterType = FilterType::Adaptive;

/// PNG-encodes a frame (colour unless it goes to a video; depth where asked) and counts its
/// pixels for the statistics.
fn encode_frame(
    frame: &LabeledFrame,
    embed_color: bool,
    depth: bool,
    path: &Path,
) -> Result<Encoded, DatasetError> {
    let encode_err = |source| DatasetError::Encode {
        path: path.to_path_buf(),
        source,
    };
    let color_png = if embed_color {
        Some(super::png::encode(&frame.color, PNG_FILTER).map_err(encode_err)?)
    } else {
        None
    };
    let mut color_hist = ChannelHistograms::new(3, 256, 255.0);
    color_hist.add_frame(frame.color.as_raw());
    let (depth_png, depth_hist) = if depth {
        let raw = frame.depth_mm.as_raw();
        let encoded = super::png::encode(&frame.depth_mm, PNG_FILTER).map_err(encode_err)?;
        let mut hist = ChannelHistograms::new(1, 65536, 1.0);
        hist.add_frame(raw);
        (Some(encoded), Some(hist))
    } else {
        (None, None)
    };
    Ok(Encoded {
        color_png,
        depth_png,
        color_hist,
        depth_hist,
    })
}

/// A data file being written.
struct DataFile {
    writer: ArrowWriter<File>,
    schema: SchemaRef,
}

/// What the episodes table keeps of one episode.
#[derive(Debug, Clone, PartialEq)]
struct EpisodeMeta {
    episode_index: u64,
    task: String,
    length: u64,
    data: FileIndex,
    from_index: u64,
    video: Option<(FileIndex, f64, f64)>,
    /// Per feature, in the features' order.
    stats: Vec<(&'static str, Stats)>,
}

/// The episode being written.
struct Episode {
    path: PathBuf,
    track: JointTrack,
    ticker: Option<Ticker>,
    /// Frames held until the rate is known (no `--fps`, first episode).
    waiting: Vec<LabeledFrame>,
    /// The last frame seen (a later tick may still take it).
    previous: Option<LabeledFrame>,
    /// The last row, whose action waits for the next row's state.
    held: Option<Row>,
    ready: Vec<Row>,
    episode_index: u64,
    task_index: u64,
    from_index: u64,
    length: u64,
    states: Vec<Vec<f64>>,
    actions: Vec<Vec<f64>>,
    color_hist: ChannelHistograms,
    depth_hist: Option<ChannelHistograms>,
    data: FileIndex,
    video_from_frame: u64,
}

/// The LeRobot v3.0 writer (see the module doc).
pub struct LeRobotWriter {
    root: PathBuf,
    staging: PathBuf,
    options: WriterOptions,
    fps: Option<u32>,
    encoder: Option<Encoder>,
    layout: Option<Layout>,
    tasks: Vec<String>,
    episodes: Vec<EpisodeMeta>,
    total_frames: u64,
    data: Option<DataFile>,
    data_index: FileIndex,
    color_video: Option<VideoFile>,
    video_index: FileIndex,
    current: Option<Episode>,
    finished: bool,
}

impl LeRobotWriter {
    /// A writer of a dataset under `out` (`out/shard-I-of-N` for a shard); `--fps` must be a
    /// whole number and `--video` needs an ffmpeg with an encoder (checked here, before any
    /// recording is read).
    pub fn create(
        out: &Path,
        _catalog: &Catalog,
        options: &WriterOptions,
    ) -> Result<Self, DatasetError> {
        let fps = options.fps.map(whole_fps).transpose()?;
        let encoder = if options.video {
            Some(Encoder::find()?)
        } else {
            None
        };
        let shard = options.shard;
        let root = if shard.count > 1 {
            out.join(format!("shard-{}-of-{}", shard.index, shard.count))
        } else {
            out.to_path_buf()
        };
        for taken in ["meta", "data", "videos"] {
            if root.join(taken).exists() {
                return Err(DatasetError::Options(format!(
                    "{}: already holds a dataset ({taken}/): remove it or write to another -o",
                    root.display()
                )));
            }
        }
        let staging = root.join(".staging");
        if staging.exists() {
            std::fs::remove_dir_all(&staging)
                .map_err(|e| DatasetError::io(&staging, "clearing an old staging folder", e))?;
        }
        std::fs::create_dir_all(&staging)
            .map_err(|e| DatasetError::io(&staging, "creating the staging folder", e))?;
        Ok(LeRobotWriter {
            root,
            staging,
            options: options.clone(),
            fps,
            encoder,
            layout: None,
            tasks: Vec::new(),
            episodes: Vec::new(),
            total_frames: 0,
            data: None,
            data_index: FileIndex::default(),
            color_video: None,
            video_index: FileIndex::default(),
            current: None,
            finished: false,
        })
    }

    fn video_info(&self) -> Option<VideoInfo> {
        let e = self.encoder.as_ref()?;
        Some(VideoInfo {
            codec: e.codec,
            fps: self.fps.unwrap_or(1),
            crf: e.crf,
            preset: e.preset,
        })
    }

    fn data_path(&self, index: FileIndex) -> PathBuf {
        self.staging.join(format!("data/{}.parquet", index.stem()))
    }

    fn video_path(&self, index: FileIndex) -> PathBuf {
        self.staging
            .join(format!("videos/{COLOR_KEY}/{}.mp4", index.stem()))
    }

    /// Closes the data and video files past their size at an episode's start.
    fn roll_files(&mut self) -> Result<(), DatasetError> {
        let data_full = self
            .data
            .as_ref()
            .is_some_and(|d| d.writer.bytes_written() as u64 >= DATA_FILES_SIZE_IN_MB << 20);
        if data_full {
            self.close_data()?;
            self.data_index = self.data_index.next();
        }
        let video_full = self
            .color_video
            .as_ref()
            .is_some_and(|v| v.bytes_on_disk() >= VIDEO_FILES_SIZE_IN_MB << 20);
        if video_full && let Some(v) = self.color_video.take() {
            v.finish()?;
            self.video_index = self.video_index.next();
        }
        Ok(())
    }

    fn close_data(&mut self) -> Result<(), DatasetError> {
        if let Some(d) = self.data.take() {
            let path = self.data_path(self.data_index);
            d.writer
                .close()
                .map_err(|source| DatasetError::Parquet { path, source })?;
        }
        Ok(())
    }

    /// The data file for the current episode, opened at its first rows.
    fn data_file(&mut self) -> Result<&mut DataFile, DatasetError> {
        if self.data.is_none() {
            let layout = self.layout.as_ref().ok_or_else(|| {
                DatasetError::Options("LeRobot: rows before the dataset's layout".into())
            })?;
            let schema = data_schema(layout, self.options.depth, self.options.video);
            let path = self.data_path(self.data_index);
            let writer = parquet_writer(&path, schema.clone())?;
            self.data = Some(DataFile { writer, schema });
        }
        self.data
            .as_mut()
            .ok_or_else(|| DatasetError::Options("LeRobot: no data file".into()))
    }

    /// Puts the frames on the episode's time line and writes the rows they fill.
    fn take_frames(&mut self, frames: Vec<LabeledFrame>) -> Result<(), DatasetError> {
        let Some(ep) = self.current.as_mut() else {
            return Ok(());
        };
        if ep.ticker.is_none() {
            ep.waiting.extend(frames);
            if ep.waiting.len() < FPS_SAMPLE_FRAMES {
                return Ok(());
            }
            let fps = self
                .fps
                .or_else(|| state::estimate_fps(&ep.waiting))
                .unwrap_or(1);
            self.fps = Some(fps);
            ep.ticker = Some(Ticker::new(fps));
            let waiting = std::mem::take(&mut ep.waiting);
            return self.take_frames(waiting);
        }
        let stamps: Vec<i64> = frames.iter().map(|f| f.stamp_ns).collect();
        let picks = ep
            .ticker
            .as_mut()
            .map(|t| t.push(&stamps))
            .unwrap_or_default();
        self.fill(&picks, &frames)?;
        if let (Some(ep), Some(last)) = (self.current.as_mut(), frames.into_iter().last()) {
            ep.previous = Some(last);
        }
        Ok(())
    }

    /// Encodes the frames of `picks` (in parallel) and turns them into rows.
    fn fill(&mut self, picks: &[(u64, Pick)], batch: &[LabeledFrame]) -> Result<(), DatasetError> {
        let Some(ep) = self.current.as_mut() else {
            return Ok(());
        };
        let path = ep.path.clone();
        let previous = ep.previous.take();
        let result = self.fill_from(picks, batch, previous.as_ref(), &path);
        if let Some(ep) = self.current.as_mut() {
            ep.previous = previous;
        }
        result?;
        self.write_ready()
    }

    fn fill_from(
        &mut self,
        picks: &[(u64, Pick)],
        batch: &[LabeledFrame],
        previous: Option<&LabeledFrame>,
        path: &Path,
    ) -> Result<(), DatasetError> {
        let chosen: Vec<(u64, &LabeledFrame)> = picks
            .iter()
            .filter_map(|&(k, pick)| {
                let frame = match pick {
                    Pick::Previous => previous,
                    Pick::Batch(i) => batch.get(i),
                };
                frame.map(|f| (k, f))
            })
            .collect();
        for (_, f) in &chosen {
            check_image_size(&mut self.layout, path, f)?;
        }
        let (embed, depth) = (!self.options.video, self.options.depth);
        let encoded: Vec<Encoded> = chosen
            .par_iter()
            .map(|(_, f)| encode_frame(f, embed, depth, path))
            .collect::<Result<_, _>>()?;
        if self.options.video {
            self.push_video(&chosen)?;
        }
        let Some(ep) = self.current.as_mut() else {
            return Ok(());
        };
        for ((k, _), enc) in chosen.iter().zip(encoded) {
            ep.color_hist.merge(&enc.color_hist);
            if let (Some(total), Some(h)) = (ep.depth_hist.as_mut(), enc.depth_hist.as_ref()) {
                total.merge(h);
            }
            let t_ns = ep.ticker.as_ref().map_or(0, |t| t.tick_ns(*k));
            let state: Vec<f32> = ep.track.state_at(t_ns).iter().map(|&v| v as f32).collect();
            let row = Row {
                tick: *k,
                t_ns,
                state,
                action: Vec::new(),
                color_png: enc.color_png,
                depth_png: enc.depth_png,
            };
            if let Some(mut held) = ep.held.take() {
                held.action = action_towards(&ep.track, &row.state, row.t_ns);
                ep.ready.push(held);
            }
            ep.held = Some(row);
        }
        Ok(())
    }

    /// Appends the colour frames to the video file (opened at the first).
    fn push_video(&mut self, chosen: &[(u64, &LabeledFrame)]) -> Result<(), DatasetError> {
        if self.color_video.is_none() {
            let (Some(enc), Some(fps), Some((_, f))) =
                (self.encoder.as_ref(), self.fps, chosen.first())
            else {
                return Ok(());
            };
            let path = self.video_path(self.video_index);
            self.color_video = Some(VideoFile::start(
                enc,
                &path,
                f.color.width(),
                f.color.height(),
                fps,
            )?);
            if let Some(ep) = self.current.as_mut() {
                ep.video_from_frame = 0;
            }
        }
        if let Some(v) = self.color_video.as_mut() {
            for (_, f) in chosen {
                v.push(f.color.as_raw())?;
            }
        }
        Ok(())
    }

    /// Writes the finished rows of the current episode as one row group.
    fn write_ready(&mut self) -> Result<(), DatasetError> {
        let Some(ep) = self.current.as_mut() else {
            return Ok(());
        };
        if ep.ready.is_empty() {
            return Ok(());
        }
        let rows = std::mem::take(&mut ep.ready);
        let fps = ep.ticker.as_ref().map_or(1, |t| t.fps);
        for r in &rows {
            ep.states
                .push(r.state.iter().map(|&v| f64::from(v)).collect());
            ep.actions
                .push(r.action.iter().map(|&v| f64::from(v)).collect());
        }
        let (episode_index, task_index, from_index) =
            (ep.episode_index, ep.task_index, ep.from_index);
        ep.length += rows.len() as u64;
        let dims = self.layout.as_ref().map_or(1, Layout::dims);
        let (depth, video) = (self.options.depth, self.options.video);
        let path = self.data_path(self.data_index);
        let file = self.data_file()?;
        let batch = rows_batch(
            &file.schema,
            &rows,
            dims,
            fps,
            [episode_index, task_index, from_index],
            depth,
            video,
        )
        .map_err(|source| DatasetError::Arrow {
            path: path.clone(),
            source,
        })?;
        file.writer
            .write(&batch)
            .and_then(|()| file.writer.flush())
            .map_err(|source| DatasetError::Parquet { path, source })
    }

    /// Ends the current episode: its last row, its statistics, its entry in the episodes table.
    fn end_episode(&mut self) -> Result<(), DatasetError> {
        let Some(ep) = self.current.as_mut() else {
            return Ok(());
        };
        if ep.ticker.is_none() {
            let fps = self
                .fps
                .or_else(|| state::estimate_fps(&ep.waiting))
                .unwrap_or(1);
            self.fps = Some(fps);
            ep.ticker = Some(Ticker::new(fps));
            let waiting = std::mem::take(&mut ep.waiting);
            self.take_frames(waiting)?;
        }
        let Some(ep) = self.current.as_mut() else {
            return Ok(());
        };
        let picks = ep.ticker.as_mut().map(Ticker::finish).unwrap_or_default();
        self.fill(&picks, &[])?;
        let Some(ep) = self.current.as_mut() else {
            return Ok(());
        };
        if let Some(mut last) = ep.held.take() {
            last.action = action_towards(&ep.track, &last.state, last.t_ns);
            ep.ready.push(last);
        }
        self.write_ready()?;
        let Some(ep) = self.current.take() else {
            return Ok(());
        };
        if ep.length == 0 {
            return Err(DatasetError::Options(format!(
                "{}: no frames for the episode (a LeRobot episode needs at least one)",
                ep.path.display()
            )));
        }
        let fps = self.fps.unwrap_or(1);
        let meta = episode_meta(&ep, fps, &self.tasks, self.options.depth)?;
        let video = self.color_video.as_ref().map(|v| {
            let from = ep.video_from_frame as f64 / f64::from(fps);
            let to = v.frames as f64 / f64::from(fps);
            (self.video_index, from, to)
        });
        self.total_frames += ep.length;
        self.episodes.push(EpisodeMeta { video, ..meta });
        Ok(())
    }

    /// Writes `meta/` and moves the staged dataset into place.
    fn write_meta(&mut self) -> Result<u64, DatasetError> {
        let layout = self
            .layout
            .clone()
            .ok_or_else(|| DatasetError::Options("LeRobot: no episode was written".into()))?;
        let fps = self.fps.unwrap_or(1);
        let video = self.video_info();
        let meta = self.staging.join("meta");
        let mut files = 0u64;
        let info = info_json(
            &layout,
            fps,
            self.options.depth,
            video.as_ref(),
            self.episodes.len() as u64,
            self.total_frames,
            self.tasks.len() as u64,
        );
        write_json(&meta.join("info.json"), &info)?;
        write_json(&meta.join("stats.json"), &dataset_stats(&self.episodes))?;
        write_tasks(&meta.join("tasks.parquet"), &self.tasks)?;
        let episodes_path = meta.join(format!("episodes/{}.parquet", FileIndex::default().stem()));
        write_episodes(&episodes_path, &self.episodes, self.options.video)?;
        files += 4;
        files += self.data_index.chunk * CHUNKS_SIZE + self.data_index.file + 1;
        if self.options.video {
            files += self.video_index.chunk * CHUNKS_SIZE + self.video_index.file + 1;
        }
        Ok(files)
    }

    fn move_into_place(&self) -> Result<(), DatasetError> {
        for part in ["meta", "data", "videos"] {
            let from = self.staging.join(part);
            if from.exists() {
                let to = self.root.join(part);
                std::fs::rename(&from, &to)
                    .map_err(|e| DatasetError::io(&to, "moving the dataset into place", e))?;
            }
        }
        std::fs::remove_dir_all(&self.staging)
            .map_err(|e| DatasetError::io(&self.staging, "removing the staging folder", e))
    }
}

/// Fixes the dataset's image size at the first frame; another size later is the error.
fn check_image_size(
    layout: &mut Option<Layout>,
    path: &Path,
    f: &LabeledFrame,
) -> Result<(), DatasetError> {
    let size = [f.color.width(), f.color.height()];
    let Some(layout) = layout.as_mut() else {
        return Ok(());
    };
    match layout.image_size {
        None => layout.image_size = Some(size),
        Some(s) if s != size => {
            return Err(DatasetError::Options(format!(
                "{}: frames are {}x{}, the dataset's first recording's {}x{}: a LeRobot dataset has one image shape per feature; write it to its own dataset",
                path.display(),
                size[0],
                size[1],
                s[0],
                s[1]
            )));
        }
        Some(_) => {}
    }
    Ok(())
}

/// `--fps` as LeRobot's whole number of frames per second.
fn whole_fps(fps: f64) -> Result<u32, DatasetError> {
    if (1.0..=1000.0).contains(&fps) && fps.fract() == 0.0 {
        Ok(fps as u32)
    } else {
        Err(DatasetError::Options(format!(
            "--fps {fps}: LeRobot's fps is a whole number of frames per second from 1 to 1000"
        )))
    }
}

/// The action of a row whose next row has `next_state` at `next_ns`: the next arm joints and
/// the gripper command then.
fn action_towards(track: &JointTrack, next_state: &[f32], next_ns: i64) -> Vec<f32> {
    let arm = next_state.len().saturating_sub(1);
    let mut a: Vec<f32> = next_state[..arm].to_vec();
    a.push(track.command_at(next_ns) as f32);
    a
}

fn fixed_list(
    values: Vec<f32>,
    dims: usize,
) -> Result<FixedSizeListArray, arrow::error::ArrowError> {
    let field = Arc::new(Field::new("element", DataType::Float32, true));
    FixedSizeListArray::try_new(
        field,
        dims as i32,
        Arc::new(Float32Array::from(values)),
        None,
    )
}

fn image_column(
    pngs: Vec<Option<&[u8]>>,
    paths: Vec<String>,
) -> Result<StructArray, arrow::error::ArrowError> {
    StructArray::try_new(
        image_struct_fields(),
        vec![
            Arc::new(BinaryArray::from(pngs)) as ArrayRef,
            Arc::new(StringArray::from(paths)) as ArrayRef,
        ],
        None,
    )
}

/// The record batch of `rows` (`ids`: episode index, task index, the episode's first index).
fn rows_batch(
    schema: &SchemaRef,
    rows: &[Row],
    dims: usize,
    fps: u32,
    ids: [u64; 3],
    depth: bool,
    video: bool,
) -> Result<RecordBatch, arrow::error::ArrowError> {
    let [episode, task, from] = ids;
    let names: Vec<String> = rows
        .iter()
        .map(|r| format!("frame-{:06}.png", r.tick))
        .collect();
    let mut columns: Vec<ArrayRef> = vec![
        Arc::new(fixed_list(
            rows.iter().flat_map(|r| r.state.iter().copied()).collect(),
            dims,
        )?),
        Arc::new(fixed_list(
            rows.iter().flat_map(|r| r.action.iter().copied()).collect(),
            dims,
        )?),
    ];
    if !video {
        let pngs = rows.iter().map(|r| r.color_png.as_deref()).collect();
        columns.push(Arc::new(image_column(pngs, names.clone())?));
    }
    if depth {
        let pngs = rows.iter().map(|r| r.depth_png.as_deref()).collect();
        columns.push(Arc::new(image_column(pngs, names)?));
    }
    let ticks = || rows.iter().map(|r| r.tick as i64);
    columns.push(Arc::new(Float32Array::from_iter_values(
        rows.iter().map(|r| (r.tick as f64 / f64::from(fps)) as f32),
    )));
    columns.push(Arc::new(Int64Array::from_iter_values(ticks())));
    columns.push(Arc::new(Int64Array::from_iter_values(
        rows.iter().map(|_| episode as i64),
    )));
    columns.push(Arc::new(Int64Array::from_iter_values(
        ticks().map(|k| from as i64 + k),
    )));
    columns.push(Arc::new(Int64Array::from_iter_values(
        rows.iter().map(|_| task as i64),
    )));
    RecordBatch::try_new(schema.clone(), columns)
}

fn parquet_writer(path: &Path, schema: SchemaRef) -> Result<ArrowWriter<File>, DatasetError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| DatasetError::io(dir, "creating the folder", e))?;
    }
    let file = File::create(path).map_err(|e| DatasetError::io(path, "creating the file", e))?;
    let kv: Vec<parquet::file::metadata::KeyValue> = schema
        .metadata()
        .iter()
        .map(|(k, v)| parquet::file::metadata::KeyValue::new(k.clone(), v.clone()))
        .collect();
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_key_value_metadata((!kv.is_empty()).then_some(kv))
        .build();
    ArrowWriter::try_new(file, schema, Some(props)).map_err(|source| DatasetError::Parquet {
        path: path.to_path_buf(),
        source,
    })
}

/// The episode's statistics per feature and its entry in the episodes table.
fn episode_meta(
    ep: &Episode,
    fps: u32,
    tasks: &[String],
    depth: bool,
) -> Result<EpisodeMeta, DatasetError> {
    let n = ep.length;
    let scalar_rows =
        |f: &dyn Fn(u64) -> f64| -> Vec<Vec<f64>> { (0..n).map(|k| vec![f(k)]).collect() };
    let none =
        || DatasetError::Options(format!("{}: no rows for the statistics", ep.path.display()));
    let mut stats: Vec<(&'static str, Stats)> = vec![
        (
            "observation.state",
            Stats::of_rows(&ep.states).ok_or_else(none)?,
        ),
        ("action", Stats::of_rows(&ep.actions).ok_or_else(none)?),
        (COLOR_KEY, ep.color_hist.stats().ok_or_else(none)?),
    ];
    if depth && let Some(h) = ep.depth_hist.as_ref() {
        stats.push((DEPTH_KEY, h.stats().ok_or_else(none)?));
    }
    let f = f64::from(fps);
    let columns: [(&'static str, Vec<Vec<f64>>); 5] = [
        (
            "timestamp",
            scalar_rows(&|k| f64::from((k as f64 / f) as f32)),
        ),
        ("frame_index", scalar_rows(&|k| k as f64)),
        ("episode_index", scalar_rows(&|_| ep.episode_index as f64)),
        ("index", scalar_rows(&|k| (ep.from_index + k) as f64)),
        ("task_index", scalar_rows(&|_| ep.task_index as f64)),
    ];
    for (name, rows) in columns {
        stats.push((name, Stats::of_rows(&rows).ok_or_else(none)?));
    }
    Ok(EpisodeMeta {
        episode_index: ep.episode_index,
        task: tasks
            .get(ep.task_index as usize)
            .cloned()
            .unwrap_or_default(),
        length: n,
        data: ep.data,
        from_index: ep.from_index,
        video: None,
        stats,
    })
}

/// Whether a feature's statistics are per image channel (shape `[C, 1, 1]`).
fn is_image(feature: &str) -> bool {
    feature == COLOR_KEY || feature == DEPTH_KEY
}

/// One statistic as LeRobot's JSON writes it: a list per dimension, `[[[v]], …]` per channel.
fn stat_json(feature: &str, values: &[f64]) -> Value {
    if is_image(feature) {
        Value::Array(values.iter().map(|v| json!([[v]])).collect())
    } else {
        json!(values)
    }
}

/// A feature's statistics in LeRobot's order.
fn stats_node(feature: &str, s: &Stats) -> Node {
    let mut e = vec![
        ("min", val(stat_json(feature, &s.min))),
        ("max", val(stat_json(feature, &s.max))),
        ("mean", val(stat_json(feature, &s.mean))),
        ("std", val(stat_json(feature, &s.std))),
        ("count", val(json!([s.count]))),
    ];
    for (i, (_, name)) in QUANTILES.iter().enumerate() {
        e.push((name, val(stat_json(feature, &s.quantiles[i]))));
    }
    obj(e)
}

/// `meta/stats.json`: the episodes' statistics aggregated per feature.
fn dataset_stats(episodes: &[EpisodeMeta]) -> Node {
    let Some(first) = episodes.first() else {
        return Node::Object(Vec::new());
    };
    let entries = first
        .stats
        .iter()
        .enumerate()
        .filter_map(|(i, (name, _))| {
            let parts: Vec<&Stats> = episodes
                .iter()
                .filter_map(|e| e.stats.get(i).map(|s| &s.1))
                .collect();
            Stats::aggregate(&parts).map(|s| (name.to_string(), stats_node(name, &s)))
        })
        .collect();
    Node::Object(entries)
}

fn write_json(path: &Path, node: &Node) -> Result<(), DatasetError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| DatasetError::io(dir, "creating the folder", e))?;
    }
    let text = serde_json::to_string_pretty(node).map_err(|source| DatasetError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    std::fs::write(path, text + "\n").map_err(|e| DatasetError::io(path, "writing", e))
}

/// Writes one record batch as a whole Parquet file.
fn write_table(path: &Path, batch: RecordBatch) -> Result<(), DatasetError> {
    let mut w = parquet_writer(path, batch.schema())?;
    w.write(&batch)
        .and_then(|()| w.close().map(|_| ()))
        .map_err(|source| DatasetError::Parquet {
            path: path.to_path_buf(),
            source,
        })
}

/// `meta/tasks.parquet` as pandas writes a frame indexed by `task` (so that
/// `pandas.read_parquet` gives the task texts as the index, as LeRobot reads them).
fn write_tasks(path: &Path, tasks: &[String]) -> Result<(), DatasetError> {
    let pandas = json!({
        "index_columns": ["task"],
        "column_indexes": [{"name": null, "field_name": null, "pandas_type": "unicode", "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}],
        "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64", "metadata": null},
            {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object", "metadata": null}
        ],
        "creator": {"library": "pyarrow", "version": "17.0.0"},
        "pandas_version": "2.2.3"
    });
    let schema = Arc::new(Schema::new_with_metadata(
        vec![
            Field::new("task_index", DataType::Int64, true),
            Field::new("task", DataType::Utf8, true),
        ],
        std::collections::HashMap::from([("pandas".to_string(), pandas.to_string())]),
    ));
    let batch = RecordBatch::try_new(
        schema,
        vec![
            Arc::new(Int64Array::from_iter_values(0..tasks.len() as i64)),
            Arc::new(StringArray::from_iter_values(tasks)),
        ],
    )
    .map_err(|source| DatasetError::Arrow {
        path: path.to_path_buf(),
        source,
    })?;
    write_table(path, batch)
}

/// A list-of-doubles column (`[C][1][1]` nesting for image channels).
fn stat_column(feature: &str, values: Vec<&[f64]>) -> ArrayRef {
    if is_image(feature) {
        let mut b = ListBuilder::new(ListBuilder::new(ListBuilder::new(Float64Builder::new())));
        for row in values {
            for v in row {
                b.values().values().values().append_value(*v);
                b.values().values().append(true);
                b.values().append(true);
            }
            b.append(true);
        }
        Arc::new(b.finish())
    } else {
        let mut b = ListBuilder::new(Float64Builder::new());
        for row in values {
            b.values().append_slice(row);
            b.append(true);
        }
        Arc::new(b.finish())
    }
}

/// `meta/episodes/chunk-000/file-000.parquet`.
fn write_episodes(path: &Path, episodes: &[EpisodeMeta], video: bool) -> Result<(), DatasetError> {
    let ints = |f: &dyn Fn(&EpisodeMeta) -> u64| -> ArrayRef {
        Arc::new(Int64Array::from_iter_values(
            episodes.iter().map(|e| f(e) as i64),
        ))
    };
    let mut tasks = ListBuilder::new(StringBuilder::new());
    for e in episodes {
        tasks.values().append_value(&e.task);
        tasks.append(true);
    }
    let mut columns: Vec<(String, ArrayRef)> = vec![
        ("episode_index".into(), ints(&|e| e.episode_index)),
        ("tasks".into(), Arc::new(tasks.finish())),
        ("length".into(), ints(&|e| e.length)),
        ("data/chunk_index".into(), ints(&|e| e.data.chunk)),
        ("data/file_index".into(), ints(&|e| e.data.file)),
        ("dataset_from_index".into(), ints(&|e| e.from_index)),
        (
            "dataset_to_index".into(),
            ints(&|e| e.from_index + e.length),
        ),
    ];
    if video {
        let v = |e: &EpisodeMeta| e.video.unwrap_or_default();
        let p = format!("videos/{COLOR_KEY}");
        columns.push((format!("{p}/chunk_index"), ints(&|e| v(e).0.chunk)));
        columns.push((format!("{p}/file_index"), ints(&|e| v(e).0.file)));
        columns.push((
            format!("{p}/from_timestamp"),
            Arc::new(Float64Array::from_iter_values(
                episodes.iter().map(|e| v(e).1),
            )),
        ));
        columns.push((
            format!("{p}/to_timestamp"),
            Arc::new(Float64Array::from_iter_values(
                episodes.iter().map(|e| v(e).2),
            )),
        ));
    }
    if let Some(first) = episodes.first() {
        for (i, (feature, _)) in first.stats.iter().enumerate() {
            let of = |e: &EpisodeMeta| e.stats.get(i).map(|s| s.1.clone());
            let all: Vec<Stats> = episodes.iter().filter_map(of).collect();
            let prefix = format!("stats/{feature}");
            let pick = |f: fn(&Stats) -> &Vec<f64>| all.iter().map(|s| f(s).as_slice()).collect();
            columns.push((
                format!("{prefix}/min"),
                stat_column(feature, pick(|s| &s.min)),
            ));
            columns.push((
                format!("{prefix}/max"),
                stat_column(feature, pick(|s| &s.max)),
            ));
            columns.push((
                format!("{prefix}/mean"),
                stat_column(feature, pick(|s| &s.mean)),
            ));
            columns.push((
                format!("{prefix}/std"),
                stat_column(feature, pick(|s| &s.std)),
            ));
            let mut count = ListBuilder::new(Int64Builder::new());
            for s in &all {
                count.values().append_value(s.count as i64);
                count.append(true);
            }
            columns.push((format!("{prefix}/count"), Arc::new(count.finish())));
            for (q, (_, name)) in QUANTILES.iter().enumerate() {
                let values = all.iter().map(|s| s.quantiles[q].as_slice()).collect();
                columns.push((format!("{prefix}/{name}"), stat_column(feature, values)));
            }
        }
    }
    columns.push(("meta/episodes/chunk_index".into(), ints(&|_| 0)));
    columns.push(("meta/episodes/file_index".into(), ints(&|_| 0)));
    let batch = RecordBatch::try_from_iter(columns).map_err(|source| DatasetError::Arrow {
        path: path.to_path_buf(),
        source,
    })?;
    write_table(path, batch)
}

impl DatasetWriter for LeRobotWriter {
    fn begin(&mut self, info: &RecordingInfo, rec: &Recording) -> Result<(), DatasetError> {
        // A recording that was never ended keeps the frames it gave, as an episode.
        if self.current.is_some() {
            self.end_episode()?;
        }
        let track = JointTrack::read(info, rec)?;
        match &self.layout {
            None => {
                self.layout = Some(Layout {
                    robot: track.robot,
                    joint_names: track.joint_names,
                    image_size: None,
                });
            }
            Some(l) if l.robot != track.robot => {
                return Err(DatasetError::Options(format!(
                    "{}: a {} recording ({} joints) in a dataset of {} recordings ({} joints): LeRobot keeps one shape per feature; write each arm's recordings to a dataset of its own",
                    info.path.display(),
                    track.robot.name(),
                    track.joint_names.len(),
                    l.robot.name(),
                    l.joint_names.len()
                )));
            }
            Some(_) => {}
        }
        self.roll_files()?;
        let task_index = match self.tasks.iter().position(|t| *t == info.task) {
            Some(i) => i,
            None => {
                self.tasks.push(info.task.clone());
                self.tasks.len() - 1
            }
        } as u64;
        let video_from_frame = self.color_video.as_ref().map_or(0, |v| v.frames);
        self.current = Some(Episode {
            path: info.path.clone(),
            track,
            ticker: self.fps.map(Ticker::new),
            waiting: Vec::new(),
            previous: None,
            held: None,
            ready: Vec::new(),
            episode_index: self.episodes.len() as u64,
            task_index,
            from_index: self.total_frames,
            length: 0,
            states: Vec::new(),
            actions: Vec::new(),
            color_hist: ChannelHistograms::new(3, 256, 255.0),
            depth_hist: self
                .options
                .depth
                .then(|| ChannelHistograms::new(1, 65536, 1.0)),
            data: self.data_index,
            video_from_frame,
        });
        Ok(())
    }

    fn frames(
        &mut self,
        _info: &RecordingInfo,
        frames: Vec<LabeledFrame>,
    ) -> Result<(), DatasetError> {
        self.take_frames(frames)
    }

    fn end(&mut self, _info: &RecordingInfo) -> Result<(), DatasetError> {
        self.end_episode()
    }

    fn finish(mut self: Box<Self>) -> Result<WriteSummary, DatasetError> {
        self.close_data()?;
        if let Some(v) = self.color_video.take() {
            v.finish()?;
        }
        let files = self.write_meta()?;
        self.move_into_place()?;
        self.finished = true;
        Ok(WriteSummary {
            recordings: self.episodes.len() as u64,
            frames: self.total_frames,
            instances: 0,
            files,
            output: self.root.clone(),
        })
    }
}

impl Drop for LeRobotWriter {
    /// A dataset that was not finished leaves nothing behind.
    fn drop(&mut self) {
        if !self.finished {
            drop(self.color_video.take());
            drop(self.data.take());
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::GripperModel;

    fn layout() -> Layout {
        Layout {
            robot: RobotModel::Ur5,
            joint_names: &crate::robot::ur5::UR5_JOINT_NAMES,
            image_size: Some([320, 240]),
        }
    }

    fn to_value(node: &Node) -> Value {
        serde_json::to_value(node).expect("serializes")
    }

    #[test]
    fn info_json_has_the_v3_keys_in_lerobots_order() {
        let info = info_json(&layout(), 5, false, None, 2, 40, 1);
        let Node::Object(entries) = &info else {
            panic!("an object");
        };
        let keys: Vec<&str> = entries.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(
            keys,
            [
                "codebase_version",
                "robot_type",
                "total_episodes",
                "total_frames",
                "total_tasks",
                "chunks_size",
                "data_files_size_in_mb",
                "video_files_size_in_mb",
                "fps",
                "splits",
                "data_path",
                "video_path",
                "features"
            ]
        );
        let v = to_value(&info);
        assert_eq!(v["codebase_version"], "v3.0");
        assert_eq!(v["splits"]["train"], "0:2");
        assert_eq!(v["video_path"], Value::Null);
        assert_eq!(
            v["features"]["observation.images.color"]["shape"],
            json!([240, 320, 3])
        );
        assert_eq!(v["features"]["observation.state"]["shape"], json!([7]));
        for k in ["frame_index", "episode_index", "index", "task_index"] {
            assert_eq!(v["features"][k]["dtype"], "int64", "{k}");
            assert_eq!(v["features"][k]["shape"], json!([1]), "{k}");
        }
        assert_eq!(v["features"]["timestamp"]["dtype"], "float32");
    }

    #[test]
    fn video_features_carry_the_encoding_and_depth_stays_an_image() {
        let video = VideoInfo {
            codec: "h264",
            fps: 15,
            crf: 23,
            preset: Some("veryfast"),
        };
        let v = to_value(&info_json(&layout(), 15, true, Some(&video), 1, 1, 1));
        let color = &v["features"][COLOR_KEY];
        assert_eq!(color["dtype"], "video");
        assert_eq!(color["info"]["video.codec"], "h264");
        assert_eq!(color["info"]["video.fps"], 15);
        assert_eq!(color["info"]["video.pix_fmt"], "yuv420p");
        assert_eq!(v["video_path"], VIDEO_PATH);
        assert_eq!(v["features"][DEPTH_KEY]["dtype"], "image");
        assert_eq!(v["features"][DEPTH_KEY]["info"]["is_depth_map"], true);
        // The data files then hold no colour column.
        assert_eq!(
            data_columns(true, true),
            [
                "observation.state",
                "action",
                DEPTH_KEY,
                "timestamp",
                "frame_index",
                "episode_index",
                "index",
                "task_index"
            ]
        );
        let hf: Value =
            serde_json::from_str(&hf_metadata_text(&layout(), true, true)).expect("json");
        assert_eq!(hf["info"]["features"][DEPTH_KEY]["_type"], "Image");
        assert!(hf["info"]["features"].get(COLOR_KEY).is_none());
        assert_eq!(hf["info"]["features"]["action"]["length"], 7);
    }

    #[test]
    fn action_is_the_next_arm_joints_and_the_gripper_command_then() {
        let track = JointTrack {
            robot: RobotModel::Ur5,
            joint_names: &crate::robot::ur5::UR5_JOINT_NAMES,
            gripper: GripperModel::Robotiq2F85,
            samples: vec![
                state::JointSample {
                    t_ns: 0,
                    q: vec![0.0; 6],
                    width_m: 0.085,
                    command: 0.0,
                },
                state::JointSample {
                    t_ns: 100,
                    q: vec![0.0; 6],
                    width_m: 0.05,
                    command: 1.0,
                },
            ],
        };
        let next = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0, 0.05];
        assert_eq!(
            action_towards(&track, &next, 150),
            [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 1.0]
        );
        assert_eq!(action_towards(&track, &next, 50)[6], 0.0);
    }

    #[test]
    fn files_roll_into_a_new_chunk_after_chunks_size() {
        let last = FileIndex {
            chunk: 0,
            file: CHUNKS_SIZE - 1,
        };
        assert_eq!(last.next(), FileIndex { chunk: 1, file: 0 });
        assert_eq!(FileIndex::default().next().stem(), "chunk-000/file-001");
    }

    #[test]
    fn fps_must_be_a_whole_number() {
        assert_eq!(whole_fps(30.0).ok(), Some(30));
        for bad in [0.0, 7.5, -3.0, f64::NAN, 5000.0] {
            assert!(whole_fps(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn image_stats_are_written_per_channel_as_c11() {
        assert_eq!(stat_json(COLOR_KEY, &[0.1, 0.2]), json!([[[0.1]], [[0.2]]]));
        assert_eq!(stat_json("action", &[0.1, 0.2]), json!([0.1, 0.2]));
    }
}
