//! Recording a synthetic run: typed messages → ROS 2 CDR → an MCAP file.
//!
//! This module owns the MCAP side of the project's recordings; the messages themselves (their
//! CDR encoders beside their decoders, and the `ros2msg` schema texts with their dependency
//! blocks) are [`crate::msg`]'s. Here: the MCAP [`Recorder`] (zstd chunks, summary with
//! statistics and indexes, `<path>.tmp` renamed on finish, byte-identical output for the same
//! calls), and [`PipelinedRecorder`], which moves compression and file I/O to a writer thread
//! so a renderer on the calling thread is not held up.
//!
//! | module | owns |
//! |---|---|
//! | [`recorder`] | [`Recorder`], [`RecorderOptions`], [`RecordSummary`], [`RecordError`] |
//! | [`pipelined`] | [`PipelinedRecorder`]: encode here, compress and write on a bounded queue's thread |
//!
//! ```
//! use std::collections::BTreeMap;
//! use duplo_batch::msg::typed::{Header, JointState};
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

pub mod pipelined;
pub mod recorder;

pub use pipelined::PipelinedRecorder;
pub use recorder::{LIBRARY, RecordError, RecordSummary, Recorder, RecorderOptions};
