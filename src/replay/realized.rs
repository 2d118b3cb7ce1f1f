//! The realized structure: bricks as perceived (or, for evaluation, as the truth has them) in the
//! `assembly_plate` frame, snapped to the lattice, with their connections, matched to the target
//! spec and measured against it.
//!
//! - **Geometry of one brick** ([`BrickGeometry`]): yaw of its long side (types of one footprint
//!   are one class, `brick_2x4` and `brick_4x2` alike), tilt, the lowest corner of its bottom
//!   face and the seat gap (that corner's height above the nearest layer below it).
//! - **Matching**: bricks of one footprint class and colour are interchangeable, so each group is
//!   paired by the optimal assignment ([`crate::model::assignment::assign`]) of the reference
//!   benchmark's cost xy / 6 mm + |dz| / 4 mm + yaw / 8° (`replay.match_*`), yaw modulo the
//!   type's symmetry.
//! - **Connections**: a brick rests on the lattice when its yaw is within 8° of the grid's, its
//!   centre within 4 mm of the snapped position and its lowest corner within one stud of its seat
//!   at a layer's height; such a brick sits on studs (the plate's, or a brick's below it, seen or
//!   not) and is on the main structure; a brick in the assembly area
//!   (the target's footprint grown by four studs) outside it is a stability violation.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::model::assignment::assign;
use crate::model::structure::Footprint;
use crate::model::{Catalog, TargetSpec};
use crate::perception::detection::yaw_symmetry_order;
use crate::pipeline::ReplaySettings;

/// The assembly area is the target's footprint grown by this many studs on every side.
const AREA_MARGIN_STUDS: f64 = 4.0;
/// A brick rests on the lattice when its yaw is within this of the grid's (degrees) …
const LATTICE_YAW_DEG: f64 = 8.0;
/// … its centre within this of the snapped position (m) …
const LATTICE_XY_M: f64 = 0.004;
/// … and its lowest corner within this of its seat (m): one stud, resting on the studs.
const LATTICE_GAP_M: f64 = 0.0095;

/// A brick's class and pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Brick {
    /// Spec name (targets and truth), or `track N` for a perceived brick.
    pub name: String,
    pub color: String,
    pub brick_type: String,
    /// Body centre in the `assembly_plate` frame.
    pub pose: Isometry3<f64>,
}

/// What a brick's pose says about it, given its type's studs and height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrickGeometry {
    /// Footprint class: studs sorted long first.
    pub class: [u32; 2],
    /// Yaw (degrees) of the long side (the x axis for a square), in the plate frame.
    pub long_yaw_deg: f64,
    /// Yaw symmetry order of the footprint (2 or 4).
    pub order: u32,
    /// Angle between the brick's up axis and the plate's (degrees).
    pub tilt_deg: f64,
    /// Lowest corner of the bottom face (z, plate frame, m).
    pub lowest_m: f64,
}

impl BrickGeometry {
    pub fn of(brick: &Brick, catalog: &Catalog) -> Option<BrickGeometry> {
        let t = catalog.get(&brick.brick_type)?;
        let [nx, ny] = t.studs;
        let pitch = catalog.stud_pitch_m;
        let r = brick.pose.rotation;
        let axis = if nx >= ny { Vector3::x() } else { Vector3::y() };
        let long = r * axis;
        let up = r * Vector3::z();
        let half = [nx as f64 * pitch / 2.0, ny as f64 * pitch / 2.0];
        let lowest_m = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .map(|(sx, sy)| {
                (brick.pose * Point3::new(sx * half[0], sy * half[1], -t.height_m / 2.0)).z
            })
            .fold(f64::INFINITY, f64::min);
        Some(BrickGeometry {
            class: [nx.max(ny), nx.min(ny)],
            long_yaw_deg: long.y.atan2(long.x).to_degrees(),
            order: yaw_symmetry_order(t.studs),
            tilt_deg: up.z.clamp(-1.0, 1.0).acos().to_degrees(),
            lowest_m,
        })
    }

