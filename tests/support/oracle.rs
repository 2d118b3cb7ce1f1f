//! A brute-force reference for the planner's verdict, from the contract text alone: an
//! exhaustive disassembly search over bitsets of remaining bricks, with every rule written as
//! plain pairwise geometry (no grid, no incremental state). Slow and obvious on purpose; only
//! for the small structures of the property tests (at most 64 bricks, in practice ~16).

#![allow(dead_code)]

use std::collections::HashSet;

use duplo_batch::model::{Footprint, Placement};
use duplo_batch::plan::{PlanConfig, Stability};

use super::validator::{candidates, centre2, in_hull, overlap};

pub type Set = u64;

fn members(s: Set) -> impl Iterator<Item = usize> {
    (0..64).filter(move |&i| s & (1u64 << i) != 0)
}

fn bit(i: usize) -> Set {
    1u64 << i
}

/// Why brick `p` cannot be inserted (as a single brick) onto `state` minus `p`, or `None`.
/// The rule numbers follow the contract; `base` is the plate layer.
pub fn single_blocked(
    bricks: &[Placement],
    state: Set,
    p: usize,
    base: u32,
    config: &PlanConfig,
    pitch_m: f64,
) -> Option<u32> {
    let me = bricks[p];
    let others = || members(state & !bit(p));
    // Rule 1.
    if others().any(|q| bricks[q].layer > me.layer && overlap(&bricks[q].footprint, &me.footprint))
    {
        return Some(1);
    }
    // Rule 2.
    if !grasp_free(bricks, state & !bit(p), &me, config, pitch_m) {
        return Some(2);
    }
    // Rule 3.
    if me.layer > base
        && !others().any(|q| {
            bricks[q].layer + 1 == me.layer && overlap(&bricks[q].footprint, &me.footprint)
        })
    {
        return Some(3);
    }
    // Rule 4.
    if me.layer > base && !press_ok(bricks, state & !bit(p), 0, &me, base, config) {
        return Some(4);
    }
    None
}

/// Whether some grasp candidate of `me` has fingers free of every brick of `obstacles`.
pub fn grasp_free(
    bricks: &[Placement],
    obstacles: Set,
    me: &Placement,
    config: &PlanConfig,
    pitch_m: f64,
) -> bool {
    candidates(&me.footprint, config, pitch_m).iter().any(|c| {
        !members(obstacles).any(|q| {
            bricks[q].layer >= me.layer
                && c.fingers.iter().any(|f| overlap(f, &bricks[q].footprint))
        })
    })
}

/// Rule 4 for `me` pressed onto `rest` (plus `extra_ground`'s plate-layer footprints).
fn press_ok(
    bricks: &[Placement],
    rest: Set,
    extra_ground: Set,
    me: &Placement,
    base: u32,
    config: &PlanConfig,
) -> bool {
    let hull: Vec<Footprint> = members(rest)
        .filter(|&q| match config.stability {
            Stability::GroundHull => bricks[q].layer == base,
            _ => true,
        })
        .chain(members(extra_ground).filter(|&q| bricks[q].layer == base))
        .map(|q| bricks[q].footprint)
        .collect();
    match config.stability {
        Stability::Off => true,
        _ => in_hull(&hull, centre2(&me.footprint)),
    }
}

fn connected(bricks: &[Placement], u: Set) -> bool {
    let first = match members(u).next() {
        Some(f) => f,
        None => return false,
    };
    let mut reached = bit(first);
    loop {
        let mut grew = false;
        for a in members(reached) {
            for b in members(u & !reached) {
                let (pa, pb) = (bricks[a], bricks[b]);
                if (pa.layer + 1 == pb.layer || pb.layer + 1 == pa.layer)
                    && overlap(&pa.footprint, &pb.footprint)
                {
                    reached |= bit(b);
                    grew = true;
                }
            }
        }
        if !grew {
            return reached == u;
        }
    }
}

pub struct Oracle<'a> {
    bricks: &'a [Placement],
    config: &'a PlanConfig,
    pitch_m: f64,
    failed: HashSet<(Set, u32)>,
    /// Units whose own single-brick plan was checked: (unit, feasible).
    unit_plans: std::collections::HashMap<Set, bool>,
    pub states: u64,
}

