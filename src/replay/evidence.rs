//! The evidence of each step, measured from what was recorded: the grasp (the TCP at closure
//! against the brick's perceived pose before it, and the opening the fingers closed to), the
//! carry (the fingers' opening and the held brick's pose relative to the TCP), the placement
//! (the brick found under the release point afterwards: tilt, seat gap, error against its
//! target) and what the press did to the bricks already there.
//!
//! The closing axis is the TCP's y axis and the approach its z axis (down), as in both grippers'
//! TCP frames here.

use nalgebra::{Isometry3, Vector3};

use crate::model::{Catalog, TargetSpec};
use crate::perception::detection::yaw_symmetry_order;
use crate::pipeline::ReplaySettings;

use super::observe::{Seen, SeenBrick};
use super::phases::{State, StepEnd, Timeline};
use super::realized::{self, Brick, BrickGeometry};
use super::signals::Signals;

/// A brick must have been seen in this share of an interval's frames to count as there.
const MIN_SHARE: f64 = 0.3;
/// The placed brick is the one nearest the release point, within this (m).
pub const PLACE_RADIUS_M: f64 = 0.04;
/// A grasped brick is the resting one nearest the closure point, within this (m).
pub const GRASP_RADIUS_M: f64 = 0.06;
/// The name of a placement carried from the grasp by the arm's motion (then the step).
const RELEASED: &str = "released ";
/// A brick knocked off lands at least this far from where it stood (m): farther than a stud
/// pitch and a half, the largest error of a view that sees a brick's sides only.
const KNOCKED_AWAY_M: f64 = 0.025;
/// The realized state after a release is read from this long after it (ns): the fingers are
/// clear of the brick.
const AFTER_RELEASE_NS: i64 = 300_000_000;

/// One attempt's closure.
#[derive(Debug, Clone, PartialEq)]
pub struct Grasp {
    pub attempt: u32,
    pub t_ns: i64,
    pub tcp: Isometry3<f64>,
    /// Opening the fingers closed to (m).
    pub closed_m: f64,
    /// The fingers closed on nothing.
    pub empty: bool,
    /// The resting brick nearest the closure, as seen before it.
    pub brick: Option<SeenBrick>,
    /// TCP minus brick centre along the closing axis (m).
    pub offset_m: Option<f64>,
    /// TCP above the brick's body centre (m).
    pub height_m: Option<f64>,
    /// Distance from the closure point to the nearest perceived brick's outline (m).
    pub clearance_m: Option<f64>,
}

/// The carry of the attempt that held a brick.
#[derive(Debug, Clone, PartialEq)]
pub struct Carry {
    /// How much the fingers narrowed after the grasp settled (m).
    pub narrowing_m: f64,
    /// The fingers closed on nothing while carrying.
    pub lost: bool,
    /// Drift of the held brick relative to the TCP (m) and its turn (degrees), from the held
    /// views; `None` without two of them.
    pub drift_m: Option<f64>,
    pub turn_deg: Option<f64>,
    /// Tilt of the held brick relative to the TCP's approach (degrees).
    pub held_tilt_deg: Option<f64>,
    pub held_views: usize,
}

/// The placement.
#[derive(Debug, Clone, PartialEq)]
pub struct Place {
    pub t_ns: i64,
    /// Released in the assembly area (else: a staging move).
    pub in_assembly: bool,
    /// The brick found under the release point afterwards (plate frame).
    pub brick: Option<Brick>,
    pub tilt_deg: Option<f64>,
    pub seat_gap_m: Option<f64>,
    /// Its target (spec index) and its error, for a placement in the assembly.
    pub target: Option<usize>,
    pub error: Option<realized::Error>,
}

