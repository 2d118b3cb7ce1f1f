//! The Assembly-by-Disassembly search: depth-first from the complete structure, taking out one
//! brick (or, where no single brick leads anywhere, one subassembly) at a time; the assembly
//! order is the reverse. Hand-written: no crate plans Duplo assemblies.
//!
//! At every state it tries the single bricks in scan order, and only where none of them leads
//! to a complete order, the units: a unit is used only where no single brick works.
//!
//! Speed without changing the answer: failed states are memoized (a bitset of the remaining
//! bricks); "is this brick covered" is a
//! counter kept up to date on every removal; the hull of the footprints that carry presses is
//! kept on a stack and recomputed only when a brick that contributes to it leaves; rule checks
//! are membership tests against relations computed once ([`Problem`]).

use std::collections::{HashMap, HashSet};

use super::bitset::BrickSet;
use super::geometry::{self, Point};
use super::problem::Problem;
use super::{PlanConfig, Rule, Stability};

/// One step of the disassembly.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Move {
    Single {
        brick: usize,
        candidate: usize,
    },
    Unit {
        grasped: usize,
        candidate: usize,
        /// The unit's bricks in their own build order (nested units flattened).
        build: Vec<usize>,
    },
}

impl Move {
    fn members(&self) -> &[usize] {
        match self {
            Move::Single { brick, .. } => std::slice::from_ref(brick),
            Move::Unit { build, .. } => build,
        }
    }
}

/// Why a brick could not be taken out of a state.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Blocked {
    pub rule: Rule,
    pub by: Vec<usize>,
}

/// What ended the search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Verdict {
    Feasible,
    Infeasible,
    LimitReached,
}

struct Undo {
    hull_pushed: bool,
}

pub(crate) struct Search<'p> {
    problem: &'p Problem,
    config: &'p PlanConfig,
    base_layer: u32,
    max_unit: usize,
    present: BrickSet,
    /// The bricks this search plans (all of S, or a unit's members).
    universe: BrickSet,
    remaining: usize,
    covered: Vec<u32>,
    hulls: Vec<Vec<Point>>,
    failed: HashSet<Vec<u64>>,
    path: Vec<Move>,
    solution: Option<Vec<Move>>,
    stuck: Option<BrickSet>,
    unit_plans: HashMap<Vec<usize>, Option<Vec<usize>>>,
    scratch: Vec<Point>,
    pub states: u64,
    max_states: u64,
    limit_hit: bool,
}

impl<'p> Search<'p> {
    /// A search over the bricks `universe` of `problem`, whose lowest layer is `base_layer`
    /// (the plate), with units of at most `max_unit` bricks.
    pub fn new(
        problem: &'p Problem,
        config: &'p PlanConfig,
        universe: &[usize],
        max_unit: usize,
    ) -> Self {
        let n = problem.len();
        let mut present = BrickSet::empty(n);
        for &b in universe {
            present.insert(b);
        }
        let base_layer = universe
            .iter()
            .map(|&b| problem.bricks[b].layer)
            .min()
            .unwrap_or(0);
        let mut covered = vec![0u32; n];
        for &b in universe {
            let rel = &problem.bricks[b];
            covered[b] = problem
                .ids(&rel.above)
                .iter()
                .filter(|&&a| present.contains(a as usize))
                .count() as u32;
        }
        let mut search = Search {
            problem,
            config,
            base_layer,
            max_unit,
            universe: present.clone(),
            present,
            remaining: universe.len(),
            covered,
            hulls: Vec::new(),
            failed: HashSet::new(),
            path: Vec::new(),
            solution: None,
            stuck: None,
            unit_plans: HashMap::new(),
            scratch: Vec::new(),
            states: 0,
            max_states: config.max_states,
            limit_hit: false,
        };
        let hull = search.hull_where(|_| true);
        search.hulls.push(hull);
        search
    }

    /// The plate's layer is `layer`, whatever the universe's lowest is (a state checked on its
    /// own, where the bricks below may be missing).
    pub fn with_base_layer(mut self, layer: u32) -> Self {
        self.base_layer = layer;
        self
    }

