//! Fault injection: the modes of the reference error analysis as causes with a magnitude, where
//! they are injected (`MODE@STEP[:MAG]` on the command line, or drawn from a profile's rates),
//! and their default magnitudes.
//!
//! This module only says *which* fault happens *where*; `execute` turns each into its visible
//! consequence (poses, gripper width, events). MAG units: metres for `off_center_closure`,
//! `high_grasp_point`, `accumulated_offset`, `grasp_slip` and `incomplete_insertion`; degrees for
//! `small_part_tilt`; a count for `missed_grasp`, `press_topple` and `phantom_detection`;
//! `timeout` takes none.

use std::fmt;
use std::str::FromStr;

use rand::{Rng, RngExt};

use super::SynthError;

/// A fault mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FaultMode {
    OffCenterClosure,
    HighGraspPoint,
    SmallPartTilt,
    AccumulatedOffset,
    GraspSlip,
    MissedGrasp,
    IncompleteInsertion,
    PressTopple,
    PhantomDetection,
    Timeout,
}

/// The unit a mode's magnitude is given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MagnitudeUnit {
    Metres,
    Degrees,
    Count,
    None,
}

impl FaultMode {
    pub const ALL: [FaultMode; 10] = [
        FaultMode::OffCenterClosure,
        FaultMode::HighGraspPoint,
        FaultMode::SmallPartTilt,
        FaultMode::AccumulatedOffset,
        FaultMode::GraspSlip,
        FaultMode::MissedGrasp,
        FaultMode::IncompleteInsertion,
        FaultMode::PressTopple,
        FaultMode::PhantomDetection,
        FaultMode::Timeout,
    ];

    /// The name used on the command line, in `/gt/fault` and in labels.
    pub fn name(self) -> &'static str {
        match self {
            FaultMode::OffCenterClosure => "off_center_closure",
            FaultMode::HighGraspPoint => "high_grasp_point",
            FaultMode::SmallPartTilt => "small_part_tilt",
            FaultMode::AccumulatedOffset => "accumulated_offset",
            FaultMode::GraspSlip => "grasp_slip",
            FaultMode::MissedGrasp => "missed_grasp",
            FaultMode::IncompleteInsertion => "incomplete_insertion",
            FaultMode::PressTopple => "press_topple",
            FaultMode::PhantomDetection => "phantom_detection",
            FaultMode::Timeout => "timeout",
        }
    }

    pub fn unit(self) -> MagnitudeUnit {
        match self {
            FaultMode::OffCenterClosure
            | FaultMode::HighGraspPoint
            | FaultMode::AccumulatedOffset
            | FaultMode::GraspSlip
            | FaultMode::IncompleteInsertion => MagnitudeUnit::Metres,
            FaultMode::SmallPartTilt => MagnitudeUnit::Degrees,
            FaultMode::MissedGrasp | FaultMode::PressTopple | FaultMode::PhantomDetection => {
                MagnitudeUnit::Count
            }
            FaultMode::Timeout => MagnitudeUnit::None,
        }
    }

    /// The magnitude used when `MAG` is left out: clearly visible, yet what the reference
    /// analysis saw on the real robot.
    pub fn default_magnitude(self) -> f64 {
        match self {
            FaultMode::OffCenterClosure => 0.006,
            FaultMode::HighGraspPoint => 0.007,
            FaultMode::SmallPartTilt => 8.0,
            FaultMode::AccumulatedOffset => 0.0015,
            FaultMode::GraspSlip => 0.006,
            FaultMode::MissedGrasp => 1.0,
            FaultMode::IncompleteInsertion => 0.004,
            FaultMode::PressTopple => 1.0,
            FaultMode::PhantomDetection => 1.0,
            FaultMode::Timeout => 0.0,
        }
    }

    /// The accepted magnitude range (inclusive): beyond it the consequence model stops being
    /// physical (e.g. an insertion gap above 8 mm is no longer "resting on the studs").
    pub fn magnitude_range(self) -> (f64, f64) {
        match self {
            FaultMode::OffCenterClosure => (0.0, 0.015),
            FaultMode::HighGraspPoint => (0.0, 0.012),
            FaultMode::SmallPartTilt => (0.0, 30.0),
            FaultMode::AccumulatedOffset => (0.0, 0.004),
            FaultMode::GraspSlip => (0.0, 0.05),
            FaultMode::MissedGrasp | FaultMode::PhantomDetection => (1.0, 5.0),
            FaultMode::PressTopple => (1.0, 10.0),
            FaultMode::IncompleteInsertion => (0.002, 0.008),
            FaultMode::Timeout => (0.0, 0.0),
        }
    }
}

