//! Where everything stands at the start of a run: the assembly plate under the target
//! structure, the pick plate with the loose bricks (drawn, or read from a WorkBenchMark ground
//! truth file's `initial_blocks`) and the staging area where subassemblies are built, along
//! the pick plate's edge nearest the assembly plate (so both stay well inside the arms' reach).
//!
//! Frames: the robot `base` has z up with the table top at z = 0. The `assembly_plate` frame is
//! the target spec's frame (so spec coordinates are plate coordinates); the plate's studs lie on
//! the spec's own lattice. The midpoint between the structure and the pick area sits at
//! [`WORKSPACE_CENTRE_M`] in front of the robot.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::{Rng, RngExt};
use serde::Deserialize;

use crate::model::pose::yaw_pose;
use crate::model::{TargetSpec, yaml::parse_yaml};

use super::SynthError;
use super::scene::{PLATE_THICKNESS_M, STUD_HEIGHT_M};

/// Where the midpoint between structure and pick area goes, in `base` (metres).
pub const WORKSPACE_CENTRE_M: [f64; 2] = [0.45, 0.0];
/// Studs of margin around the structure on the assembly plate.
pub const ASSEMBLY_MARGIN_STUDS: u32 = 3;
/// Free space between the two plates (metres).
pub const PLATE_GAP_M: f64 = 0.04;
/// Smallest clearance between drawn loose bricks (the 3 cm).
pub const MIN_LOOSE_CLEARANCE_M: f64 = 0.03;

/// A plate's studs: count and the minimum corner of cell (0, 0) in the plate frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateGrid {
    pub studs: [u32; 2],
    pub grid_origin_m: [f64; 2],
}

impl PlateGrid {
    /// Centre of the plate's stud area in the plate frame.
    pub fn centre_m(&self, pitch_m: f64) -> [f64; 2] {
        [
            self.grid_origin_m[0] + self.studs[0] as f64 * pitch_m / 2.0,
            self.grid_origin_m[1] + self.studs[1] as f64 * pitch_m / 2.0,
        ]
    }
}

/// The starting layout of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub base_from_assembly_plate: Isometry3<f64>,
    pub base_from_pick_plate: Isometry3<f64>,
    pub assembly_grid: PlateGrid,
    pub pick_grid: PlateGrid,
    /// Cell (in pick-plate cells) where the staging area for subassemblies begins.
    pub staging_min_cell: [i32; 2],
    /// Body-centre pose of every spec brick in `base`, in spec order.
    pub initial: Vec<Isometry3<f64>>,
    pub pitch_m: f64,
}

/// A loose brick as a WorkBenchMark ground-truth file gives it (`initial_blocks`).
#[derive(Debug, Clone, Deserialize)]
struct InitialBlock {
    name: String,
    pos: [f64; 3],
    #[serde(default)]
    rotation: Option<[f64; 3]>,
}

#[derive(Debug, Clone, Deserialize)]
struct InitialDoc {
    initial_blocks: Option<Vec<InitialBlock>>,
}

/// A loose brick's pose in the assembly-plate frame: footprint centre, bottom z, yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoosePose {
    pub centre_m: [f64; 2],
    pub bottom_z_m: f64,
    pub yaw_rad: f64,
}

/// Reads `initial_blocks` from a WorkBenchMark ground-truth file (same frame as its `blocks`),
/// one pose per spec brick, matched by name. `source` names the file in errors.
pub fn initial_from_yaml(
    text: &str,
    source: &str,
    spec: &TargetSpec,
) -> Result<Vec<LoosePose>, SynthError> {
    let bad = |message: String| SynthError::Initial {
        file: source.to_string(),
        message,
    };
    let doc: InitialDoc = parse_yaml(text).map_err(|e| bad(e.to_string()))?;
    let blocks = doc
        .initial_blocks
        .ok_or_else(|| bad("no `initial_blocks:` list".into()))?;
    spec.bricks
        .iter()
        .map(|b| {
            let block = blocks
                .iter()
                .find(|x| x.name == b.name)
                .ok_or_else(|| bad(format!("brick {:?} has no initial pose", b.name)))?;
            if block.pos.iter().any(|v| !v.is_finite() || v.abs() > 10.0) {
                return Err(bad(format!(
                    "brick {:?}: field pos: not a finite position within 10 m",
                    b.name
                )));
            }
            let yaw_deg = block.rotation.map_or(0.0, |r| r[2]);
            if !yaw_deg.is_finite() {
                return Err(bad(format!(
                    "brick {:?}: field rotation: not finite",
                    b.name
                )));
            }
            Ok(LoosePose {
                centre_m: [block.pos[0], block.pos[1]],
                bottom_z_m: block.pos[2],
                yaw_rad: yaw_deg.to_radians(),
            })
        })
        .collect()
}

