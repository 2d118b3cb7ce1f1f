//! `duplo_batch`: offline batch processing of recorded LEGO Duplo robotic-assembly runs.
//!
//! Stages (see `../shared/DESIGN.md`): [`model`] holds the domain types every stage shares;
//! [`plan`] turns a target structure into a physically executable assembly order by
//! Assembly-by-Disassembly; [`ingest`] reads recordings (MCAP, ROS 2 and ROS 1 bags).
//!

pub mod ingest;
pub mod model;

/// The reference 7-brick structure (`datasets/structures/reference-7.yaml`), the embedded
/// default of the main command.
pub const REFERENCE_7_YAML: &str = include_str!("../datasets/structures/reference-7.yaml");
