//! Simulated runs: target spec → plan → simulated execution with injected faults → rendered
//! RGB-D and robot state → an MCAP recording with ground truth on `/gt/*` (DESIGN.md, `synth`).

pub mod record;