/// Footprint (x, y extent in metres) of a brick type at yaw 0.
fn extent_m(studs: [u32; 2], pitch_m: f64) -> [f64; 2] {
    [studs[0] as f64 * pitch_m, studs[1] as f64 * pitch_m]
}

/// The structure's cell bounds: (min cell, one past the max cell).
fn structure_bounds(spec: &TargetSpec) -> ([i32; 2], [i32; 2]) {
    let mut lo = [i32::MAX; 2];
    let mut hi = [i32::MIN; 2];
    for b in &spec.bricks {
        let end = b.footprint.end();
        for a in 0..2 {
            lo[a] = lo[a].min(b.footprint.min[a]);
            hi[a] = hi[a].max(end[a]);
        }
    }
    (lo, hi)
}

/// The assembly plate: the structure's cells plus a margin, on the spec's own lattice.
fn assembly_grid(spec: &TargetSpec) -> PlateGrid {
    let (lo, hi) = structure_bounds(spec);
    let m = ASSEMBLY_MARGIN_STUDS as i32;
    let p = spec.stud_pitch_m;
    PlateGrid {
        studs: [
            (hi[0] - lo[0] + 2 * m) as u32,
            (hi[1] - lo[1] + 2 * m) as u32,
        ],
        grid_origin_m: [
            spec.lattice_origin_m[0] + (lo[0] - m) as f64 * p,
            spec.lattice_origin_m[1] + (lo[1] - m) as f64 * p,
        ],
    }
}

/// Slots for drawn loose bricks: a grid `cols` wide, spaced so that any two bricks at any yaw
/// keep [`MIN_LOOSE_CLEARANCE_M`], with a little random jitter that keeps it.
fn draw_loose<R: Rng>(spec: &TargetSpec, rng: &mut R) -> (Vec<([f64; 2], f64)>, [f64; 2]) {
    let p = spec.stud_pitch_m;
    let diag = spec
        .bricks
        .iter()
        .map(|b| {
            let e = extent_m(b.studs, p);
            (e[0] * e[0] + e[1] * e[1]).sqrt()
        })
        .fold(0.0, f64::max);
    let jitter = 0.005;
    let slot = diag + MIN_LOOSE_CLEARANCE_M + 2.0 * jitter;
    let n = spec.bricks.len();
    let cols = (n as f64).sqrt().ceil().max(1.0) as usize;
    let rows = n.div_ceil(cols);
    let size = [cols as f64 * slot, rows as f64 * slot];
    let poses = (0..n)
        .map(|k| {
            let (r, c) = (k / cols, k % cols);
            let centre = [
                (c as f64 + 0.5) * slot - size[0] / 2.0 + rng.random_range(-jitter..=jitter),
                (r as f64 + 0.5) * slot - size[1] / 2.0 + rng.random_range(-jitter..=jitter),
            ];
            (
                centre,
                rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
            )
        })
        .collect();
    (poses, size)
}

/// Largest subassembly footprint the staging area must hold (cells), from the plan.
pub fn staging_cells(units: &[Vec<usize>], spec: &TargetSpec) -> [u32; 2] {
    let mut out = [0u32; 2];
    for unit in units {
        let mut lo = [i32::MAX; 2];
        let mut hi = [i32::MIN; 2];
        for &i in unit {
            let f = spec.bricks[i].footprint;
            for a in 0..2 {
                lo[a] = lo[a].min(f.min[a]);
                hi[a] = hi[a].max(f.end()[a]);
            }
        }
        for a in 0..2 {
            out[a] = out[a].max((hi[a] - lo[a]).max(0) as u32);
        }
    }
    out
}

