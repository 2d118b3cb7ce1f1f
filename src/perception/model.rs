//! Brick models for registration: points sampled on a catalog type's visible surface (its box
//! without the bottom, and its studs) with their outward normals, and a closest-point table
//! that answers ICP's nearest-model-point query in constant time.
//!
//! The model frame is the brick's body-centre frame (DESIGN.md): origin at the centre of the box
//! without studs, z up through the studs, x along the first stud count. Studs are the Duplo
//! part's ([`STUD_RADIUS_M`], [`STUD_HEIGHT_M`], the same dimensions synth renders), one per
//! stud cell. The closest-point table is a 1 mm grid over the model's bounds plus
//! [`TABLE_MARGIN_M`]; each cell holds the index of the model point nearest its centre, found
//! once per type with a `kiddo` k-d tree. A query outside the grid has no model point within the
//! margin, which is farther than any ICP inlier distance.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::Vector3;
use rayon::prelude::*;

use crate::model::catalog::BrickType;
use crate::synth::scene::{STUD_HEIGHT_M, STUD_RADIUS_M};

/// Spacing (m) of the model's sample points.
pub const SAMPLE_SPACING_M: f64 = 0.0015;
/// How far (m) around the model the closest-point table reaches.
pub const TABLE_MARGIN_M: f64 = 0.008;
/// Cell size (m) of the closest-point table.
const CELL_M: f64 = 0.001;

/// One catalog type's model points, normals and closest-point table.
#[derive(Debug, Clone)]
pub struct BrickModel {
    pub type_name: String,
    pub studs: [u32; 2],
    /// Body size without studs (m): x, y, z.
    pub size_m: [f64; 3],
    pub points: Vec<Vector3<f64>>,
    pub normals: Vec<Vector3<f64>>,
    lo: Vector3<f64>,
    dims: [usize; 3],
    nearest: Vec<u32>,
}

impl BrickModel {
    /// The model of `t` with studs at `pitch_m`.
    pub fn new(t: &BrickType, pitch_m: f64) -> BrickModel {
        let size_m = [
            f64::from(t.studs[0]) * pitch_m,
            f64::from(t.studs[1]) * pitch_m,
            t.height_m,
        ];
        let (points, normals) = surface_samples(t.studs, pitch_m, size_m);
        let half = Vector3::new(
            size_m[0] / 2.0,
            size_m[1] / 2.0,
            size_m[2] / 2.0 + STUD_HEIGHT_M,
        );
        let margin = Vector3::repeat(TABLE_MARGIN_M);
        let lo = -half - margin;
        let span = 2.0 * (half + margin);
        let dims = [0, 1, 2].map(|k| (span[k] / CELL_M).ceil() as usize + 1);
        let nearest = closest_point_table(&points, lo, dims);
        BrickModel {
            type_name: t.name.clone(),
            studs: t.studs,
            size_m,
            points,
            normals,
            lo,
            dims,
            nearest,
        }
    }

    /// The index of the model point nearest `p` (model frame), from the table (within half a
    /// cell diagonal of exact); `None` outside the table.
    #[inline]
    pub fn nearest(&self, p: &Vector3<f64>) -> Option<usize> {
        // The nearest cell centre: `q + 0.5` truncated (a plain conversion, where `round` is a
        // library call on baseline x86-64), for `q + 0.5` in [0, dims).
        let q = (p - self.lo) * (1.0 / CELL_M) + Vector3::repeat(0.5);
        let idx = [q.x, q.y, q.z];
        let mut cell = [0usize; 3];
        for k in 0..3 {
            if !(idx[k] >= 0.0 && idx[k] < self.dims[k] as f64) {
                return None;
            }
            cell[k] = idx[k] as usize;
        }
        let i = (cell[0] * self.dims[1] + cell[1]) * self.dims[2] + cell[2];
        Some(self.nearest[i] as usize)
    }
}

