//! The oriented box of a region's footprint and its fit to the catalog's types.
//!
//! A region's points (its top face and the sides below it) are projected along the top face's
//! normal onto the top plane: the sides of a box fall onto its footprint's edges, so the
//! projection is the footprint even where another brick covers part of the top. The footprint's
//! oriented box is the minimum-area rectangle of the projection's convex hull (the rectangle
//! has a side on a hull edge: Freeman and Shapira, 1975), with Andrew's monotone chain for the
//! hull. Hand-written (about 60 lines): `parry` and `geo` would bring much more than these two
//! algorithms (see DEPENDENCIES.md).

use crate::model::catalog::{BrickType, Catalog};

/// A rectangle in a plane: centre, unit direction of its longer side, side lengths (longer
/// first).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientedBox {
    pub centre: [f64; 2],
    pub axis: [f64; 2],
    pub size: [f64; 2],
}

/// The convex hull of `points`, counter-clockwise, without collinear points.
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|q| q[0].is_finite() && q[1].is_finite())
        .collect();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in ordered {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// The minimum-area rectangle around `points`, or `None` for fewer than three points not on
/// one line.
pub fn min_area_rect(points: &[[f64; 2]]) -> Option<OrientedBox> {
    let hull = convex_hull(points);
    if hull.len() < 3 {
        return None;
    }
    let mut best: Option<(f64, OrientedBox)> = None;
    for i in 0..hull.len() {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy);
        if len <= 0.0 {
            continue;
        }
        let e = [dx / len, dy / len];
        let n = [-e[1], e[0]];
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for q in &hull {
            let s = [q[0] * e[0] + q[1] * e[1], q[0] * n[0] + q[1] * n[1]];
            for k in 0..2 {
                lo[k] = lo[k].min(s[k]);
                hi[k] = hi[k].max(s[k]);
            }
        }
        let size = [hi[0] - lo[0], hi[1] - lo[1]];
        let area = size[0] * size[1];
        if best.as_ref().is_some_and(|(a, _)| *a <= area) {
            continue;
        }
        let mid = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
        let centre = [mid[0] * e[0] + mid[1] * n[0], mid[0] * e[1] + mid[1] * n[1]];
        let (axis, size) = if size[0] >= size[1] {
            (e, size)
        } else {
            (n, [size[1], size[0]])
        };
        best = Some((area, OrientedBox { centre, axis, size }));
    }
    best.map(|(_, b)| b)
}

/// A catalog type whose footprint fits a measured box.
#[derive(Debug, Clone, PartialEq)]
pub struct TypeFit<'a> {
    pub brick_type: &'a BrickType,
    /// Largest difference (m) between a measured side and the type's.
    pub error_m: f64,
}

/// The footprint (long, short) of a type, m.
pub fn footprint_m(t: &BrickType, pitch_m: f64) -> [f64; 2] {
    let a = f64::from(t.studs[0]) * pitch_m;
    let b = f64::from(t.studs[1]) * pitch_m;
    if a >= b { [a, b] } else { [b, a] }
}

/// Types that are one shape to a camera (the same footprint, turned a quarter) are one class;
/// its name is the type whose first stud count is the larger (x along the longer side), the
/// first such in name order.
pub fn canonical_types(catalog: &Catalog) -> Vec<&BrickType> {
    let mut out: Vec<&BrickType> = Vec::new();
    let mut types: Vec<&BrickType> = catalog.types().collect();
    types.sort_by_key(|t| (t.studs[0] < t.studs[1], t.name.clone()));
    for t in types {
        let shape = footprint_m(t, catalog.stud_pitch_m);
        if !out
            .iter()
            .any(|o| footprint_m(o, catalog.stud_pitch_m) == shape)
        {
            out.push(t);
        }
    }
    out
}

/// The canonical type of `type_name` (itself, or the same footprint turned a quarter), and
/// whether it is turned.
pub fn canonical_of<'a>(catalog: &'a Catalog, type_name: &str) -> Option<(&'a BrickType, bool)> {
    let t = catalog.get(type_name)?;
    let shape = footprint_m(t, catalog.stud_pitch_m);
    let canonical = canonical_types(catalog)
        .into_iter()
        .find(|c| footprint_m(c, catalog.stud_pitch_m) == shape)?;
    Some((canonical, canonical.studs != t.studs))
}

/// The best-fitting of `types` for a measured box within `tolerance_m` on both sides.
pub fn fit_type<'a>(
    measured: [f64; 2],
    types: &[&'a BrickType],
    pitch_m: f64,
    tolerance_m: f64,
) -> Option<TypeFit<'a>> {
    types
        .iter()
        .map(|t| {
            let f = footprint_m(t, pitch_m);
            let error_m = (measured[0] - f[0]).abs().max((measured[1] - f[1]).abs());
            TypeFit {
                brick_type: t,
                error_m,
            }
        })
        .filter(|fit| fit.error_m <= tolerance_m)
        .min_by(|a, b| a.error_m.total_cmp(&b.error_m))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rectangle_of_a_turned_grid_of_points_is_its_own_size_and_direction() {
        let angle: f64 = 0.4;
        let (c, s) = (angle.cos(), angle.sin());
        let mut pts = Vec::new();
        for i in 0..=64 {
            for j in 0..=32 {
                let (x, y) = (f64::from(i) * 0.001 - 0.032, f64::from(j) * 0.001 - 0.016);
                pts.push([0.1 + c * x - s * y, -0.2 + s * x + c * y]);
            }
        }
        let b = min_area_rect(&pts).unwrap();
        assert!(
            (b.size[0] - 0.064).abs() < 1e-9 && (b.size[1] - 0.032).abs() < 1e-9,
            "{b:?}"
        );
        assert!((b.centre[0] - 0.1).abs() < 1e-9 && (b.centre[1] + 0.2).abs() < 1e-9);
        let dir = b.axis[1].atan2(b.axis[0]).rem_euclid(std::f64::consts::PI);
        assert!((dir - angle).abs() < 1e-9, "{dir}");
    }

    #[test]
    fn a_line_or_two_points_have_no_rectangle() {
        assert!(min_area_rect(&[[0.0, 0.0], [1.0, 1.0]]).is_none());
        assert!(min_area_rect(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).is_none());
    }

    #[test]
    fn boxes_fit_the_catalog_type_of_their_size_and_no_other() {
        let cat = Catalog::embedded();
        let types = canonical_types(cat);
        let names: Vec<&str> = types.iter().map(|t| t.name.as_str()).collect();
        assert!(
            names.contains(&"brick_4x2") && !names.contains(&"brick_2x4"),
            "{names:?}"
        );
        let fit = |m| fit_type(m, &types, 0.016, 0.006).map(|f| f.brick_type.name.clone());
        assert_eq!(fit([0.061, 0.030]).as_deref(), Some("brick_4x2"));
        assert_eq!(fit([0.033, 0.031]).as_deref(), Some("brick_2x2"));
        assert_eq!(fit([0.047, 0.031]).as_deref(), Some("brick_2x3"));
        assert_eq!(fit([0.100, 0.090]), None);
        assert_eq!(
            canonical_of(cat, "brick_2x4").map(|(t, turned)| (t.name.as_str(), turned)),
            Some(("brick_4x2", true))
        );
    }
}