    /// Height of the lowest corner above the nearest layer bottom at or below it (m).
    pub fn seat_gap_m(&self, layer_height_m: f64) -> f64 {
        let layer = (self.lowest_m / layer_height_m + 0.25).floor().max(0.0);
        self.lowest_m - layer * layer_height_m
    }
}

/// The difference of two yaws modulo `360 / order` (degrees, in `[0, 180 / order]`).
pub fn yaw_difference_deg(a: f64, b: f64, order: u32) -> f64 {
    let period = 360.0 / order.max(1) as f64;
    let d = (a - b).rem_euclid(period);
    d.min(period - d)
}

/// The target bricks of `spec`: body centres in the plate frame.
pub fn targets(spec: &TargetSpec) -> Vec<Brick> {
    spec.bricks
        .iter()
        .map(|b| {
            let [x, y, z] = spec.brick_position_m(b);
            Brick {
                name: b.name.clone(),
                color: b.color.clone(),
                brick_type: b.type_name.clone(),
                pose: crate::model::pose::yaw_pose(
                    [x, y, z + b.height_m / 2.0],
                    f64::from(b.yaw_deg).to_radians(),
                ),
            }
        })
        .collect()
}

/// A realized brick against its target.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    pub xy_m: f64,
    /// Offset in the plate frame (x, y).
    pub offset_m: [f64; 2],
    pub dz_m: f64,
    pub yaw_deg: f64,
    pub tilt_deg: f64,
    pub seat_gap_m: f64,
}

/// `realized` against `target` (same footprint class), or `None` when either type is unknown.
pub fn error(realized: &Brick, target: &Brick, catalog: &Catalog) -> Option<Error> {
    let g = BrickGeometry::of(realized, catalog)?;
    let t = BrickGeometry::of(target, catalog)?;
    let d = realized.pose.translation.vector - target.pose.translation.vector;
    Some(Error {
        xy_m: d.xy().norm(),
        offset_m: [d.x, d.y],
        dz_m: d.z,
        yaw_deg: yaw_difference_deg(g.long_yaw_deg, t.long_yaw_deg, g.order),
        tilt_deg: g.tilt_deg,
        seat_gap_m: g.seat_gap_m(catalog.layer_height_m),
    })
}

fn same_group(a: &Brick, b: &Brick, catalog: &Catalog) -> bool {
    let class = |x: &Brick| BrickGeometry::of(x, catalog).map(|g| g.class);
    a.color == b.color && class(a).is_some() && class(a) == class(b)
}

/// For each target, the realized brick paired with it (index into `realized`), by the optimal
/// assignment within each (footprint class, colour) group.
pub fn match_to_targets(
    realized: &[Brick],
    targets: &[Brick],
    catalog: &Catalog,
    settings: &ReplaySettings,
) -> Vec<Option<usize>> {
    let costs: Vec<Vec<Option<f64>>> = targets
        .iter()
        .map(|t| {
            realized
                .iter()
                .map(|r| {
                    if !same_group(r, t, catalog) {
                        return None;
                    }
                    let e = error(r, t, catalog)?;
                    Some(settings.match_cost(e.xy_m, e.dz_m, e.yaw_deg))
                })
                .collect()
        })
        .collect();
    assign(&costs, realized.len())
}

/// A brick snapped to the spec's lattice.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Snapped {
    footprint: Footprint,
    layer: u32,
    on_lattice: bool,
}

fn snap(brick: &Brick, spec: &TargetSpec, catalog: &Catalog) -> Option<Snapped> {
    let t = catalog.get(&brick.brick_type)?;
    let g = BrickGeometry::of(brick, catalog)?;
    let pitch = spec.stud_pitch_m;
    let quarter = (g.long_yaw_deg / 90.0).round();
    let along_x = (quarter as i64).rem_euclid(2) == 0;
    let size = if along_x {
        [g.class[0], g.class[1]]
    } else {
        [g.class[1], g.class[0]]
    };
    let c = brick.pose.translation.vector;
    let min = [0, 1].map(|a| {
        let lo = c[a] - spec.lattice_origin_m[a] - size[a] as f64 * pitch / 2.0;
        (lo / pitch).round() as i32
    });
    let footprint = Footprint { min, size };
    let centre = spec.doubled_to_m(footprint.centre_doubled());
    let layer = ((c.z - t.height_m / 2.0) / spec.layer_height_m)
        .round()
        .max(0.0) as u32;
    let xy_off = ((c.x - centre[0]).powi(2) + (c.y - centre[1]).powi(2)).sqrt();
    let yaw_off = (g.long_yaw_deg - quarter * 90.0).abs();
    let on_lattice = yaw_off <= LATTICE_YAW_DEG
        && xy_off <= LATTICE_XY_M
        && g.seat_gap_m(spec.layer_height_m) <= LATTICE_GAP_M;
    Some(Snapped {
        footprint,
        layer,
        on_lattice,
    })
}

