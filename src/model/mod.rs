//! Domain types every stage shares: the brick catalog, target specs snapped to the stud
//! lattice, and the voxel structure they describe.

pub mod catalog;
pub mod spec;
pub mod structure;
pub mod yaml;

pub use catalog::{BrickType, Catalog, CatalogError};
pub use spec::{LatticeBrick, SpecBrick, SpecError, TargetSpec};
pub use structure::{Footprint, Placement, Structure};