impl fmt::Display for FaultMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FaultMode {
    /// The mode of a name, or why there is none.
    fn from_name(name: &str) -> Result<FaultMode, String> {
        FaultMode::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                format!(
                    "unknown mode (one of {})",
                    FaultMode::ALL.map(FaultMode::name).join(", ")
                )
            })
    }
}

impl FromStr for FaultMode {
    type Err = SynthError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        FaultMode::from_name(s).map_err(|message| SynthError::Fault {
            spec: s.to_string(),
            message,
        })
    }
}

/// One injected fault: a mode at a step of the executed plan, with its magnitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    pub mode: FaultMode,
    /// 0-based index in the executed plan.
    pub step: usize,
    pub magnitude: f64,
}

impl Fault {
    /// Parses `MODE@STEP[:MAG]`, checking the magnitude against the mode's range.
    pub fn parse(text: &str) -> Result<Fault, SynthError> {
        let bad = |message: String| SynthError::Fault {
            spec: text.to_string(),
            message,
        };
        let (mode, rest) = text
            .split_once('@')
            .ok_or_else(|| bad("expected MODE@STEP[:MAG]".into()))?;
        let mode = FaultMode::from_name(mode.trim()).map_err(bad)?;
        let (step, magnitude) = match rest.split_once(':') {
            Some((s, m)) => (s, Some(m)),
            None => (rest, None),
        };
        let step: usize = step
            .trim()
            .parse()
            .map_err(|_| bad(format!("step {step:?} is not a non-negative integer")))?;
        let magnitude = match magnitude {
            Some(m) => m
                .trim()
                .parse::<f64>()
                .map_err(|_| bad(format!("magnitude {m:?} is not a number")))?,
            None => mode.default_magnitude(),
        };
        let fault = Fault {
            mode,
            step,
            magnitude,
        };
        fault.check().map_err(bad)?;
        Ok(fault)
    }

    fn check(&self) -> Result<(), String> {
        let (lo, hi) = self.mode.magnitude_range();
        if !self.magnitude.is_finite() || self.magnitude < lo || self.magnitude > hi {
            return Err(format!(
                "magnitude {} is outside [{lo}, {hi}] {}",
                self.magnitude,
                unit_name(self.mode.unit())
            ));
        }
        if self.mode.unit() == MagnitudeUnit::Count && self.magnitude.fract() != 0.0 {
            return Err(format!("magnitude {} is not a whole count", self.magnitude));
        }
        Ok(())
    }

    /// Whole-count magnitude (for the count modes).
    pub fn count(&self) -> usize {
        self.magnitude.max(0.0) as usize
    }
}

impl fmt::Display for Fault {
    /// `MODE@STEP:MAG`, as [`Fault::parse`] reads it back.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}@{}:{}", self.mode, self.step, self.magnitude)
    }
}

fn unit_name(unit: MagnitudeUnit) -> &'static str {
    match unit {
        MagnitudeUnit::Metres => "m",
        MagnitudeUnit::Degrees => "deg",
        MagnitudeUnit::Count => "(count)",
        MagnitudeUnit::None => "(no magnitude)",
    }
}

/// Per-step probability of each mode and the range its magnitude is drawn from.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultRate {
    pub mode: FaultMode,
    pub per_step: f64,
    pub magnitude: (f64, f64),
}