    /// Run the search: depth first in scan order, single bricks before units at every state.
    pub fn run(&mut self) -> Verdict {
        if self.solve() {
            Verdict::Feasible
        } else if self.limit_hit {
            Verdict::LimitReached
        } else {
            Verdict::Infeasible
        }
    }

    /// The disassembly found by [`Search::run`].
    pub fn solution(&self) -> Option<&[Move]> {
        self.solution.as_deref()
    }

    /// The smallest state from which nothing could be taken out, if the search met one.
    pub fn stuck_state(&self) -> Option<&BrickSet> {
        self.stuck.as_ref()
    }

    pub fn failed_states(&self) -> usize {
        self.failed.len()
    }

    fn solve(&mut self) -> bool {
        if self.remaining == 0 {
            self.solution = Some(self.path.clone());
            return true;
        }
        if self.failed.contains(self.present.words()) {
            return false;
        }
        self.states += 1;
        if self.states > self.max_states {
            self.limit_hit = true;
            return false;
        }
        let mut moved = false;
        for r in 0..self.problem.order.len() {
            let brick = self.problem.order[r];
            if !self.present.contains(brick) || self.covered[brick] != 0 {
                continue;
            }
            let Some(candidate) = self.single_move(brick) else {
                continue;
            };
            moved = true;
            if self.try_move(Move::Single { brick, candidate }) {
                return true;
            }
            if self.limit_hit {
                return false;
            }
        }
        if self.max_unit >= 2 {
            for unit in self.unit_moves() {
                moved = true;
                if self.try_move(unit) {
                    return true;
                }
                if self.limit_hit {
                    return false;
                }
            }
        }
        if !moved && self.stuck.as_ref().is_none_or(|s| s.len() > self.remaining) {
            self.stuck = Some(self.present.clone());
        }
        self.failed.insert(self.present.words().to_vec());
        false
    }

    fn try_move(&mut self, m: Move) -> bool {
        let undo = self.take_out(m.members());
        self.path.push(m);
        let found = self.solve();
        let m = self.path.pop().expect("pushed above");
        self.put_back(m.members(), undo);
        found
    }

    /// Remove bricks from the state, keeping counters and the hull stack current.
    fn take_out(&mut self, members: &[usize]) -> Undo {
        for &b in members {
            self.present.remove(b);
            for &x in self.problem.ids(&self.problem.bricks[b].over) {
                if self.universe.contains(x as usize) {
                    self.covered[x as usize] -= 1;
                }
            }
        }
        self.remaining -= members.len();
        let hull_pushed = members.iter().any(|&b| self.carries_presses(b));
        if hull_pushed {
            let hull = self.hull_where(|_| true);
            self.hulls.push(hull);
        }
        Undo { hull_pushed }
    }

    fn put_back(&mut self, members: &[usize], undo: Undo) {
        for &b in members {
            self.present.insert(b);
            for &x in self.problem.ids(&self.problem.bricks[b].over) {
                if self.universe.contains(x as usize) {
                    self.covered[x as usize] += 1;
                }
            }
        }
        self.remaining += members.len();
        if undo.hull_pushed {
            self.hulls.pop();
        }
    }

    /// Whether brick `b`'s footprint is part of the stability hull.
    fn carries_presses(&self, b: usize) -> bool {
        match self.config.stability {
            Stability::GroundHull => self.problem.bricks[b].layer == self.base_layer,
            Stability::FootprintHull => true,
            Stability::Off => false,
        }
    }

    /// Hull of the footprint corners of present, press-carrying bricks that pass `keep`.
    fn hull_where(&mut self, keep: impl Fn(usize) -> bool) -> Vec<Point> {
        if self.config.stability == Stability::Off {
            return Vec::new();
        }
        let mut points = std::mem::take(&mut self.scratch);
        points.clear();
        for b in self.present.iter() {
            if self.carries_presses(b) && keep(b) {
                points.extend(self.problem.bricks[b].footprint.corners_doubled());
            }
        }
        let hull = geometry::convex_hull(&mut points);
        self.scratch = points;
        hull
    }

