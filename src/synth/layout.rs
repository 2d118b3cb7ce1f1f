//! Where everything stands at the start of a run: the assembly plate under the target
//! structure, the pick plate with the loose bricks (drawn, or read from a WorkBenchMark ground
//! truth file's `initial_blocks`) and the staging area where subassemblies are built, along
//! the pick plate's edge nearest the assembly plate (so both stay well inside the arms' reach).
//!
//! Frames: the robot `base` has z up with the table top at z = 0. The `assembly_plate` frame is
//! the target spec's frame (so spec coordinates are plate coordinates); the plate's studs lie on
//! the spec's own lattice. The base stands beside the gap between the two plates, as the
//! reference setup places its arm, where every point the run reaches (the structure, the loose
//! bricks, the staging area) lies deepest inside [`REACH_BAND_M`] ([`place_base`]), turned so
//! that they lie in front of it (+x).

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::{Rng, RngExt};
use serde::Deserialize;

use crate::model::pose::yaw_pose;
use crate::model::{TargetSpec, yaml::parse_yaml};

use super::SynthError;
use super::scene::{PLATE_THICKNESS_M, STUD_HEIGHT_M};

/// Distances from the base axis (m) within which both arms reach every TCP pose a run asks
/// for (tool pointing down, any turn about the vertical, from the table to above the tallest
/// tier structure); [`place_base`] keeps every point of a layout inside it.
pub const REACH_BAND_M: [f64; 2] = [0.30, 0.70];
/// Step of the search along the plates' bisector in [`place_base`] (m).
const BASE_SEARCH_STEP_M: f64 = 0.0025;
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
    /// Centre of everything the run reaches (structure, loose bricks, staging area) in `base`
    /// (x, y; metres): where the table is centred.
    pub workspace_centre_m: [f64; 2],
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

/// Corners of a `extent` rectangle centred at `centre`, turned `yaw_rad`.
fn rectangle_corners(centre: [f64; 2], extent: [f64; 2], yaw_rad: f64) -> [[f64; 2]; 4] {
    let (s, c) = yaw_rad.sin_cos();
    [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(u, v)| {
        let (x, y) = (u * extent[0] / 2.0, v * extent[1] / 2.0);
        [centre[0] + c * x - s * y, centre[1] + s * x + c * y]
    })
}

