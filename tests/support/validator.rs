//! An independent plan validator, written from the contract text of issue 2 alone (rules 1–5)
//! on a naive dense voxel grid. It shares nothing with `src/plan/` but the public types: the
//! grasp geometry, the convex hull and the replay are its own.
//!
//! Given a structure, the planner options and a returned [`Outcome`], [`validate`] replays the
//! steps in assembly order and checks at each one, against what is already built:
//! every brick placed exactly once; rule 1 (nothing built over the footprint at a higher layer,
//! for a unit over any unit brick); rule 2 (the step's grasp is a legal candidate for the
//! brick and its finger cells, in the brick's layer and every layer above, are free); rule 3
//! (support); rule 4 (press point in the hull); for units, rule 5 (connected, at most
//! `max_unit` bricks, nothing of U above the grasped brick, a valid build order of its own).

#![allow(dead_code)]

use duplo_batch::model::{Footprint, Placement, Structure};
use duplo_batch::plan::{Axis, Grasp, GraspMode, Outcome, PlanConfig, Side, Stability, Status};

/// A dense voxel grid over the structure's bounding box (plus a margin), each cell holding the
/// brick built there. Cells outside the box are empty.
pub struct Grid {
    origin: [i32; 2],
    dims: [usize; 3],
    cells: Vec<Option<usize>>,
}

impl Grid {
    pub fn new(bricks: &[Placement], margin: i32) -> Grid {
        let mut lo = [0i32, 0];
        let mut hi = [1i32, 1];
        let mut top = 0u32;
        if let Some(first) = bricks.first() {
            lo = first.footprint.min;
            hi = end(&first.footprint);
        }
        for b in bricks {
            let e = end(&b.footprint);
            for a in 0..2 {
                lo[a] = lo[a].min(b.footprint.min[a]);
                hi[a] = hi[a].max(e[a]);
            }
            top = top.max(b.layer);
        }
        let origin = [lo[0] - margin, lo[1] - margin];
        let dims = [
            (hi[0] - lo[0] + 2 * margin) as usize,
            (hi[1] - lo[1] + 2 * margin) as usize,
            top as usize + 2,
        ];
        Grid {
            origin,
            dims,
            cells: vec![None; dims[0] * dims[1] * dims[2]],
        }
    }

    /// An empty grid over cells `lo..hi` and layers `0..layers`.
    pub fn with_bounds(lo: [i32; 2], hi: [i32; 2], layers: u32) -> Grid {
        let dims = [
            (hi[0] - lo[0]) as usize,
            (hi[1] - lo[1]) as usize,
            layers as usize,
        ];
        Grid {
            origin: lo,
            dims,
            cells: vec![None; dims[0] * dims[1] * dims[2]],
        }
    }

    fn index(&self, x: i32, y: i32, z: u32) -> Option<usize> {
        let i = x - self.origin[0];
        let j = y - self.origin[1];
        if i < 0 || j < 0 || i as usize >= self.dims[0] || j as usize >= self.dims[1] {
            return None;
        }
        let k = z as usize;
        if k >= self.dims[2] {
            return None;
        }
        Some((k * self.dims[1] + j as usize) * self.dims[0] + i as usize)
    }

    pub fn get(&self, x: i32, y: i32, z: u32) -> Option<usize> {
        self.index(x, y, z).and_then(|i| self.cells[i])
    }

    pub fn top(&self) -> u32 {
        self.dims[2] as u32 - 1
    }

    /// Put brick `id` at `p`; fails if a cell is taken or outside the grid.
    pub fn put(&mut self, id: usize, p: &Placement) -> Result<(), String> {
        for (x, y) in cells(&p.footprint) {
            let i = self
                .index(x, y, p.layer)
                .ok_or_else(|| format!("brick {id} lies outside the grid"))?;
            if let Some(other) = self.cells[i] {
                return Err(format!(
                    "brick {id} overlaps brick {other} at ({x}, {y}, {})",
                    p.layer
                ));
            }
            self.cells[i] = Some(id);
        }
        Ok(())
    }