    fn current_hull(&self) -> &[Point] {
        self.hulls.last().map(Vec::as_slice).unwrap_or(&[])
    }

    /// Rule 2: the first grasp candidate whose fingers are free of every other present brick.
    fn reachable(&self, b: usize) -> Option<usize> {
        let rel = &self.problem.bricks[b];
        rel.grasps.clone().find(|&c| {
            let blockers = &self.problem.candidates[c].blockers;
            self.problem
                .ids(blockers)
                .iter()
                .all(|&x| !self.present.contains(x as usize))
        })
    }

    /// Rule 3: on the plate, or on a present brick of the layer below.
    fn supported(&self, b: usize) -> bool {
        let rel = &self.problem.bricks[b];
        rel.layer == self.base_layer
            || self
                .problem
                .ids(&rel.support)
                .iter()
                .any(|&s| self.present.contains(s as usize))
    }

    /// Rule 4 for pressing `b` with the bricks `leaving` (b and its unit) taken out: the press
    /// point must lie in the hull of what stays plus the unit's own plate-layer bricks.
    fn press_stable(&mut self, b: usize, leaving: &[usize]) -> bool {
        let rel = &self.problem.bricks[b];
        if rel.layer == self.base_layer || self.config.stability == Stability::Off {
            return true;
        }
        let point = rel.footprint.centre_doubled();
        let base = self.base_layer;
        let problem = self.problem;
        let bricks = &problem.bricks;
        let leaves_hull = |x: usize| leaving.contains(&x) && bricks[x].layer != base;
        let hull = self.current_hull();
        let unchanged = leaving
            .iter()
            .filter(|&&x| self.carries_presses(x) && leaves_hull(x))
            .all(|&x| {
                bricks[x]
                    .footprint
                    .corners_doubled()
                    .iter()
                    .all(|&c| !geometry::is_vertex(hull, c))
            });
        if unchanged {
            return geometry::contains(hull, point);
        }
        let hull = self.hull_where(|x| !leaves_hull(x));
        geometry::contains(&hull, point)
    }

    /// Rules 2–4 for taking out `b` alone; the grasp candidate used.
    fn single_move(&mut self, b: usize) -> Option<usize> {
        let candidate = self.reachable(b)?;
        (self.supported(b) && self.press_stable(b, &[b])).then_some(candidate)
    }

    /// Why `b` cannot be taken out of the current state alone (None: it can).
    pub fn blocked(&mut self, b: usize) -> Option<Blocked> {
        let present_of = |ids: &[u32], present: &BrickSet| -> Vec<usize> {
            let mut v: Vec<usize> = ids
                .iter()
                .map(|&x| x as usize)
                .filter(|&x| present.contains(x))
                .collect();
            v.sort_unstable();
            v.dedup();
            v
        };
        let rel = &self.problem.bricks[b];
        if self.covered[b] != 0 {
            let by = present_of(self.problem.ids(&rel.above), &self.present);
            return Some(Blocked {
                rule: Rule::Covered,
                by,
            });
        }
        if self.reachable(b).is_none() {
            let ids: Vec<u32> = rel
                .grasps
                .clone()
                .flat_map(|c| {
                    self.problem
                        .ids(&self.problem.candidates[c].blockers)
                        .iter()
                        .copied()
                })
                .collect();
            let by = present_of(&ids, &self.present);
            return Some(Blocked {
                rule: Rule::Grasp,
                by,
            });
        }
        if !self.supported(b) {
            return Some(Blocked {
                rule: Rule::Support,
                by: Vec::new(),
            });
        }
        if !self.press_stable(b, &[b]) {
            return Some(Blocked {
                rule: Rule::Stability,
                by: Vec::new(),
            });
        }
        None
    }

    /// Rule 1: another present brick stands over `b`.
    pub fn is_covered(&self, b: usize) -> bool {
        self.covered[b] != 0
    }

    pub fn present(&self) -> &BrickSet {
        &self.present
    }