/// Rows of pick-plate cells the staging area adds (the unit's cells plus a margin row).
fn staging_rows(staging: [u32; 2]) -> u32 {
    if staging == [0, 0] { 0 } else { staging[1] + 1 }
}

fn pose_in_plate(centre: [f64; 2], z: f64, yaw_rad: f64) -> Isometry3<f64> {
    yaw_pose([centre[0], centre[1], z], yaw_rad)
}

/// Lays out a run. `initial` (from [`initial_from_yaml`]) fixes the loose bricks, in the
/// assembly-plate frame; without it they are drawn with `rng`. `staging` is the subassembly
/// footprint the pick plate must also hold ([0, 0] for a plan without units).
pub fn layout<R: Rng>(
    spec: &TargetSpec,
    initial: Option<&[LoosePose]>,
    staging: [u32; 2],
    rng: &mut R,
) -> Layout {
    let p = spec.stud_pitch_m;
    let assembly = assembly_grid(spec);
    let structure_centre = assembly.centre_m(p);
    let half_assembly_y = assembly.studs[1] as f64 * p / 2.0;
    // Loose bricks in the assembly-plate frame (footprint centre, bottom z, yaw).
    let loose: Vec<LoosePose> = match initial {
        Some(given) => given.to_vec(),
        None => {
            let (slots, size) = draw_loose(spec, rng);
            // The pick plate's +y edge faces the assembly plate across the gap; the staging
            // rows lie along that edge, the loose bricks beyond them.
            let centre_y = structure_centre[1]
                - half_assembly_y
                - PLATE_GAP_M
                - staging_rows(staging) as f64 * p
                - (size[1] + 2.0 * p) / 2.0;
            slots
                .into_iter()
                .map(|(c, yaw)| LoosePose {
                    centre_m: [structure_centre[0] + c[0], centre_y + c[1]],
                    bottom_z_m: STUD_HEIGHT_M,
                    yaw_rad: yaw,
                })
                .collect()
        }
    };
    // The pick plate covers the loose bricks (and the staging area beside them).
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for (l, b) in loose.iter().zip(&spec.bricks) {
        let e = extent_m(b.studs, p);
        let r = (e[0] * e[0] + e[1] * e[1]).sqrt() / 2.0;
        for a in 0..2 {
            lo[a] = lo[a].min(l.centre_m[a] - r);
            hi[a] = hi[a].max(l.centre_m[a] + r);
        }
    }
    let loose_cells = [
        ((hi[0] - lo[0]) / p).ceil() as u32 + 2,
        ((hi[1] - lo[1]) / p).ceil() as u32 + 2,
    ];
    let pick_studs = [
        loose_cells[0].max(staging[0] + 2),
        loose_cells[1] + staging_rows(staging),
    ];
    let pick_top_z = loose.iter().map(|l| l.bottom_z_m).fold(f64::MAX, f64::min) - STUD_HEIGHT_M;
    let plate_from_assembly = Translation3::new(-(lo[0] - p), -(lo[1] - p), -pick_top_z);
    let pick_grid = PlateGrid {
        studs: pick_studs,
        grid_origin_m: [0.0, 0.0],
    };
    // assembly-plate frame → pick-plate frame: a pure translation (both z up, same axes).
    let assembly_from_pick = plate_from_assembly.inverse();
    let pick_centre_in_assembly = assembly_from_pick
        * nalgebra::Point3::new(
            pick_studs[0] as f64 * p / 2.0,
            pick_studs[1] as f64 * p / 2.0,
            0.0,
        );
    let mid = [
        (structure_centre[0] + pick_centre_in_assembly.x) / 2.0,
        (structure_centre[1] + pick_centre_in_assembly.y) / 2.0,
    ];
    let base_from_assembly_plate = Isometry3::from_parts(
        Translation3::new(
            WORKSPACE_CENTRE_M[0] - mid[0],
            WORKSPACE_CENTRE_M[1] - mid[1],
            PLATE_THICKNESS_M,
        ),
        UnitQuaternion::identity(),
    );
    let base_from_pick_plate = base_from_assembly_plate
        * Isometry3::from_parts(assembly_from_pick, UnitQuaternion::identity());
    let initial = loose
        .iter()
        .zip(&spec.bricks)
        .map(|(l, b)| {
            base_from_assembly_plate
                * pose_in_plate(l.centre_m, l.bottom_z_m + b.height_m / 2.0, l.yaw_rad)
        })
        .collect();
    Layout {
        base_from_assembly_plate,
        base_from_pick_plate,
        assembly_grid: assembly,
        pick_grid,
        staging_min_cell: [
            (pick_studs[0] - staging[0]) as i32 / 2,
            loose_cells[1] as i32,
        ],
        initial,
        pitch_m: p,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Catalog;
    use nalgebra::Vector3;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn reference() -> TargetSpec {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/datasets/structures/reference-7.yaml"
        ))
        .unwrap();
        TargetSpec::from_yaml(&text, Catalog::embedded()).unwrap()
    }

    #[test]
    fn drawn_bricks_are_apart_flat_and_on_the_pick_plate() {
        let spec = reference();
        let l = layout(&spec, None, [0, 0], &mut ChaCha8Rng::seed_from_u64(3));
        let p = spec.stud_pitch_m;
        let plate_from_base = l.base_from_pick_plate.inverse();
        for (i, a) in l.initial.iter().enumerate() {
            // Flat: z axis up.
            assert!((a.rotation * Vector3::z()).z > 0.999_999);
            // On the pick plate, resting on the stud tops.
            let local = plate_from_base * a;
            let h = spec.bricks[i].height_m;
            assert!((local.translation.z - (STUD_HEIGHT_M + h / 2.0)).abs() < 1e-9);
            let size = [
                l.pick_grid.studs[0] as f64 * p,
                l.pick_grid.studs[1] as f64 * p,
            ];
            assert!(local.translation.x > 0.0 && local.translation.x < size[0]);
            assert!(local.translation.y > 0.0 && local.translation.y < size[1]);
            for (j, b) in l.initial.iter().enumerate().skip(i + 1) {
                let ea = extent_m(spec.bricks[i].studs, p);
                let eb = extent_m(spec.bricks[j].studs, p);
                let ra = (ea[0].hypot(ea[1])) / 2.0;
                let rb = (eb[0].hypot(eb[1])) / 2.0;
                let d = (a.translation.vector - b.translation.vector).xy().norm();
                assert!(d - ra - rb >= MIN_LOOSE_CLEARANCE_M - 1e-9, "{i} {j}: {d}");
            }
        }
    }

    #[test]
    fn initial_blocks_are_read_in_the_spec_frame() {
        let dir = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../shared/external/workbenchmark/ground_truth/tier1"
        );
        let text = std::fs::read_to_string(format!("{dir}/task_001.yaml")).unwrap();
        let spec = TargetSpec::from_yaml(&text, Catalog::embedded()).unwrap();
        let loose = initial_from_yaml(&text, "task_001.yaml", &spec).unwrap();
        assert_eq!(loose.len(), spec.bricks.len());
        assert_eq!(loose[0].centre_m, [0.3776, -0.114]);
        assert_eq!(loose[0].bottom_z_m, 0.0495);
        let l = layout(
            &spec,
            Some(&loose),
            [0, 0],
            &mut ChaCha8Rng::seed_from_u64(0),
        );
        // The given pose, carried into base through the assembly plate.
        let want = l.base_from_assembly_plate
            * nalgebra::Point3::new(0.3776, -0.114, 0.0495 + spec.bricks[0].height_m / 2.0);
        assert!((l.initial[0].translation.vector - want.coords).norm() < 1e-12);
        let err = initial_from_yaml("blocks: []\n", "x.yaml", &spec)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("x.yaml") && err.contains("initial_blocks"),
            "{err}"
        );
    }
}