/// Everything measured of one step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepEvidence {
    pub step: usize,
    /// The brick the events name, else the target the placed brick matched.
    pub brick: String,
    pub end: StepEnd,
    pub attempts: u32,
    pub start_ns: i64,
    pub end_ns: i64,
    pub grasps: Vec<Grasp>,
    pub carry: Option<Carry>,
    pub place: Option<Place>,
    /// Bricks of the structure the press moved or removed (their realized names).
    pub knocked: Vec<String>,
    /// Bricks in the assembly area, off the main structure, that were not before the step.
    pub new_loose: Vec<String>,
    /// Still time at the end of a timed-out step (s).
    pub idle_s: f64,
    /// Frames perceived during the step.
    pub frames: usize,
}

/// The context every step's measurement reads.
pub struct Measure<'a> {
    pub signals: &'a Signals,
    pub timeline: &'a Timeline,
    pub seen: &'a Seen,
    pub spec: &'a TargetSpec,
    pub catalog: &'a Catalog,
    pub settings: &'a ReplaySettings,
    /// `base_from_assembly_plate`.
    pub base_from_plate: Isometry3<f64>,
}

impl Measure<'_> {
    /// The bricks resting in `[from, to]`, in the plate frame, named `track N`.
    pub fn realized_between(&self, from_ns: i64, to_ns: i64) -> Vec<(Brick, SeenBrick)> {
        self.resting_in_plate_frame(from_ns, to_ns, MIN_SHARE)
    }

    /// The resting bricks seen in `[from, to]` by at least `min_share` of its frames, in the
    /// plate frame.
    fn resting_in_plate_frame(
        &self,
        from_ns: i64,
        to_ns: i64,
        min_share: f64,
    ) -> Vec<(Brick, SeenBrick)> {
        let plate_from_base = self.base_from_plate.inverse();
        self.seen
            .resting_between(from_ns, to_ns, self.catalog, min_share)
            .into_iter()
            .map(|s| {
                (
                    Brick {
                        name: format!("track {}", s.track),
                        color: s.color.clone(),
                        brick_type: s.brick_type.clone(),
                        pose: plate_from_base * s.base_pose,
                    },
                    s,
                )
            })
            .collect()
    }

    /// When the realized state after `step` is read: from shortly after its release to the
    /// next step's descent to place (or the end).
    pub fn after_step(&self, step: usize) -> Option<(i64, i64)> {
        let release = self.timeline.phase(step, State::Release, None)?;
        let from = release.end_ns.max(release.start_ns + AFTER_RELEASE_NS);
        let to = self
            .timeline
            .transitions
            .iter()
            .find(|t| t.step > step && t.state == State::DescendToPlace)
            .map_or(self.timeline.end_ns, |t| t.t_ns);
        Some((from, to.max(from)))
    }

    /// The evidence of every step of the timeline, and the realized bricks of the assembly
    /// area after the last.
    pub fn steps(&self) -> (Vec<StepEvidence>, Vec<Brick>) {
        let mut state: Vec<Brick> = Vec::new();
        let steps = self
            .timeline
            .steps()
            .into_iter()
            .map(|s| self.step(s, &mut state))
            .collect();
        (steps, state)
    }

    /// The assembly area after `step`: the bricks seen there, and those of `before` that were
    /// not seen (a brick on them, or of their colour beside them, cuts their outline, or the arm
    /// hides them) unless a brick of their colour and footprint appeared elsewhere than where
    /// the step released its own (loose in the area, or anywhere outside it where none was seen
    /// before the step): those were knocked off, and are returned by name.
    fn state_after(&self, step: usize, before: &[Brick]) -> Option<(Vec<Brick>, Vec<String>)> {
        let (from, to) = self.after_step(step)?;
        if self.seen.frames_between(from, to) == 0 {
            return None;
        }
        let seen: Vec<Brick> = self
            .realized_between(from, to)
            .into_iter()
            .map(|(b, _)| b)
            .filter(|b| realized::in_assembly_area(b, self.spec))
            .collect();
        // A brick knocked out of the area lands during the press, and the arm may hide it
        // again once it lets go: any view from the descent on counts.
        let outside = self.resting_outside(self.descent_to_place(step), to);
        let release = self.release_point(step);
        let near = |a: &Brick, b: &Brick| {
            a.color == b.color
                && (a.pose.translation.vector - b.pose.translation.vector).norm()
                    <= self.settings.knocked_m
        };
        // A brick knocked off lies loose: off the lattice, or over nothing it could stand on;
        // or it left the area, to where no brick of its colour was seen before the step.
        let on_structure = realized::main_structure(&seen, self.spec, self.catalog);
        // One that landed outside before the step was not knocked off by it.
        let outside_before = self.resting_outside(0, self.descent_to_place(step));
        let mut newcomers: Vec<&Brick> = seen
            .iter()
            .zip(&on_structure)
            .filter(|(_, on)| !**on)
            .map(|(a, _)| a)
            .filter(|a| !before.iter().any(|b| near(a, b)))
            .chain(
                outside
                    .iter()
                    .filter(|a| !outside_before.iter().any(|b| near(a, b))),
            )
            .filter(|a| {
                release.is_none_or(|r| (a.pose.translation.vector - r).xy().norm() > PLACE_RADIUS_M)
            })
            .collect();
        // A brick seen again where it was keeps its first pose after placement: later views of
        // it are cut by the bricks put on it since.
        let mut state: Vec<Brick> = seen
            .iter()
            .map(|a| before.iter().find(|b| near(a, b)).unwrap_or(a).clone())
            .collect();
        let mut gone = Vec::new();
        for b in before.iter().filter(|b| !seen.iter().any(|a| near(a, b))) {
            let landed = newcomers.iter().position(|a| {
                a.color == b.color
                    && same_class(a, b, self.catalog)
                    && (a.pose.translation.vector - b.pose.translation.vector).norm()
                        >= KNOCKED_AWAY_M
            });
            match landed {
                Some(k) => {
                    newcomers.remove(k);
                    gone.push(b.name.clone());
                }
                None => state.push(b.clone()),
            }
        }
        Some((state, gone))
    }

    /// When `step` first descends to place (0 when it never does).
    fn descent_to_place(&self, step: usize) -> i64 {
        self.timeline
            .transitions
            .iter()
            .find(|t| t.step == step && t.state == State::DescendToPlace)
            .map_or(0, |t| t.t_ns)
    }

    /// The bricks resting outside the assembly area in any view of `[from, to]`.
    fn resting_outside(&self, from_ns: i64, to_ns: i64) -> Vec<Brick> {
        self.resting_in_plate_frame(from_ns, to_ns, 0.0)
            .into_iter()
            .map(|(b, _)| b)
            .filter(|b| !realized::in_assembly_area(b, self.spec))
            .collect()
    }

    /// Where the grasped brick was let go, by the arm's motion: its pose relative to the TCP at
    /// the closure carried to the TCP at the release (plate frame), for a placement in the
    /// assembly that no view after it shows (the gripper hovering over it until the run ends,
    /// say). `None` when a new brick was seen there, or nothing was seen grasped.
    fn carried_to_release(
        &self,
        step: usize,
        grasp: Option<&Grasp>,
        state: &[Brick],
        before: &[Brick],
    ) -> Option<Brick> {
        let g = grasp.filter(|g| !g.empty)?;
        let brick = g.brick.as_ref()?;
        let release = self.timeline.phase(step, State::Release, None)?;
        let tcp = self.signals.at(release.start_ns)?.tcp;
        let pose = self.base_from_plate.inverse() * tcp * g.tcp.inverse() * brick.base_pose;
        let placed = Brick {
            name: format!("{RELEASED}{step}"),
            color: brick.color.clone(),
            brick_type: brick.brick_type.clone(),
            pose,
        };
        let seen_there = state.iter().any(|b| {
            !before.iter().any(|o| o.name == b.name)
                && (b.pose.translation.vector - pose.translation.vector)
                    .xy()
                    .norm()
                    <= PLACE_RADIUS_M
        });
        (realized::in_assembly_area(&placed, self.spec) && !seen_there).then_some(placed)
    }

    /// The TCP at `step`'s release, in the plate frame.
    fn release_point(&self, step: usize) -> Option<Vector3<f64>> {
        let release = self.timeline.phase(step, State::Release, None)?;
        let tcp = self.signals.at(release.start_ns)?.tcp;
        Some((self.base_from_plate.inverse() * tcp).translation.vector)
    }

    fn step(&self, step: usize, state: &mut Vec<Brick>) -> StepEvidence {
        let of_step: Vec<_> = self
            .timeline
            .transitions
            .iter()
            .filter(|t| t.step == step && t.state != State::Plan)
            .collect();
        let start_ns = of_step.first().map_or(0, |t| t.t_ns);
        let end_ns = self
            .timeline
            .transitions
            .iter()
            .find(|t| t.step > step || matches!(t.state, State::Done | State::Failed))
            .filter(|t| t.t_ns >= start_ns)
            .map_or(self.timeline.end_ns, |t| t.t_ns);
        let attempts = self.timeline.attempts(step);
        let grasps: Vec<Grasp> = (1..=attempts).filter_map(|a| self.grasp(step, a)).collect();
        let carry = self.carry(step, attempts);
        let before = state.clone();
        let (knocked, new_loose) = match self.state_after(step, &before) {
            Some((after, gone)) => {
                let loose = self.new_loose(&before, &after);
                *state = after;
                (gone, loose)
            }
            None => (Vec::new(), Vec::new()),
        };
        if let Some(b) = self.carried_to_release(step, grasps.last(), state, &before) {
            state.push(b);
        }
        let place = self.place(step, grasps.last(), state, &before);
        let end = self.timeline.step_end(step, self.settings);
        let idle_s = if end == StepEnd::TimedOut {
            let still_since = of_step
                .iter()
                .rev()
                .find(|t| !matches!(t.state, State::Done | State::Failed))
                .map_or(start_ns, |t| t.t_ns);
            (self.timeline.end_ns - still_since) as f64 / 1e9
        } else {
            0.0
        };
        let mut brick = self.timeline.brick(step).to_string();
        if brick.is_empty()
            && let Some(t) = place.as_ref().and_then(|p| p.target)
        {
            brick = self.spec.bricks[t].name.clone();
        }
        StepEvidence {
            step,
            brick,
            end,
            attempts,
            start_ns,
            end_ns,
            grasps,
            carry,
            place,
            knocked,
            new_loose,
            idle_s,
            frames: self.seen.frames_between(start_ns, end_ns),
        }
    }

    fn grasp(&self, step: usize, attempt: u32) -> Option<Grasp> {
        let phase = self.timeline.phase(step, State::Grasp, Some(attempt))?;
        let tcp = self.signals.at(phase.start_ns)?.tcp;
        let closed_m = self
            .signals
            .between(phase.start_ns, phase.end_ns)
            .iter()
            .map(|s| s.opening_m)
            .fold(f64::INFINITY, f64::min);
        let closed_m = if closed_m.is_finite() {
            closed_m
        } else {
            self.signals.at(phase.end_ns)?.opening_m
        };
        // The brick as seen before the descent.
        let descent = self
            .timeline
            .phase(step, State::DescendToGrasp, Some(attempt))
            .map_or(phase.start_ns, |p| p.start_ns);
        // From the step's first PERCEIVE (the run's start for the first step): a later attempt's
        // own view is taken with the gripper hovering over the brick.
        let from = self
            .timeline
            .phase(step, State::Perceive, Some(1))
            .map_or(descent, |p| p.start_ns)
            .min(if step == 0 {
                self.signals.start_ns()
            } else {
                i64::MAX
            });
        let resting = self
            .seen
            .resting_between(from, descent, self.catalog, MIN_SHARE);
        let p = tcp.translation.vector;
        let pitch = self.catalog.stud_pitch_m;
        let outline = |b: &SeenBrick| {
            self.catalog.get(&b.brick_type).map_or(f64::INFINITY, |t| {
                realized::distance_to_footprint(&p, &b.base_pose, t.studs, pitch)
            })
        };
        let clearance_m = resting.iter().map(outline).reduce(f64::min);
        let brick = resting
            .into_iter()
            .filter(|b| (b.base_pose.translation.vector - p).xy().norm() <= GRASP_RADIUS_M)
            // Fingers closing at a brick's height: not on the brick a layer below or above.
            .filter(|b| (b.base_pose.translation.z - p.z).abs() < self.catalog.layer_height_m / 2.0)
            .min_by(|a, b| {
                let d = |x: &SeenBrick| (x.base_pose.translation.vector - p).xy().norm();
                d(a).total_cmp(&d(b))
            });
        let closing = tcp.rotation * Vector3::y();
        let (offset_m, height_m) = match &brick {
            Some(b) => {
                let d = p - b.base_pose.translation.vector;
                (Some(d.dot(&closing)), Some(d.z))
            }
            None => (None, None),
        };
        Some(Grasp {
            attempt,
            t_ns: phase.start_ns,
            tcp,
            closed_m,
            empty: closed_m < self.settings.empty_grasp_m,
            brick,
            offset_m,
            height_m,
            clearance_m,
        })
    }

    fn carry(&self, step: usize, attempt: u32) -> Option<Carry> {
        let lift = self.timeline.phase(step, State::Lift, Some(attempt))?;
        let end = self
            .timeline
            .phase(step, State::Release, Some(attempt))
            .map_or_else(
                || {
                    self.timeline
                        .phase(step, State::Preplace, Some(attempt))
                        .map_or(lift.end_ns, |p| p.end_ns)
                },
                |p| p.start_ns,
            );
        let settled = self.signals.at(lift.start_ns)?.opening_m;
        let during = self.signals.between(lift.start_ns, end);
        let narrowest = during.iter().map(|s| s.opening_m).fold(settled, f64::min);
        let lost = during
            .iter()
            .any(|s| s.opening_m < self.settings.empty_grasp_m);
        let held = self.seen.held_between(lift.start_ns, end);
        let in_tcp: Vec<Isometry3<f64>> = held
            .iter()
            .filter(|o| !o.partial)
            .filter_map(|o| Some(self.signals.at(o.t_ns)?.tcp.inverse() * o.base_pose))
            .collect();
        let order = held
            .first()
            .and_then(|o| self.catalog.get(&o.brick_type))
            .map_or(1, |t| yaw_symmetry_order(t.studs));
        let (drift_m, turn_deg) = drift(&in_tcp, order);
        let held_tilt_deg = crate::perception::detection::median(
            in_tcp
                .iter()
                .map(|p| {
                    (p.rotation * Vector3::z())
                        .z
                        .abs()
                        .clamp(0.0, 1.0)
                        .acos()
                        .to_degrees()
                })
                .collect(),
        );
        Some(Carry {
            narrowing_m: (settled - narrowest).max(0.0),
            lost,
            drift_m,
            turn_deg,
            held_tilt_deg,
            held_views: in_tcp.len(),
        })
    }

    /// The placement of `step`: in the assembly, the brick new in `state` (not in `before`)
    /// nearest the release point; elsewhere (a staging move), the brick seen nearest it.
    fn place(
        &self,
        step: usize,
        grasp: Option<&Grasp>,
        state: &[Brick],
        before: &[Brick],
    ) -> Option<Place> {
        let release = self.timeline.phase(step, State::Release, None)?;
        let tcp = self.signals.at(release.start_ns)?.tcp;
        let plate_from_base = self.base_from_plate.inverse();
        let at = plate_from_base * tcp;
        let probe = Brick {
            name: String::new(),
            color: String::new(),
            brick_type: String::new(),
            pose: at,
        };
        let in_assembly = realized::in_assembly_area(&probe, self.spec);
        let (from, to) = self.after_step(step)?;
        let realized: Vec<Brick> = if in_assembly {
            state.to_vec()
        } else {
            self.realized_between(from, to)
                .into_iter()
                .map(|(b, _)| b)
                .collect()
        };
        let carried = grasp.and_then(|g| g.brick.as_ref());
        let near = |b: &Brick| {
            (b.pose.translation.vector - at.translation.vector)
                .xy()
                .norm()
        };
        let placed = realized
            .iter()
            .filter(|b| !in_assembly || !before.iter().any(|o| o.name == b.name))
            .filter(|b| near(b) <= PLACE_RADIUS_M)
            .filter(|b| carried.is_none_or(|c| c.color == b.color))
            .min_by(|a, b| near(a).total_cmp(&near(b)))
            .cloned();
        // Tilt and seat gap only from a view: a placement carried from the grasp by the arm's
        // motion says where the brick went, not how it came to rest.
        let geometry = placed
            .as_ref()
            .filter(|b| !b.name.starts_with(RELEASED))
            .and_then(|b| BrickGeometry::of(b, self.catalog));
        let (mut target, mut error) = (None, None);
        if in_assembly && let Some(b) = &placed {
            let targets = realized::targets(self.spec);
            let pairs =
                realized::match_to_targets(&realized, &targets, self.catalog, self.settings);
            let index = realized.iter().position(|x| x.name == b.name);
            target = pairs.iter().position(|p| p.is_some() && *p == index);
            error = target.and_then(|t| realized::error(b, &targets[t], self.catalog));
        }
        Some(Place {
            t_ns: release.start_ns,
            in_assembly,
            tilt_deg: geometry.map(|g| g.tilt_deg),
            seat_gap_m: geometry.map(|g| g.seat_gap_m(self.catalog.layer_height_m)),
            brick: placed,
            target,
            error,
        })
    }

    /// The bricks off the main structure in `after` that were not off it in `before`.
    fn new_loose(&self, before: &[Brick], after: &[Brick]) -> Vec<String> {
        let main_before = realized::main_structure(before, self.spec, self.catalog);
        let main_after = realized::main_structure(after, self.spec, self.catalog);
        let loose_before: Vec<&Brick> = before
            .iter()
            .zip(&main_before)
            .filter(|(_, m)| !**m)
            .map(|(b, _)| b)
            .collect();
        after
            .iter()
            .zip(&main_after)
            .filter(|(_, m)| !**m)
            .filter(|(a, _)| {
                !loose_before.iter().any(|b| {
                    (a.pose.translation.vector - b.pose.translation.vector).norm()
                        <= self.settings.knocked_m
                })
            })
            .map(|(a, _)| a.name.clone())
            .collect()
    }
}

/// Whether two bricks have one footprint class.
fn same_class(a: &Brick, b: &Brick, catalog: &Catalog) -> bool {
    let class = |x: &Brick| BrickGeometry::of(x, catalog).map(|g| g.class);
    class(a).is_some() && class(a) == class(b)
}

/// Drift (m) and turn (degrees) of a held brick's pose relative to the TCP: the median of the
/// last three views against the median of the first three.
fn drift(in_tcp: &[Isometry3<f64>], order: u32) -> (Option<f64>, Option<f64>) {
    if in_tcp.len() < 2 {
        return (None, None);
    }
    let k = (in_tcp.len() / 2).clamp(1, 3);
    let fuse = |s: &[Isometry3<f64>]| crate::perception::track::fuse_poses(s.iter(), order);
    let (Some(a), Some(b)) = (fuse(&in_tcp[..k]), fuse(&in_tcp[in_tcp.len() - k..])) else {
        return (None, None);
    };
    let turn =
        crate::perception::detection::symmetric_angle(&a.pose.rotation, &b.pose.rotation, order);
    (
        Some((a.pose.translation.vector - b.pose.translation.vector).norm()),
        Some(turn.to_degrees()),
    )
}