/// Whether the brick stands in the assembly area (the target's footprint grown by
/// [`AREA_MARGIN_STUDS`]).
pub fn in_assembly_area(brick: &Brick, spec: &TargetSpec) -> bool {
    let margin = AREA_MARGIN_STUDS * spec.stud_pitch_m;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for b in &spec.bricks {
        for a in 0..2 {
            let p = spec.lattice_origin_m[a] + b.footprint.min[a] as f64 * spec.stud_pitch_m;
            let q = p + b.footprint.size[a] as f64 * spec.stud_pitch_m;
            lo[a] = lo[a].min(p);
            hi[a] = hi[a].max(q);
        }
    }
    let c = brick.pose.translation.vector;
    (0..2).all(|a| c[a] >= lo[a] - margin && c[a] <= hi[a] + margin)
}

/// Which bricks of `bricks` are on the main structure: those resting on the lattice (yaw,
/// centre and seat within the lattice tolerances at a layer's height). A brick there sits on
/// studs, on the plate or on a brick below whether or not a view showed that brick; a brick
/// knocked off lies off the lattice.
pub fn main_structure(bricks: &[Brick], spec: &TargetSpec, catalog: &Catalog) -> Vec<bool> {
    bricks
        .iter()
        .map(|b| snap(b, spec, catalog).is_some_and(|s| s.on_lattice))
        .collect()
}

/// The target's connections: (upper, lower) spec indices, `None` for the plate.
pub fn target_connections(spec: &TargetSpec) -> Vec<(usize, Option<usize>)> {
    let mut out = Vec::new();
    for (i, b) in spec.bricks.iter().enumerate() {
        if b.layer == 0 {
            out.push((i, None));
        }
        for (j, o) in spec.bricks.iter().enumerate() {
            if o.layer + 1 == b.layer && o.footprint.overlaps(&b.footprint) {
                out.push((i, Some(j)));
            }
        }
    }
    out
}

/// `realized`'s pose expressed like `target`'s body frame: turned a quarter about its own z
/// where the two name one footprint with swapped axes (`brick_4x2` for a `brick_2x4`), then
/// to the symmetric twin nearest the target's orientation.
pub fn aligned_pose(realized: &Brick, target: &Brick, catalog: &Catalog) -> Isometry3<f64> {
    let (Some(r), Some(t)) = (
        catalog.get(&realized.brick_type),
        catalog.get(&target.brick_type),
    ) else {
        return realized.pose;
    };
    let mut rotation = realized.pose.rotation;
    if (r.studs[0] >= r.studs[1]) != (t.studs[0] >= t.studs[1]) {
        rotation *= crate::model::pose::rot_z(std::f64::consts::FRAC_PI_2);
    }
    let rotation = crate::perception::detection::closest_symmetric(
        &rotation,
        &target.pose.rotation,
        yaw_symmetry_order(t.studs),
    );
    Isometry3::from_parts(realized.pose.translation, rotation)
}

