//! Placeholder of the failure gallery's renderer with the interface branch `gallery` provides
//! (this file is replaced by that branch's at the merge): every case is reported as not
//! renderable, so the report lists the cases with that reason.

use std::path::PathBuf;

/// One failure label to show: where and when its evidence was measured.
pub struct GalleryCase {
    pub recording: PathBuf,
    pub run_id: String,
    pub step: u32,
    pub brick: String,
    pub label: String,
    pub value: Option<f64>,
    pub threshold: Option<f64>,
    pub unit: String,
    pub evidence_time_ns: i64,
}

/// A rendered case: the PNG and its caption.
pub struct GalleryImage {
    pub png: Vec<u8>,
    pub width: u32,
    pub height: u32,
    pub caption: String,
}

/// Why a case could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum GalleryError {
    #[error("{}: the failure gallery's renderer is not in this build", recording.display())]
    NotBuilt { recording: PathBuf },
}

/// Renders `case` (placeholder: always [`GalleryError::NotBuilt`]).
pub fn render_case(
    case: &GalleryCase,
    _catalog: &crate::model::Catalog,
    _pipeline: Option<&std::path::Path>,
) -> Result<GalleryImage, GalleryError> {
    Err(GalleryError::NotBuilt {
        recording: case.recording.clone(),
    })
}
