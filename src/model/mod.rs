//! Domain types every stage shares: the brick catalog, target specs snapped to the stud
//! lattice, the voxel structure they describe, the pinhole camera model, the pose helpers and
//! the optimal assignment every matching uses.

pub mod assignment;
pub mod camera;
pub mod catalog;
pub mod names;
pub mod pose;
pub mod spec;
pub mod structure;
pub mod yaml;

pub use catalog::{BrickType, Catalog, CatalogError};
pub use spec::{LatticeBrick, SpecBrick, SpecError, TargetSpec};
pub use structure::{Footprint, Placement, Structure};

/// Read and validate the target spec at `path` (a missing file and a bad spec are both the
/// user's input, named by path).
pub fn read_spec(
    path: &std::path::Path,
    catalog: &Catalog,
) -> Result<TargetSpec, crate::error::InputError> {
    let text = crate::error::read_text(path)?;
    parse_spec(path, &text, catalog)
}

/// Validate the text of the spec read from `path` (named in the error).
pub fn parse_spec(
    path: &std::path::Path,
    text: &str,
    catalog: &Catalog,
) -> Result<TargetSpec, crate::error::InputError> {
    TargetSpec::from_yaml(text, catalog).map_err(|error| crate::error::InputError::Spec {
        path: path.to_path_buf(),
        error,
    })
}

/// Read the brick catalog at `path`, or the embedded one.
pub fn read_catalog(path: Option<&std::path::Path>) -> Result<Catalog, crate::error::InputError> {
    let Some(path) = path else {
        return Ok(Catalog::embedded().clone());
    };
    let text = crate::error::read_text(path)?;
    Catalog::from_yaml(&text).map_err(|error| crate::error::InputError::Catalog {
        path: path.to_path_buf(),
        error,
    })
}
