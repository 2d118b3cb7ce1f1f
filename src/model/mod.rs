//! Domain types every stage shares: the brick catalog, target specs snapped to the stud
//! lattice, the voxel structure they describe, the pinhole camera model and the pose helpers.

pub mod camera;
pub mod catalog;
pub mod pose;
pub mod spec;
pub mod structure;
pub mod yaml;

pub use catalog::{BrickType, Catalog, CatalogError};
pub use spec::{LatticeBrick, SpecBrick, SpecError, TargetSpec};
pub use structure::{Footprint, Placement, Structure};