/// Draws faults for a plan of `steps` steps. At most one fault per step (the first mode whose
/// draw hits, in the order of `rates`), `accumulated_offset` at most once per run (it lasts to
/// the end), and `timeout` never (a run times out by itself when it is slow).
pub fn draw_faults<R: Rng>(rates: &[FaultRate], steps: usize, rng: &mut R) -> Vec<Fault> {
    let mut out = Vec::new();
    let mut offset_drawn = false;
    for step in 0..steps {
        for rate in rates {
            if rate.mode == FaultMode::Timeout
                || (rate.mode == FaultMode::AccumulatedOffset && offset_drawn)
            {
                continue;
            }
            if rng.random::<f64>() < rate.per_step {
                let (lo, hi) = rate.magnitude;
                let mut magnitude = lo + (hi - lo) * rng.random::<f64>();
                magnitude = match rate.mode.unit() {
                    MagnitudeUnit::Count => magnitude.round().max(1.0),
                    // A tenth of a millimetre, a tenth of a degree: what a label needs.
                    MagnitudeUnit::Metres => (magnitude * 1e4).round() / 1e4,
                    MagnitudeUnit::Degrees => (magnitude * 10.0).round() / 10.0,
                    MagnitudeUnit::None => 0.0,
                };
                offset_drawn |= rate.mode == FaultMode::AccumulatedOffset;
                out.push(Fault {
                    mode: rate.mode,
                    step,
                    magnitude,
                });
                break;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn parses_mode_step_and_magnitude() {
        let f = Fault::parse("off_center_closure@2:0.004").unwrap();
        assert_eq!(f.mode, FaultMode::OffCenterClosure);
        assert_eq!(f.step, 2);
        assert_eq!(f.magnitude, 0.004);
        let f = Fault::parse("missed_grasp@0").unwrap();
        assert_eq!(f.magnitude, 1.0);
        assert_eq!(Fault::parse("timeout@3").unwrap().mode, FaultMode::Timeout);
    }

    #[test]
    fn rejects_bad_specs_with_the_reason() {
        for (text, needle) in [
            ("off_center_closure", "expected MODE@STEP"),
            ("wobble@1", "unknown mode"),
            ("grasp_slip@x", "not a non-negative integer"),
            ("grasp_slip@1:abc", "not a number"),
            ("incomplete_insertion@1:0.02", "outside"),
            ("missed_grasp@1:1.5", "whole count"),
            ("small_part_tilt@1:NaN", "outside"),
        ] {
            let err = Fault::parse(text).unwrap_err().to_string();
            assert!(err.contains(needle), "{text}: {err}");
            assert!(err.contains(text), "{text}: {err}");
        }
    }

    #[test]
    fn every_mode_round_trips_its_name() {
        for m in FaultMode::ALL {
            assert_eq!(m.name().parse::<FaultMode>().unwrap(), m);
            let (lo, hi) = m.magnitude_range();
            let d = m.default_magnitude();
            assert!(lo <= d && d <= hi || m == FaultMode::Timeout, "{m}");
        }
    }

    #[test]
    fn drawn_faults_follow_the_rates_and_are_deterministic() {
        let rates = [
            FaultRate {
                mode: FaultMode::MissedGrasp,
                per_step: 0.5,
                magnitude: (1.0, 2.0),
            },
            FaultRate {
                mode: FaultMode::AccumulatedOffset,
                per_step: 1.0,
                magnitude: (0.001, 0.002),
            },
        ];
        let a = draw_faults(&rates, 400, &mut ChaCha8Rng::seed_from_u64(1));
        let b = draw_faults(&rates, 400, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(a, b);
        let missed = a
            .iter()
            .filter(|f| f.mode == FaultMode::MissedGrasp)
            .count();
        assert!((160..240).contains(&missed), "{missed}");
        let offsets = a
            .iter()
            .filter(|f| f.mode == FaultMode::AccumulatedOffset)
            .count();
        assert_eq!(offsets, 1);
        assert!(
            a.iter()
                .all(|f| f.count() >= 1 || f.mode != FaultMode::MissedGrasp)
        );
    }
}
