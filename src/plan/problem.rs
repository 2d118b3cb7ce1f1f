//! The planning problem: every relation the rules need, computed once from the complete
//! structure S so that the search only tests membership. Any state is a subset of S, so the
//! bricks that can ever block a finger, cover a brick or support it are known up front:
//! a rule holds in a state exactly when none (or, for support, some) of those bricks is present.

use std::ops::Range;

use crate::model::{Footprint, Structure};

use super::{GraspMode, PlanConfig};

/// Axis of the plate frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
}

/// Which pair of sides the fingers close on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The sides parallel to the brick's longer axis (both pairs for a square brick).
    Long,
    /// The other pair (only with `--grasps all`, where the long side fits the opening).
    Short,
}

impl std::fmt::Display for Axis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Axis::X => "x",
            Axis::Y => "y",
        })
    }
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Side::Long => "long",
            Side::Short => "short",
        })
    }
}

/// A pair of opposing fingers on two sides of a brick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Grasp {
    /// The axis the fingers close along.
    pub closing_axis: Axis,
    pub side: Side,
    /// Offset (cells) of the fingers along the side, from the footprint's minimum corner.
    pub offset: i32,
    /// The two fingers' cells in the brick's layer (they extend to every layer above).
    pub fingers: [Footprint; 2],
    /// Grasp point (between the fingers) in half-cell units.
    pub point_doubled: [i64; 2],
    /// Distance between the fingers' inner faces, in cells.
    pub opening_cells: u32,
}

pub(crate) struct Candidate {
    pub grasp: Grasp,
    /// Bricks of S inside the fingers' volume.
    pub blockers: Range<usize>,
}

pub(crate) struct BrickRelations {
    pub footprint: Footprint,
    pub layer: u32,
    /// Bricks of S over any cell of the footprint in a higher layer.
    pub above: Range<usize>,
    /// Bricks of S this brick stands over (it is in their `above`).
    pub over: Range<usize>,
    /// Bricks of S in the layer directly below that the footprint overlaps.
    pub support: Range<usize>,
    /// Bricks joined by studs (directly above or below, overlapping).
    pub connected: Range<usize>,
    pub grasps: Range<usize>,
}

/// S with its relations, in flat arrays (no allocation per lookup).
pub(crate) struct Problem {
    pub bricks: Vec<BrickRelations>,
    pub candidates: Vec<Candidate>,
    ids: Vec<u32>,
    /// Brick indices in scan order: highest layer first, then by name.
    pub order: Vec<usize>,
    /// Position of each brick in `order`.
    pub rank: Vec<usize>,
}

impl Problem {
    /// `name_rank[i]` orders bricks of one layer (the rank of brick i's name).
    pub fn new(
        structure: &Structure,
        name_rank: &[usize],
        config: &PlanConfig,
        pitch_m: f64,
    ) -> Problem {
        let mut ids = Vec::new();
        let mut push = |list: Vec<usize>| {
            let start = ids.len();
            ids.extend(list.into_iter().map(|b| b as u32));
            start..ids.len()
        };
        let n = structure.len();
        let mut over_lists: Vec<Vec<usize>> = vec![Vec::new(); n];
        let above_lists: Vec<Vec<usize>> = (0..n).map(|i| structure.above(i)).collect();
        for (i, above) in above_lists.iter().enumerate() {
            for &a in above {
                over_lists[a].push(i);
            }
        }
        let mut candidates = Vec::new();
        let mut bricks = Vec::with_capacity(n);
        for (i, (above, over)) in above_lists.into_iter().zip(over_lists).enumerate() {
            let placement = structure.brick(i);
            let above = push(above);
            let over = push(over);
            let support = push(structure.below(i));
            let connected = push(structure.connected(i));
            let start = candidates.len();
            for grasp in grasps_of(placement.footprint, config, pitch_m) {
                let cells = grasp.fingers.iter().flat_map(|f| f.cells());
                let blockers = push(structure.bricks_in_columns(cells, placement.layer..=u32::MAX));
                candidates.push(Candidate { grasp, blockers });
            }
            bricks.push(BrickRelations {
                footprint: placement.footprint,
                layer: placement.layer,
                above,
                over,
                support,
                connected,
                grasps: start..candidates.len(),
            });
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&i| (std::cmp::Reverse(bricks[i].layer), name_rank[i]));
        let mut rank = vec![0; n];
        for (r, &i) in order.iter().enumerate() {
            rank[i] = r;
        }
        Problem {
            bricks,
            candidates,
            ids,
            order,
            rank,
        }
    }

    pub fn len(&self) -> usize {
        self.bricks.len()
    }

    /// The brick ids of a relation range.
    pub fn ids(&self, range: &Range<usize>) -> &[u32] {
        &self.ids[range.clone()]
    }
}

/// Every grasp candidate of a footprint, in preference order: long sides first, then the
/// grasp point nearest the brick's centre, then closing along x before y, then by offset.
pub fn grasps_of(footprint: Footprint, config: &PlanConfig, pitch_m: f64) -> Vec<Grasp> {
    let [sx, sy] = footprint.size;
    let mut out = Vec::new();
    // Fingers on the two sides parallel to x close along y, and vice versa.
    let long_sides: &[Axis] = match sx.cmp(&sy) {
        std::cmp::Ordering::Greater => &[Axis::Y],
        std::cmp::Ordering::Less => &[Axis::X],
        std::cmp::Ordering::Equal => &[Axis::X, Axis::Y],
    };
    for &closing in long_sides {
        push_side_grasps(&mut out, footprint, closing, Side::Long, config);
    }
    if config.grasps == GraspMode::All && sx != sy {
        let closing = if sx > sy { Axis::X } else { Axis::Y };
        let opening_m = sx.max(sy) as f64 * pitch_m;
        if opening_m <= config.max_opening_m + 1e-9 {
            push_side_grasps(&mut out, footprint, closing, Side::Short, config);
        }
    }
    let centre = footprint.centre_doubled();
    out.sort_by_key(|g| {
        let along = match g.closing_axis {
            Axis::X => (g.point_doubled[1] - centre[1]).abs(),
            Axis::Y => (g.point_doubled[0] - centre[0]).abs(),
        };
        (g.side == Side::Short, along, g.closing_axis, g.offset)
    });
    out
}

fn push_side_grasps(
    out: &mut Vec<Grasp>,
    fp: Footprint,
    closing: Axis,
    side: Side,
    config: &PlanConfig,
) {
    let (w, d) = (config.finger_width as i32, config.finger_depth as i32);
    let (along, across) = match closing {
        Axis::Y => (0, 1),
        Axis::X => (1, 0),
    };
    let length = fp.size[along] as i32;
    let (lo, hi) = ((length - w).min(0), (length - w).max(0));
    let near = fp.min[across] - d;
    let far = fp.min[across] + fp.size[across] as i32;
    for offset in lo..=hi {
        let start = fp.min[along] + offset;
        let finger = |at: i32| {
            let mut min = [0; 2];
            let mut size = [0; 2];
            min[along] = start;
            size[along] = w as u32;
            min[across] = at;
            size[across] = d as u32;
            Footprint { min, size }
        };
        let mut point = fp.centre_doubled();
        point[along] = 2 * start as i64 + w as i64;
        out.push(Grasp {
            closing_axis: closing,
            side,
            offset,
            fingers: [finger(near), finger(far)],
            point_doubled: point,
            opening_cells: fp.size[across],
        });
    }
}
