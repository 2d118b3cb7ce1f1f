//! Plane geometry for press stability: the convex hull of footprint corners and an
//! inside-or-on test, in exact integer arithmetic on half-cell coordinates. Hand-written
//! (about 40 lines): `parry` and `geo` bring far more than these two functions
//! (see `../shared/DEPENDENCIES.md`).

/// A point in half-cell units.
pub type Point = [i64; 2];

fn cross(o: Point, a: Point, b: Point) -> i64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// The convex hull's vertices, counter-clockwise, without collinear points (Andrew's monotone
/// chain). `points` is sorted and deduplicated in place.
pub fn convex_hull(points: &mut Vec<Point>) -> Vec<Point> {
    points.sort_unstable();
    points.dedup();
    if points.len() < 3 {
        return points.clone();
    }
    let mut hull: Vec<Point> = Vec::with_capacity(points.len() + 1);
    for &p in points.iter() {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0 {
            hull.pop();
        }
        hull.push(p);
    }
    let lower_len = hull.len() + 1;
    for &p in points.iter().rev().skip(1) {
        while hull.len() >= lower_len && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0 {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop();
    hull
}

/// Whether `p` lies inside or on the boundary of the counter-clockwise convex polygon `hull`.
/// An empty hull contains nothing; a hull of one or two points contains the points (or the
/// segment) itself.
pub fn contains(hull: &[Point], p: Point) -> bool {
    match hull.len() {
        0 => false,
        1 => hull[0] == p,
        2 => on_segment(hull[0], hull[1], p),
        n => (0..n).all(|i| cross(hull[i], hull[(i + 1) % n], p) >= 0),
    }
}

fn on_segment(a: Point, b: Point, p: Point) -> bool {
    cross(a, b, p) == 0
        && p[0] >= a[0].min(b[0])
        && p[0] <= a[0].max(b[0])
        && p[1] >= a[1].min(b[1])
        && p[1] <= a[1].max(b[1])
}

/// Whether `p` is one of the hull's vertices (removing a point that is not leaves the hull as
/// it is).
pub fn is_vertex(hull: &[Point], p: Point) -> bool {
    hull.contains(&p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_an_l_drops_the_inner_corner() {
        let mut pts = vec![[0, 0], [4, 0], [4, 2], [2, 2], [2, 4], [0, 4], [1, 1]];
        let hull = convex_hull(&mut pts);
        assert_eq!(hull, vec![[0, 0], [4, 0], [4, 2], [2, 4], [0, 4]]);
        assert!(contains(&hull, [3, 3])); // on the diagonal edge
        assert!(contains(&hull, [1, 1]));
        assert!(!contains(&hull, [4, 3]));
    }

    #[test]
    fn collinear_points_are_not_vertices() {
        let mut pts = vec![[0, 0], [2, 0], [4, 0], [4, 4], [0, 4]];
        let hull = convex_hull(&mut pts);
        assert_eq!(hull.len(), 4);
        assert!(!is_vertex(&hull, [2, 0]));
        assert!(contains(&hull, [2, 0]));
    }

    #[test]
    fn degenerate_hulls() {
        assert!(!contains(&[], [0, 0]));
        assert!(contains(&[[1, 1]], [1, 1]));
        assert!(contains(&[[0, 0], [4, 0]], [2, 0]));
        assert!(!contains(&[[0, 0], [4, 0]], [5, 0]));
    }
}