/// Smallest margin of `points` to the edges of `band` as seen from `base` (negative: some
/// point lies outside).
fn band_margin_m(base: [f64; 2], points: &[[f64; 2]], band: [f64; 2]) -> f64 {
    points
        .iter()
        .map(|p| {
            let d = (p[0] - base[0]).hypot(p[1] - base[1]);
            (d - band[0]).min(band[1] - d)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Where the robot base stands, as `base_from_plate` for points given in that plate's frame
/// (`z` lifts the plate frame above the base's, the table top).
///
/// The base goes on the perpendicular bisector of `from`–`to` (the two plates' centres), at the
/// offset where `points` lie deepest inside `band` (the largest margin to either edge; the
/// first such offset from the `-` side on a tie), and is turned so that its +x axis points at
/// the midpoint of `from`–`to`. A set that fits nowhere gets the offset where it sticks out
/// least.
pub fn place_base(
    points: &[[f64; 2]],
    from: [f64; 2],
    to: [f64; 2],
    band: [f64; 2],
    z: f64,
) -> Isometry3<f64> {
    let mid = [(from[0] + to[0]) / 2.0, (from[1] + to[1]) / 2.0];
    let along = [to[0] - from[0], to[1] - from[1]];
    let length = along[0].hypot(along[1]);
    let normal = if length > 1e-9 {
        [-along[1] / length, along[0] / length]
    } else {
        [0.0, 1.0]
    };
    let reach = band[1] * 2.0;
    let steps = (reach / BASE_SEARCH_STEP_M).ceil() as i32;
    let at = |t: f64| [mid[0] + normal[0] * t, mid[1] + normal[1] * t];
    let (mut best_t, mut best_margin) = (band[1], f64::NEG_INFINITY);
    for k in -steps..=steps {
        let t = k as f64 * BASE_SEARCH_STEP_M;
        let margin = band_margin_m(at(t), points, band);
        if margin > best_margin {
            (best_t, best_margin) = (t, margin);
        }
    }
    let base = at(best_t);
    let yaw = (mid[1] - base[1]).atan2(mid[0] - base[0]);
    yaw_pose([base[0], base[1], -z], yaw).inverse()
}

/// Every point (x, y in the assembly-plate frame) a run reaches: the corners of the target
/// bricks, of the loose bricks and of the staging area.
fn reached_points(
    spec: &TargetSpec,
    loose: &[LoosePose],
    staging_in_assembly: Option<([f64; 2], [f64; 2])>,
) -> Vec<[f64; 2]> {
    let p = spec.stud_pitch_m;
    let mut points = Vec::with_capacity(8 * spec.bricks.len() + 4);
    for b in &spec.bricks {
        let lo = [0, 1].map(|a| spec.lattice_origin_m[a] + b.footprint.min[a] as f64 * p);
        let hi = [0, 1].map(|a| spec.lattice_origin_m[a] + b.footprint.end()[a] as f64 * p);
        points.extend([
            [lo[0], lo[1]],
            [hi[0], lo[1]],
            [hi[0], hi[1]],
            [lo[0], hi[1]],
        ]);
    }
    for (l, b) in loose.iter().zip(&spec.bricks) {
        points.extend(rectangle_corners(
            l.centre_m,
            extent_m(b.studs, p),
            l.yaw_rad,
        ));
    }
    if let Some((lo, hi)) = staging_in_assembly {
        points.extend([
            [lo[0], lo[1]],
            [hi[0], lo[1]],
            [hi[0], hi[1]],
            [lo[0], hi[1]],
        ]);
    }
    points
}

/// The staging area's corners (min, max) in the assembly-plate frame: `staging` cells from
/// pick-plate cell `min_cell`.
fn staging_corners(
    assembly_from_pick: &Translation3<f64>,
    min_cell: [i32; 2],
    staging: [u32; 2],
    pitch_m: f64,
) -> ([f64; 2], [f64; 2]) {
    let corner = |cell: [i32; 2]| {
        let q = assembly_from_pick
            * nalgebra::Point3::new(cell[0] as f64 * pitch_m, cell[1] as f64 * pitch_m, 0.0);
        [q.x, q.y]
    };
    (
        corner(min_cell),
        corner([
            min_cell[0] + staging[0] as i32,
            min_cell[1] + staging[1] as i32,
        ]),
    )
}

/// Centre of the bounding box of `points` (x, y in the plate frame) in `base`.
fn bounding_centre_m(base_from_plate: &Isometry3<f64>, points: &[[f64; 2]]) -> [f64; 2] {
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for q in points {
        let b = base_from_plate * nalgebra::Point3::new(q[0], q[1], 0.0);
        for (a, v) in [b.x, b.y].into_iter().enumerate() {
            lo[a] = lo[a].min(v);
            hi[a] = hi[a].max(v);
        }
    }
    [0, 1].map(|a| (lo[a] + hi[a]) / 2.0)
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
    let staging_min_cell = [
        (pick_studs[0] - staging[0]) as i32 / 2,
        loose_cells[1] as i32,
    ];
    let staging_in_assembly = (staging != [0, 0])
        .then(|| staging_corners(&assembly_from_pick, staging_min_cell, staging, p));
    let points = reached_points(spec, &loose, staging_in_assembly);
    let base_from_assembly_plate = place_base(
        &points,
        structure_centre,
        [pick_centre_in_assembly.x, pick_centre_in_assembly.y],
        REACH_BAND_M,
        PLATE_THICKNESS_M,
    );
    let workspace_centre_m = bounding_centre_m(&base_from_assembly_plate, &points);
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
        staging_min_cell,
        initial,
        pitch_m: p,
        workspace_centre_m,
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

    /// Distances from the base axis of every point `layout` made the run reach.
    fn reached_distances(spec: &TargetSpec, loose: Option<&[LoosePose]>) -> Vec<f64> {
        let l = layout(spec, loose, [0, 0], &mut ChaCha8Rng::seed_from_u64(1));
        let plate_from_base = l.base_from_assembly_plate.inverse();
        let loose: Vec<LoosePose> = l
            .initial
            .iter()
            .map(|pose| {
                let local = plate_from_base * pose;
                LoosePose {
                    centre_m: [local.translation.x, local.translation.y],
                    bottom_z_m: 0.0,
                    yaw_rad: local.rotation.euler_angles().2,
                }
            })
            .collect();
        reached_points(spec, &loose, None)
            .iter()
            .map(|q| {
                let b = l.base_from_assembly_plate * nalgebra::Point3::new(q[0], q[1], 0.0);
                b.x.hypot(b.y)
            })
            .collect()
    }

    #[test]
    fn benchmark_and_drawn_layouts_lie_inside_the_reach_band() {
        let dir = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../shared/external/workbenchmark/ground_truth"
        );
        // Tier 3 task 1: loose bricks 0.25–0.63 m out along x, 0.4 m from the targets.
        let text = std::fs::read_to_string(format!("{dir}/tier3/task_001.yaml")).unwrap();
        let spec = TargetSpec::from_yaml(&text, Catalog::embedded()).unwrap();
        let loose = initial_from_yaml(&text, "task_001.yaml", &spec).unwrap();
        let drawn = reference();
        for (name, spec, d) in [
            ("benchmark", &spec, reached_distances(&spec, Some(&loose))),
            ("drawn", &drawn, reached_distances(&drawn, None)),
        ] {
            // Four corners of each target brick and of each loose one.
            assert_eq!(d.len(), 8 * spec.bricks.len(), "{name}");
            for d in d {
                assert!(
                    d > REACH_BAND_M[0] && d < REACH_BAND_M[1],
                    "{name}: {d:.3} m"
                );
            }
        }
        // The base faces the plates: their middle lies on its +x axis.
        let l = layout(
            &spec,
            Some(&loose),
            [0, 0],
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        let [x, y] = l.workspace_centre_m;
        assert!(x > 0.3 && y.abs() < 0.2 * x, "{x} {y}");
    }

    #[test]
    fn the_base_goes_beside_the_gap_where_the_points_sit_deepest_in_the_band() {
        // Two points 0.6 m apart: the base on their bisector, 0.4 m off the line, both at 0.5 m.
        let points = [[0.0, 0.3], [0.0, -0.3]];
        let base_from_plate = place_base(&points, points[0], points[1], [0.3, 0.7], 0.01);
        let plate_from_base = base_from_plate.inverse();
        let base = plate_from_base.translation.vector;
        assert!(
            (base.x.abs() - 0.4).abs() < 1e-9 && base.y.abs() < 1e-9,
            "{base}"
        );
        assert!((base.z + 0.01).abs() < 1e-12);
        // The first tie from the `-` side of the bisector's normal (here −x), facing +x.
        assert!(base.x < 0.0);
        let mid = base_from_plate * nalgebra::Point3::new(0.0, 0.0, 0.0);
        assert!((mid.x - 0.4).abs() < 1e-9 && mid.y.abs() < 1e-9, "{mid}");
        for q in points {
            let b = base_from_plate * nalgebra::Point3::new(q[0], q[1], 0.0);
            assert!((b.x.hypot(b.y) - 0.5).abs() < 1e-9);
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
