//! `duplo_batch`: offline batch processing of recorded LEGO Duplo robotic-assembly runs.
//!
//! Stages (see `docs/architecture.md`): [`model`] holds the domain types every stage shares;
//! [`plan`] turns a target structure into a physically executable assembly order by
//! Assembly-by-Disassembly; [`msg`] is the ROS message vocabulary (decode and encode);
//! [`ingest`] reads recordings (MCAP, ROS 2 and ROS 1 bags); [`sync`] aligns them in time (a
//! TF buffer, RGB-D pairs with intrinsics); [`perception`] finds the support planes in depth
//! (the first stage of brick detection); [`robot`] holds the arms' kinematics, bodies and
//! grippers; [`pipeline`] is a setup's topics, frames and thresholds (`pipelines/*.yaml`); [`output`]
//! writes Arrow/Parquet tables (`export`: one per topic of a recording); [`synth`] makes
//! simulated runs with ground truth (plan, motion, faults, RGB-D rendering) as MCAP files;
//! [`replay`] replays a recorded run against its plan (metrics, failure labels); [`batch`]
//! replays many into hive-partitioned tables with a manifest (resumable, sharded);
//! [`error`] chooses every command's exit code and message; [`cli`] is the command grammar.
//!
//! ```
//! use duplo_batch::model::{Catalog, TargetSpec};
//! use duplo_batch::plan::{plan, PlanConfig};
//!
//! let spec = TargetSpec::from_yaml(duplo_batch::REFERENCE_7_YAML, Catalog::embedded()).unwrap();
//! let report = plan(&spec, &PlanConfig::default());
//! assert!(report.is_feasible());
//! assert_eq!(report.units, 1); // its three plate-layer bricks need one two-brick unit
//! println!("{}", report.to_text());
//! ```

pub mod batch;
pub mod cli;
pub mod dataset;
pub mod error;
pub mod ingest;
pub mod model;
pub mod msg;
pub mod output;
pub mod perception;
pub mod pipeline;
pub mod plan;
pub mod progress;
pub mod replay;
pub mod report;
pub mod robot;
pub mod sync;
pub mod synth;

/// The reference 7-brick structure (`datasets/structures/reference-7.yaml`), the embedded
/// default of the main command.
pub const REFERENCE_7_YAML: &str = include_str!("../datasets/structures/reference-7.yaml");
