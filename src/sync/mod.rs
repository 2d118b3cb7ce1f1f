//! Time alignment of a recording's streams, the ground that perception and replay stand on.
//!
//! This module owns the *when* and *where from*: the [`TfBuffer`] (every transform of `/tf`
//! and `/tf_static`, looked up between any two frames at any time with interpolation, chained
//! through the tree, with a typed [`TfError`] for each way a lookup fails) and the RGB-D
//! [`RgbdIndex`] (colour and depth frames paired by header stamp within a tolerance, each
//! frame's intrinsics from its CameraInfo, pixels decoded only after pairing). It reads through
//! [`crate::ingest`] and decodes through [`crate::msg`]; it does no file I/O of its own.
//!
//! Poses are `Isometry3<f64>` named `target_from_source`: `base_from_camera` maps camera
//! coordinates into `base` (tf2's `lookupTransform(target, source)`).
//!
//! ```no_run
//! use duplo_batch::ingest::{self, OpenOptions};
//! use duplo_batch::sync::{RgbdIndex, RgbdOptions, TfBuffer, TfOptions};
//!
//! let rec = ingest::open("run.mcap", &OpenOptions::default())?;
//! let tf = TfBuffer::from_recording(&rec, TfOptions::default())?;
//! let rgbd = RgbdIndex::build(&rec, &RgbdOptions::default())?;
//! for pair in rgbd.pairs() {
//!     let base_from_camera = tf.lookup("base", &pair.color.frame_id, pair.color.stamp_ns)?;
//!     let k = rgbd.intrinsics(&rec, &pair.color)?;
//!     println!("{} fx={} {base_from_camera}", pair.color.stamp_ns, k.camera.fx);
//! }
//! # Ok::<(), duplo_batch::sync::SyncError>(())
//! ```

pub mod error;
pub mod rgbd;
pub mod series;
pub mod tf;

pub use error::SyncError;
pub use rgbd::{
    FrameMeta, ImageKind, Intrinsics, IntrinsicsPolicy, Pairing, PairingReport, RgbdFrame,
    RgbdIndex, RgbdOptions, RgbdPair, Unpaired, pair_by_stamp,
};
pub use series::{Series, typed_series};
pub use tf::{TfBuffer, TfError, TfKind, TfOptions, TfReport};