    pub fn remove(&mut self, id: usize, p: &Placement) {
        for (x, y) in cells(&p.footprint) {
            if let Some(i) = self.index(x, y, p.layer)
                && self.cells[i] == Some(id)
            {
                self.cells[i] = None;
            }
        }
    }

    /// Bricks (sorted, deduplicated) in the columns of `cells` at layers `from..=top`, except
    /// those `ignore` says to skip.
    pub fn bricks_in(
        &self,
        cells: impl IntoIterator<Item = (i32, i32)>,
        from: u32,
        ignore: &dyn Fn(usize) -> bool,
    ) -> Vec<usize> {
        let mut found = Vec::new();
        for (x, y) in cells {
            for z in from..=self.top() {
                if let Some(b) = self.get(x, y, z)
                    && !ignore(b)
                    && !found.contains(&b)
                {
                    found.push(b);
                }
            }
        }
        found.sort_unstable();
        found
    }
}

pub fn end(f: &Footprint) -> [i32; 2] {
    [f.min[0] + f.size[0] as i32, f.min[1] + f.size[1] as i32]
}

pub fn cells(f: &Footprint) -> Vec<(i32, i32)> {
    let e = end(f);
    let mut out = Vec::new();
    for x in f.min[0]..e[0] {
        for y in f.min[1]..e[1] {
            out.push((x, y));
        }
    }
    out
}

pub fn overlap(a: &Footprint, b: &Footprint) -> bool {
    let (ea, eb) = (end(a), end(b));
    a.min[0] < eb[0] && b.min[0] < ea[0] && a.min[1] < eb[1] && b.min[1] < ea[1]
}

/// Footprint centre in half-cell units.
pub fn centre2(f: &Footprint) -> [i64; 2] {
    [
        2 * f.min[0] as i64 + f.size[0] as i64,
        2 * f.min[1] as i64 + f.size[1] as i64,
    ]
}

// ---------------------------------------------------------------------------------------------
// Rule 2: grasp candidates, from the contract.

/// A grasp candidate as the contract describes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Candidate {
    pub closing_axis: Axis,
    pub side: Side,
    pub offset: i32,
    /// The two fingers (lower side first) in the brick's layer.
    pub fingers: [Footprint; 2],
    pub point2: [i64; 2],
    pub opening: u32,
}

fn axis_index(a: Axis) -> usize {
    match a {
        Axis::X => 0,
        Axis::Y => 1,
    }
}

/// Every grasp candidate of a brick with footprint `f` under `config`.
///
/// Fingers close along `closing`; they sit on the two sides parallel to the other axis, each
/// `finger_width` cells along the side and `finger_depth` cells outward. The offset runs along
/// the side from the footprint's minimum corner, keeping the finger on the side; where the
/// finger is wider than the side it must cover the whole side.
pub fn candidates(f: &Footprint, config: &PlanConfig, pitch_m: f64) -> Vec<Candidate> {
    let (sx, sy) = (f.size[0], f.size[1]);
    let mut out = Vec::new();
    // (closing axis, side)
    let mut pairs: Vec<(Axis, Side)> = Vec::new();
    if sx == sy {
        pairs.push((Axis::Y, Side::Long));
        pairs.push((Axis::X, Side::Long));
    } else {
        // Long sides are parallel to the longer axis; the fingers close across it.
        let long_along_x = sx > sy;
        let long_close = if long_along_x { Axis::Y } else { Axis::X };
        let short_close = if long_along_x { Axis::X } else { Axis::Y };
        pairs.push((long_close, Side::Long));
        let long_len = sx.max(sy);
        if config.grasps == GraspMode::All
            && long_len as f64 * pitch_m <= config.max_opening_m + 1e-12
        {
            pairs.push((short_close, Side::Short));
        }
    }
    let fw = config.finger_width as i32;
    let fd = config.finger_depth as i32;
    for (closing, side) in pairs {
        let c = axis_index(closing);
        let along = 1 - c;
        let side_len = f.size[along] as i32;
        let offsets: Vec<i32> = if fw <= side_len {
            (0..=side_len - fw).collect()
        } else {
            (side_len - fw..=0).collect()
        };
        for off in offsets {
            let mut lo_min = [0i32; 2];
            let mut hi_min = [0i32; 2];
            let mut size = [0u32; 2];
            lo_min[along] = f.min[along] + off;
            hi_min[along] = f.min[along] + off;
            size[along] = fw as u32;
            lo_min[c] = f.min[c] - fd;
            hi_min[c] = f.min[c] + f.size[c] as i32;
            size[c] = fd as u32;
            let mut point2 = [0i64; 2];
            point2[along] = 2 * (f.min[along] + off) as i64 + fw as i64;
            point2[c] = 2 * f.min[c] as i64 + f.size[c] as i64;
            out.push(Candidate {
                closing_axis: closing,
                side,
                offset: off,
                fingers: [
                    Footprint { min: lo_min, size },
                    Footprint { min: hi_min, size },
                ],
                point2,
                opening: f.size[c],
            });
        }
    }
    out
}