/// Points on the top, the four sides and the studs, with outward normals.
fn surface_samples(
    studs: [u32; 2],
    pitch_m: f64,
    size_m: [f64; 3],
) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
    let (hx, hy, hz) = (size_m[0] / 2.0, size_m[1] / 2.0, size_m[2] / 2.0);
    let steps = |len: f64| ((len / SAMPLE_SPACING_M).round() as usize).max(1);
    let mut pts = Vec::new();
    let mut nrm = Vec::new();
    let mut face = |origin: Vector3<f64>, a: Vector3<f64>, b: Vector3<f64>, n: Vector3<f64>| {
        let (na, nb) = (steps(a.norm()), steps(b.norm()));
        for i in 0..=na {
            for j in 0..=nb {
                let p = origin + a * (i as f64 / na as f64) + b * (j as f64 / nb as f64);
                pts.push(p);
                nrm.push(n);
            }
        }
    };
    let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
    face(Vector3::new(-hx, -hy, hz), x * 2.0 * hx, y * 2.0 * hy, z);
    face(Vector3::new(-hx, -hy, -hz), x * 2.0 * hx, z * 2.0 * hz, -y);
    face(Vector3::new(-hx, hy, -hz), x * 2.0 * hx, z * 2.0 * hz, y);
    face(Vector3::new(-hx, -hy, -hz), y * 2.0 * hy, z * 2.0 * hz, -x);
    face(Vector3::new(hx, -hy, -hz), y * 2.0 * hy, z * 2.0 * hz, x);
    let around =
        ((std::f64::consts::TAU * STUD_RADIUS_M / SAMPLE_SPACING_M).ceil() as usize).max(8);
    let up = steps(STUD_HEIGHT_M);
    for i in 0..studs[0] {
        for j in 0..studs[1] {
            let cx = -hx + (f64::from(i) + 0.5) * pitch_m;
            let cy = -hy + (f64::from(j) + 0.5) * pitch_m;
            for a in 0..around {
                let t = std::f64::consts::TAU * a as f64 / around as f64;
                let n = Vector3::new(t.cos(), t.sin(), 0.0);
                for k in 1..=up {
                    let h = STUD_HEIGHT_M * k as f64 / up as f64;
                    pts.push(Vector3::new(cx, cy, hz + h) + n * STUD_RADIUS_M);
                    nrm.push(n);
                }
            }
            let rings = steps(STUD_RADIUS_M);
            for r in 0..rings {
                let rad = STUD_RADIUS_M * r as f64 / rings as f64;
                let count =
                    ((std::f64::consts::TAU * rad / SAMPLE_SPACING_M).ceil() as usize).max(1);
                for a in 0..count {
                    let t = std::f64::consts::TAU * a as f64 / count as f64;
                    pts.push(Vector3::new(
                        cx + rad * t.cos(),
                        cy + rad * t.sin(),
                        hz + STUD_HEIGHT_M,
                    ));
                    nrm.push(z);
                }
            }
        }
    }
    (pts, nrm)
}

/// For each cell of the grid at `lo` with `dims` cells, the nearest of `points` to its centre.
fn closest_point_table(points: &[Vector3<f64>], lo: Vector3<f64>, dims: [usize; 3]) -> Vec<u32> {
    let entries: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&entries)
        .expect("a brick model has points (at least its top face)");
    // A slab of cells per x index, on the rayon pool: a 4x2's table is 147 000 queries, which
    // every run that perceives (replay, perceive, dataset) pays before its first frame.
    let slabs: Vec<Vec<u32>> = (0..dims[0])
        .into_par_iter()
        .map(|i| {
            let mut slab = Vec::with_capacity(dims[1] * dims[2]);
            for j in 0..dims[1] {
                for k in 0..dims[2] {
                    let c = lo + Vector3::new(i as f64, j as f64, k as f64) * CELL_M;
                    let nearest = tree
                        .query(&[c.x, c.y, c.z])
                        .nearest_one::<SquaredEuclidean<f64>>()
                        .execute();
                    slab.push(nearest.item);
                }
            }
            slab
        })
        .collect();
    slabs.concat()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::catalog::Catalog;

    #[test]
    fn the_table_gives_a_model_point_within_a_cell_of_the_true_nearest() {
        let t = Catalog::embedded().get("brick_4x2").unwrap();
        let m = BrickModel::new(t, 0.016);
        assert!(m.points.len() > 1000, "{}", m.points.len());
        for q in [
            Vector3::new(0.01, 0.003, 0.0096 + 0.001),
            Vector3::new(0.033, 0.0, 0.0),
            Vector3::new(-0.024, -0.008, 0.0096 + 0.004),
        ] {
            let i = m.nearest(&q).unwrap();
            let got = (m.points[i] - q).norm();
            let best = m
                .points
                .iter()
                .map(|p| (p - q).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(got - best < 0.0009, "{q:?}: {got} vs {best}");
        }
        assert!(m.nearest(&Vector3::new(0.2, 0.0, 0.0)).is_none());
    }
}