impl<'a> Oracle<'a> {
    pub fn new(bricks: &'a [Placement], config: &'a PlanConfig, pitch_m: f64) -> Oracle<'a> {
        assert!(bricks.len() <= 64);
        Oracle {
            bricks,
            config,
            pitch_m,
            failed: HashSet::new(),
            unit_plans: Default::default(),
            states: 0,
        }
    }

    /// Whether the whole structure has an order under the rules (units included when
    /// `max_unit` ≥ 2; a unit's own plan uses single bricks).
    pub fn feasible(&mut self) -> bool {
        let all = if self.bricks.len() == 64 {
            u64::MAX
        } else {
            (1u64 << self.bricks.len()) - 1
        };
        self.solve(all, 0, self.config.max_unit)
    }

    /// Whether `state` (on the plate) can be taken apart completely.
    pub fn solve_from(&mut self, state: Set) -> bool {
        self.solve(state, 0, self.config.max_unit)
    }

    /// Whether single brick `p` passes rules 1–4 in `state` (on the plate).
    pub fn single_ok(&self, state: Set, p: usize) -> bool {
        single_blocked(self.bricks, state, p, 0, self.config, self.pitch_m).is_none()
    }

    /// The first single-brick disassembly order that a depth-first search finds when it scans
    /// candidates from the highest layer down, ties by `rank` (the contract's scan order),
    /// returned in ASSEMBLY order; `None` if there is none.
    pub fn first_order(&mut self, rank: &[usize]) -> Option<Vec<usize>> {
        let all = (1u64 << self.bricks.len()) - 1;
        let mut scan: Vec<usize> = (0..self.bricks.len()).collect();
        scan.sort_by_key(|&b| (std::cmp::Reverse(self.bricks[b].layer), rank[b]));
        let mut out = Vec::new();
        if self.first(all, &scan, &mut out) {
            out.reverse();
            Some(out)
        } else {
            None
        }
    }

    fn first(&mut self, state: Set, scan: &[usize], out: &mut Vec<usize>) -> bool {
        if state == 0 {
            return true;
        }
        if self.failed.contains(&(state, 0)) {
            return false;
        }
        for &p in scan {
            if state & bit(p) != 0
                && single_blocked(self.bricks, state, p, 0, self.config, self.pitch_m).is_none()
            {
                out.push(p);
                if self.first(state & !bit(p), scan, out) {
                    return true;
                }
                out.pop();
            }
        }
        self.failed.insert((state, 0));
        false
    }

    fn solve(&mut self, state: Set, base: u32, max_unit: usize) -> bool {
        if state == 0 {
            return true;
        }
        if self.failed.contains(&(state, base)) {
            return false;
        }
        self.states += 1;
        for p in members(state) {
            if single_blocked(self.bricks, state, p, base, self.config, self.pitch_m).is_none()
                && self.solve(state & !bit(p), base, max_unit)
            {
                return true;
            }
        }
        if max_unit >= 2 {
            for u in self.units(state, max_unit) {
                if self.unit_removable(state, u) && self.solve(state & !u, base, max_unit) {
                    return true;
                }
            }
        }
        self.failed.insert((state, base));
        false
    }

    /// Connected subsets of `state` of 2..=max_unit bricks.
    fn units(&self, state: Set, max_unit: usize) -> Vec<Set> {
        let mut found: HashSet<Set> = HashSet::new();
        let mut frontier: Vec<Set> = members(state).map(bit).collect();
        for _ in 1..max_unit {
            let mut next = Vec::new();
            for u in frontier {
                for a in members(u) {
                    for b in members(state & !u) {
                        let (pa, pb) = (self.bricks[a], self.bricks[b]);
                        if (pa.layer + 1 == pb.layer || pb.layer + 1 == pa.layer)
                            && overlap(&pa.footprint, &pb.footprint)
                            && found.insert(u | bit(b))
                        {
                            next.push(u | bit(b));
                        }
                    }
                }
            }
            frontier = next;
        }
        let mut v: Vec<Set> = found.into_iter().collect();
        v.sort_unstable();
        v
    }

    /// Rule 5 (on the main plate, layer 0): may unit `u` come out of `state` as one step?
    fn unit_removable(&mut self, state: Set, u: Set) -> bool {
        let b = self.bricks;
        let outside = state & !u;
        // Nothing outside U above any brick of U.
        for x in members(u) {
            if members(outside)
                .any(|q| b[q].layer > b[x].layer && overlap(&b[q].footprint, &b[x].footprint))
            {
                return false;
            }
        }
        // U rests on the plate or on a brick below.
        let rests = members(u).any(|x| {
            b[x].layer == 0
                || members(outside).any(|q| {
                    b[q].layer + 1 == b[x].layer && overlap(&b[q].footprint, &b[x].footprint)
                })
        });
        if !rests {
            return false;
        }
        let grasp_ok = members(u).any(|g| {
            let gp = b[g];
            let nothing_over = !members(u & !bit(g))
                .any(|x| b[x].layer > gp.layer && overlap(&b[x].footprint, &gp.footprint));
            nothing_over
                && grasp_free(b, state & !bit(g), &gp, self.config, self.pitch_m)
                && (gp.layer == 0 || press_ok(b, outside, u, &gp, 0, self.config))
        });
        if !grasp_ok {
            return false;
        }
        if let Some(&ok) = self.unit_plans.get(&u) {
            return ok;
        }
        let base = members(u).map(|x| b[x].layer).min().unwrap();
        let mut sub = Oracle::new(self.bricks, self.config, self.pitch_m);
        let ok = sub.solve(u, base, 1);
        self.unit_plans.insert(u, ok);
        ok
    }
}