    /// Replay a disassembly from the current state, calling `visit` before each move.
    pub fn replay(&mut self, moves: &[Move], mut visit: impl FnMut(&mut Self, usize, &Move)) {
        let mut undos = Vec::with_capacity(moves.len());
        for (i, m) in moves.iter().enumerate() {
            visit(self, i, m);
            undos.push(self.take_out(m.members()));
        }
        for (m, undo) in moves.iter().zip(undos).rev() {
            self.put_back(m.members(), undo);
        }
    }

    /// Run `f` on the state with `bricks` taken out, then put them back.
    pub fn with_taken_out(&mut self, bricks: &[usize], f: impl FnOnce(&mut Self)) {
        let undo = self.take_out(bricks);
        f(self);
        self.put_back(bricks, undo);
    }

    /// Rule 5: every unit that can be taken out of the current state, in scan order of the
    /// grasped brick, then by size.
    fn unit_moves(&mut self) -> Vec<Move> {
        let mut moves = Vec::new();
        for r in 0..self.problem.order.len() {
            let g = self.problem.order[r];
            if !self.present.contains(g) || self.covered[g] != 0 {
                continue;
            }
            let Some(candidate) = self.reachable(g) else {
                continue;
            };
            for members in self.connected_sets(g) {
                if !self.unit_can_leave(g, &members) {
                    continue;
                }
                if let Some(build) = self.unit_plan(&members) {
                    moves.push(Move::Unit {
                        grasped: g,
                        candidate,
                        build,
                    });
                }
            }
        }
        moves
    }

    /// Connected sets of present bricks containing `g`, 2 to `max_unit` bricks, each sorted by
    /// scan rank; smaller sets first.
    fn connected_sets(&self, g: usize) -> Vec<Vec<usize>> {
        let mut out: Vec<Vec<usize>> = Vec::new();
        let mut frontier = vec![vec![g]];
        for _ in 1..self.max_unit {
            let mut next: Vec<Vec<usize>> = Vec::new();
            for set in &frontier {
                for &m in set {
                    for &x in self.problem.ids(&self.problem.bricks[m].connected) {
                        let x = x as usize;
                        if !self.present.contains(x) || set.contains(&x) {
                            continue;
                        }
                        let mut grown = set.clone();
                        grown.push(x);
                        grown.sort_by_key(|&b| self.problem.rank[b]);
                        if !next.contains(&grown) {
                            next.push(grown);
                        }
                    }
                }
            }
            out.extend(next.iter().cloned());
            frontier = next;
        }
        out
    }

    /// The conditions of rule 5 other than the unit's own plan.
    fn unit_can_leave(&mut self, g: usize, members: &[usize]) -> bool {
        let p = self.problem;
        let in_unit = |x: u32| members.contains(&(x as usize));
        // Nothing outside the unit above any of its bricks.
        let uncovered = members.iter().all(|&u| {
            p.ids(&p.bricks[u].above)
                .iter()
                .all(|&a| in_unit(a) || !self.present.contains(a as usize))
        });
        // It rests on the plate or on a brick that stays.
        let rests = members.iter().any(|&u| {
            p.bricks[u].layer == self.base_layer
                || p.ids(&p.bricks[u].support)
                    .iter()
                    .any(|&s| !in_unit(s) && self.present.contains(s as usize))
        });
        uncovered && rests && self.press_stable(g, members)
    }

    /// The unit's build order, planned as a structure of its own on its lowest layer, one
    /// brick at a time: it is built on the pick plate brick by brick, so its build order (the
    /// plan's `subassembly`) is an executable sequence with nothing nested inside it.
    fn unit_plan(&mut self, members: &[usize]) -> Option<Vec<usize>> {
        let mut key = members.to_vec();
        key.sort_unstable();
        if let Some(plan) = self.unit_plans.get(&key) {
            return plan.clone();
        }
        let mut sub = Search::new(self.problem, self.config, members, 1);
        let plan = match sub.run() {
            Verdict::Feasible => sub.solution().map(|moves| {
                moves
                    .iter()
                    .rev()
                    .flat_map(|m| m.members().to_vec())
                    .collect()
            }),
            _ => None,
        };
        self.states += sub.states;
        self.unit_plans.insert(key, plan.clone());
        plan
    }
}