/// The candidate that the planner's grasp names, if it is one.
pub fn matching_candidate(
    g: &Grasp,
    f: &Footprint,
    config: &PlanConfig,
    pitch_m: f64,
) -> Result<Candidate, String> {
    let all = candidates(f, config, pitch_m);
    let found = all.iter().find(|c| {
        c.closing_axis == g.closing_axis
            && c.side == g.side
            && c.offset == g.offset
            && ((c.fingers[0] == g.fingers[0] && c.fingers[1] == g.fingers[1])
                || (c.fingers[0] == g.fingers[1] && c.fingers[1] == g.fingers[0]))
    });
    match found {
        Some(c) => {
            if c.point2 != g.point_doubled {
                return Err(format!(
                    "grasp point {:?} is not between the fingers (expected {:?})",
                    g.point_doubled, c.point2
                ));
            }
            if c.opening != g.opening_cells {
                return Err(format!(
                    "opening {} cells, expected {}",
                    g.opening_cells, c.opening
                ));
            }
            Ok(*c)
        }
        None => Err(format!(
            "grasp {g:?} is not a legal candidate for footprint {f:?} (legal: {all:?})"
        )),
    }
}

/// The bricks that occupy the fingers of `c` (in the brick's layer and every layer above).
pub fn finger_blockers(
    grid: &Grid,
    c: &Candidate,
    layer: u32,
    ignore: &dyn Fn(usize) -> bool,
) -> Vec<usize> {
    let mut cs = cells(&c.fingers[0]);
    cs.extend(cells(&c.fingers[1]));
    grid.bricks_in(cs, layer, ignore)
}

// ---------------------------------------------------------------------------------------------
// Rule 4: a convex hull of my own, in half-cell integer coordinates.

fn cross(o: [i64; 2], a: [i64; 2], b: [i64; 2]) -> i128 {
    (a[0] - o[0]) as i128 * (b[1] - o[1]) as i128 - (a[1] - o[1]) as i128 * (b[0] - o[0]) as i128
}