/// Whether a target connection is realized accurately: both bricks realized and the upper's
/// pose relative to the lower (the plate: the plate frame) within the `connection_*` tolerances
/// of the target's.
pub fn connection_accurate(
    connection: (usize, Option<usize>),
    realized: &[Option<&Brick>],
    targets: &[Brick],
    catalog: &Catalog,
    settings: &ReplaySettings,
) -> bool {
    let (upper, lower) = connection;
    let Some(u) = realized[upper] else {
        return false;
    };
    let u_pose = aligned_pose(u, &targets[upper], catalog);
    let (real_rel, target_rel) = match lower {
        None => (u_pose, targets[upper].pose),
        Some(l) => {
            let Some(lr) = realized[l] else {
                return false;
            };
            (
                aligned_pose(lr, &targets[l], catalog).inverse() * u_pose,
                targets[l].pose.inverse() * targets[upper].pose,
            )
        }
    };
    let d = real_rel.translation.vector - target_rel.translation.vector;
    let turned = real_rel
        .rotation
        .angle_to(&target_rel.rotation)
        .to_degrees();
    d.xy().norm() <= settings.connection_xy_m
        && d.z.abs() <= settings.connection_dz_m
        && turned <= settings.connection_deg
}

/// Distance (m) from a point (plate or base frame, z ignored) to a brick's footprint outline in
/// the same frame; 0 inside.
pub fn distance_to_footprint(
    point: &Vector3<f64>,
    pose: &Isometry3<f64>,
    studs: [u32; 2],
    pitch: f64,
) -> f64 {
    let local = pose.inverse() * Point3::from(*point);
    let half = [studs[0] as f64 * pitch / 2.0, studs[1] as f64 * pitch / 2.0];
    let dx = (local.x.abs() - half[0]).max(0.0);
    let dy = (local.y.abs() - half[1]).max(0.0);
    (dx * dx + dy * dy).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::pose::yaw_pose;

    fn brick(t: &str, pose: Isometry3<f64>) -> Brick {
        Brick {
            name: "b".into(),
            color: "red".into(),
            brick_type: t.into(),
            pose,
        }
    }

    #[test]
    fn a_2x4_and_a_4x2_turned_a_quarter_are_the_same_yaw() {
        let c = Catalog::embedded();
        let a = BrickGeometry::of(&brick("brick_2x4", yaw_pose([0.0; 3], 0.0)), c).unwrap();
        let b = BrickGeometry::of(
            &brick("brick_4x2", yaw_pose([0.0; 3], 90f64.to_radians())),
            c,
        )
        .unwrap();
        assert_eq!(a.class, b.class);
        assert!(yaw_difference_deg(a.long_yaw_deg, b.long_yaw_deg, a.order) < 1e-9);
        assert!((yaw_difference_deg(10.0, 185.0, 2) - 5.0).abs() < 1e-9);
        assert!((yaw_difference_deg(0.0, 89.0, 4) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_tilted_brick_rests_on_an_edge_and_a_raised_one_has_a_gap() {
        let c = Catalog::embedded();
        let h = c.layer_height_m;
        let flat =
            BrickGeometry::of(&brick("brick_2x2", yaw_pose([0.0, 0.0, h / 2.0], 0.0)), c).unwrap();
        assert!(flat.seat_gap_m(h).abs() < 1e-9 && flat.tilt_deg < 1e-9);
        let raised = BrickGeometry::of(
            &brick("brick_2x2", yaw_pose([0.0, 0.0, h / 2.0 + 0.004], 0.0)),
            c,
        )
        .unwrap();
        assert!((raised.seat_gap_m(h) - 0.004).abs() < 1e-9);
        let on_layer_1 = BrickGeometry::of(
            &brick("brick_2x2", yaw_pose([0.0, 0.0, 1.5 * h + 0.002], 0.0)),
            c,
        )
        .unwrap();
        assert!((on_layer_1.seat_gap_m(h) - 0.002).abs() < 1e-9);
    }

    #[test]
    fn the_footprint_distance_is_zero_inside_and_euclidean_outside() {
        let pose = yaw_pose([0.0; 3], 0.0);
        let d = |x, y| distance_to_footprint(&Vector3::new(x, y, 0.0), &pose, [2, 4], 0.016);
        assert_eq!(d(0.0, 0.0), 0.0);
        assert!((d(0.036, 0.0) - 0.02).abs() < 1e-12);
        assert!((d(0.019, 0.035) - 0.003f64.hypot(0.003)).abs() < 1e-12);
    }
}
