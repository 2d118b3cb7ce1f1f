//! Recording a synthetic run: typed messages → ROS 2 CDR → an MCAP file.
//!
//! This module owns the write side of the project's recordings: a hand-written XCDR1
//! little-endian encoder for the message types a run records ([`cdr`]: no maintained Rust
//! crate writes ROS 2 CDR without a DDS stack — see that module), the `ros2msg` schema texts
//! with their dependency blocks ([`schema`]), the MCAP [`Recorder`] (zstd chunks, summary with
//! statistics and indexes, `<path>.tmp` renamed on finish, byte-identical output for the same
//! calls), and [`PipelinedRecorder`], which moves compression and file I/O to a writer thread
//! so a renderer on the calling thread is not held up.
//!
//! | module | owns |
//! |---|---|
//! | [`cdr`] | [`CdrWriter`], [`CdrEncode`] for Image, CameraInfo, JointState, TFMessage and `duplo_msgs` |
//! | [`schema`] | [`ros2msg_schema`]: `.msg` text + `MSG:` dependency blocks from `schemas/ros/` |
//! | [`recorder`] | [`Recorder`], [`RecorderOptions`], [`RecordSummary`], [`RecordError`] |
//! | [`pipelined`] | [`PipelinedRecorder`]: encode here, compress and write on a bounded queue's thread |
//!
//! ```
//! use std::collections::BTreeMap;
//! use duplo_batch::ingest::decode::typed::{Header, JointState};
//! use duplo_batch::synth::record::{Recorder, RecorderOptions};
//!
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("run.mcap");
//! let mut rec = Recorder::create(&path, &RecorderOptions::default())?;
//! let js = JointState {
//!     header: Header { stamp_nanos: 1_000, frame_id: String::new(), seq: None },
//!     name: vec!["shoulder_pan_joint".into()],
//!     position: vec![0.25],
//!     ..JointState::default()
//! };
//! rec.write("/joint_states", 1_000, &js)?;
//! rec.metadata("duplo", &BTreeMap::from([("robot".into(), "ur5".into())]))?;
//! let summary = rec.finish()?;
//! assert_eq!(summary.messages["/joint_states"], 1);
//! assert!(path.exists());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod cdr;
pub mod pipelined;
pub mod recorder;
pub mod schema;

pub use cdr::{CdrEncode, CdrError, CdrWriter};
pub use pipelined::PipelinedRecorder;
pub use recorder::{LIBRARY, RecordError, RecordSummary, Recorder, RecorderOptions};
pub use schema::ros2msg_schema;
