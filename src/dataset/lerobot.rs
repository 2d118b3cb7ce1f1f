//! Placeholder until the lerobot helper's branch (ds-lerobot) merges: ON A MERGE CONFLICT IN THIS FILE,
//! KEEP THE BRANCH'S VERSION (git checkout --theirs / --ours as appropriate).

use std::path::Path;

use super::{
    DatasetError, DatasetWriter, LabeledFrame, RecordingInfo, WriteSummary, WriterOptions,
};
use crate::ingest::Recording;
use crate::model::catalog::Catalog;

/// Not written yet.
pub struct LeRobotWriter;

impl LeRobotWriter {
    pub fn create(
        _out: &Path,
        _catalog: &Catalog,
        _options: &WriterOptions,
    ) -> Result<Self, DatasetError> {
        Err(DatasetError::Options(
            "--format lerobot is not built yet".into(),
        ))
    }
}

impl DatasetWriter for LeRobotWriter {
    fn begin(&mut self, _info: &RecordingInfo, _rec: &Recording) -> Result<(), DatasetError> {
        Ok(())
    }
    fn frames(
        &mut self,
        _info: &RecordingInfo,
        _frames: Vec<LabeledFrame>,
    ) -> Result<(), DatasetError> {
        Ok(())
    }
    fn end(&mut self, _info: &RecordingInfo) -> Result<(), DatasetError> {
        Ok(())
    }
    fn finish(self: Box<Self>) -> Result<WriteSummary, DatasetError> {
        Ok(WriteSummary::default())
    }
}