/// Convex hull (counter-clockwise, no collinear points) by the monotone chain.
pub fn hull(mut pts: Vec<[i64; 2]>) -> Vec<[i64; 2]> {
    pts.sort_unstable();
    pts.dedup();
    if pts.len() <= 2 {
        return pts;
    }
    let mut lower: Vec<[i64; 2]> = Vec::new();
    for &p in &pts {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<[i64; 2]> = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// Whether `p` lies inside or on the hull of the corners of `footprints`.
pub fn in_hull(footprints: &[Footprint], p: [i64; 2]) -> bool {
    let mut pts = Vec::new();
    for f in footprints {
        let e = end(f);
        for x in [f.min[0], e[0]] {
            for y in [f.min[1], e[1]] {
                pts.push([2 * x as i64, 2 * y as i64]);
            }
        }
    }
    let h = hull(pts);
    match h.len() {
        0 => false,
        1 => h[0] == p,
        2 => {
            cross(h[0], h[1], p) == 0
                && p[0] >= h[0][0].min(h[1][0])
                && p[0] <= h[0][0].max(h[1][0])
                && p[1] >= h[0][1].min(h[1][1])
                && p[1] <= h[0][1].max(h[1][1])
        }
        n => (0..n).all(|i| cross(h[i], h[(i + 1) % n], p) >= 0),
    }
}

// ---------------------------------------------------------------------------------------------
// The replay.

/// Whether the bricks `unit` are joined by stud connections among themselves.
pub fn stud_connected(bricks: &[Placement], unit: &[usize]) -> bool {
    if unit.is_empty() {
        return false;
    }
    let mut reached = vec![false; unit.len()];
    reached[0] = true;
    let mut stack = vec![0usize];
    while let Some(i) = stack.pop() {
        let a = bricks[unit[i]];
        for j in 0..unit.len() {
            let b = bricks[unit[j]];
            if !reached[j]
                && (a.layer + 1 == b.layer || b.layer + 1 == a.layer)
                && overlap(&a.footprint, &b.footprint)
            {
                reached[j] = true;
                stack.push(j);
            }
        }
    }
    reached.iter().all(|&r| r)
}

/// Whether some grasp candidate of brick `p` has its fingers free of everything in `grid`
/// (but the bricks `ignore` names). Returns the blockers of every candidate otherwise.
pub fn reachable(
    grid: &Grid,
    p: &Placement,
    config: &PlanConfig,
    pitch_m: f64,
    ignore: &dyn Fn(usize) -> bool,
) -> Result<(), Vec<usize>> {
    let mut all = Vec::new();
    for c in candidates(&p.footprint, config, pitch_m) {
        let b = finger_blockers(grid, &c, p.layer, ignore);
        if b.is_empty() {
            return Ok(());
        }
        all.extend(b);
    }
    all.sort_unstable();
    all.dedup();
    Err(all)
}

/// The hull footprints that carry a press onto `built` (plus `extra_ground`, footprints that
/// join the hull as plate-layer bricks), under `stability`.
fn hull_footprints(
    bricks: &[Placement],
    built: &[usize],
    base_layer: u32,
    stability: Stability,
    extra: &[usize],
) -> Vec<Footprint> {
    built
        .iter()
        .chain(extra.iter())
        .filter(|&&b| match stability {
            Stability::GroundHull => bricks[b].layer == base_layer,
            _ => true,
        })
        .map(|&b| bricks[b].footprint)
        .collect()
}

/// Validate a single-brick build order of the bricks `order` on a plate at `base_layer`, with
/// nothing else present (a unit's own plan). Any candidate grasp may be used.
pub fn validate_order(
    bricks: &[Placement],
    order: &[usize],
    base_layer: u32,
    config: &PlanConfig,
    pitch_m: f64,
) -> Result<(), String> {
    let mut grid = Grid::new(bricks, config.finger_depth as i32 + 2);
    let mut built: Vec<usize> = Vec::new();
    for (j, &u) in order.iter().enumerate() {
        let p = bricks[u];
        if p.layer < base_layer {
            return Err(format!(
                "build step {j}: brick {u} lies below the unit's plate"
            ));
        }
        let above = grid.bricks_in(cells(&p.footprint), p.layer + 1, &|_| false);
        if !above.is_empty() {
            return Err(format!(
                "build step {j}: rule 1: brick {u} placed under {above:?}"
            ));
        }
        if p.layer > base_layer
            && !built.iter().any(|&b| {
                bricks[b].layer + 1 == p.layer && overlap(&bricks[b].footprint, &p.footprint)
            })
        {
            return Err(format!(
                "build step {j}: rule 3: brick {u} has nothing below it"
            ));
        }
        if let Err(by) = reachable(&grid, &p, config, pitch_m, &|_| false) {
            return Err(format!(
                "build step {j}: rule 2: brick {u} has no free grasp (blocked by {by:?})"
            ));
        }
        if p.layer > base_layer && config.stability != Stability::Off {
            let h = hull_footprints(bricks, &built, base_layer, config.stability, &[]);
            if !in_hull(&h, centre2(&p.footprint)) {
                return Err(format!(
                    "build step {j}: rule 4: press point of brick {u} outside the hull"
                ));
            }
        }
        grid.put(u, &p)?;
        built.push(u);
    }
    Ok(())
}

/// Replay `outcome`'s steps (assembly order) on `structure` and check every rule at every step.
/// The error names the step and the rule violated.
pub fn validate(
    structure: &Structure,
    config: &PlanConfig,
    pitch_m: f64,
    outcome: &Outcome,
) -> Result<(), String> {
    if outcome.status != Status::Feasible {
        return Err(format!("status is {:?}, not Feasible", outcome.status));
    }
    let bricks = structure.bricks();
    let n = bricks.len();
    let mut grid = Grid::new(bricks, config.finger_depth as i32 + 2);
    let mut placed = vec![false; n];
    let mut built: Vec<usize> = Vec::new();
    for (i, step) in outcome.steps.iter().enumerate() {
        let g = step.brick;
        if g >= n {
            return Err(format!("step {i}: brick {g} out of range"));
        }
        let gp = bricks[g];
        if step.layer != gp.layer {
            return Err(format!(
                "step {i}: layer {} but brick {g} is on layer {}",
                step.layer, gp.layer
            ));
        }
        if step.press_point_doubled != centre2(&gp.footprint) {
            return Err(format!(
                "step {i}: press point {:?} is not brick {g}'s footprint centre {:?}",
                step.press_point_doubled,
                centre2(&gp.footprint)
            ));
        }
        let unit: Vec<usize> = if step.subassembly.is_empty() {
            vec![g]
        } else {
            step.subassembly.clone()
        };
        for (k, &u) in unit.iter().enumerate() {
            if u >= n {
                return Err(format!("step {i}: brick {u} out of range"));
            }
            if placed[u] || unit[..k].contains(&u) {
                return Err(format!("step {i}: brick {u} placed twice"));
            }
        }
        let is_unit = !step.subassembly.is_empty();
        if is_unit {
            if !unit.contains(&g) {
                return Err(format!(
                    "step {i}: rule 5: grasped brick {g} is not in its unit {unit:?}"
                ));
            }
            if unit.len() < 2 || unit.len() > config.max_unit {
                return Err(format!(
                    "step {i}: rule 5: unit {unit:?} has {} bricks (max_unit {})",
                    unit.len(),
                    config.max_unit
                ));
            }
            if !stud_connected(bricks, &unit) {
                return Err(format!(
                    "step {i}: rule 5: unit {unit:?} is not stud-connected"
                ));
            }
            let over_g: Vec<usize> = unit
                .iter()
                .copied()
                .filter(|&u| {
                    bricks[u].layer > gp.layer && overlap(&bricks[u].footprint, &gp.footprint)
                })
                .collect();
            if !over_g.is_empty() {
                return Err(format!(
                    "step {i}: rule 5: unit bricks {over_g:?} lie above the grasped brick {g}"
                ));
            }
            let base = unit.iter().map(|&u| bricks[u].layer).min().unwrap();
            validate_order(bricks, &unit, base, config, pitch_m)
                .map_err(|e| format!("step {i}: rule 5: unit {unit:?} build order: {e}"))?;
        }
        // Rule 1: nothing built over any brick of the unit.
        for &u in &unit {
            let above =
                grid.bricks_in(cells(&bricks[u].footprint), bricks[u].layer + 1, &|_| false);
            if !above.is_empty() {
                return Err(format!(
                    "step {i}: rule 1: brick {u} placed under already-built {above:?}"
                ));
            }
        }
        // Rule 2: the grasp is a legal candidate and its fingers are free of what is built
        // and of the unit's other bricks.
        let cand = matching_candidate(&step.grasp, &gp.footprint, config, pitch_m)
            .map_err(|e| format!("step {i}: rule 2: brick {g}: {e}"))?;
        for &u in &unit {
            if u != g {
                grid.put(u, &bricks[u])
                    .map_err(|e| format!("step {i}: {e}"))?;
            }
        }
        let blockers = finger_blockers(&grid, &cand, gp.layer, &|b| b == g);
        for &u in &unit {
            if u != g {
                grid.remove(u, &bricks[u]);
            }
        }
        if !blockers.is_empty() {
            return Err(format!(
                "step {i}: rule 2: fingers of brick {g}'s grasp {:?} blocked by {blockers:?}",
                step.grasp
            ));
        }
        // Rule 3: support (a unit as a whole rests on the plate or on a built brick).
        let rests = |u: usize| {
            let p = bricks[u];
            p.layer == 0
                || built.iter().any(|&b| {
                    bricks[b].layer + 1 == p.layer && overlap(&bricks[b].footprint, &p.footprint)
                })
        };
        if !unit.iter().any(|&u| rests(u)) {
            return Err(format!(
                "step {i}: rule 3: {} {unit:?} rests on nothing",
                if is_unit { "unit" } else { "brick" }
            ));
        }
        // Rule 4: press at the grasped brick's centre.
        if gp.layer > 0 && config.stability != Stability::Off {
            let extra: Vec<usize> = if is_unit {
                unit.iter()
                    .copied()
                    .filter(|&u| bricks[u].layer == 0)
                    .collect()
            } else {
                Vec::new()
            };
            let h = hull_footprints(bricks, &built, 0, config.stability, &extra);
            if !in_hull(&h, centre2(&gp.footprint)) {
                return Err(format!(
                    "step {i}: rule 4: press point {:?} of brick {g} outside the hull of {:?}",
                    centre2(&gp.footprint),
                    h
                ));
            }
        }
        for &u in &unit {
            grid.put(u, &bricks[u])
                .map_err(|e| format!("step {i}: {e}"))?;
            placed[u] = true;
            built.push(u);
        }
    }
    if let Some(missing) = (0..n).find(|&b| !placed[b]) {
        return Err(format!("brick {missing} is never placed"));
    }
    Ok(())
}

/// Whether brick `p` may be placed onto the bricks `built` (already in `grid`) as a single
/// step under rules 1–4: the legality test of the property tests' build sequences.
pub fn legal_placement(
    grid: &Grid,
    bricks: &[Placement],
    built: &[usize],
    p: &Placement,
    config: &PlanConfig,
    pitch_m: f64,
) -> bool {
    // No overlap.
    if cells(&p.footprint)
        .iter()
        .any(|&(x, y)| grid.get(x, y, p.layer).is_some())
    {
        return false;
    }
    // Rule 1.
    if !grid
        .bricks_in(cells(&p.footprint), p.layer + 1, &|_| false)
        .is_empty()
    {
        return false;
    }
    // Rule 3.
    if p.layer > 0
        && !built
            .iter()
            .any(|&b| bricks[b].layer + 1 == p.layer && overlap(&bricks[b].footprint, &p.footprint))
    {
        return false;
    }
    // Rule 2.
    if reachable(grid, p, config, pitch_m, &|_| false).is_err() {
        return false;
    }
    // Rule 4.
    if p.layer > 0 && config.stability != Stability::Off {
        let h = hull_footprints(bricks, built, 0, config.stability, &[]);
        if !in_hull(&h, centre2(&p.footprint)) {
            return false;
        }
    }
    true
}
