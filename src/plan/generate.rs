//! Target structures for benchmarks and tests: random specs in the character of the reference
//! benchmark's four tiers, each kept only if the planner finds an order under the default
//! rules, and deterministic large families (staggered walls, stepped pyramids, towers joined by
//! bridges) of any size for timing the planner. Specs are laid out like the WorkBenchMark
//! tasks: on the assembly plate around (0, 0.148) m, lattice offset 4 mm in y, bricks 2x2 and
//! 4x2 in red, blue, green and yellow.

use rand::seq::IndexedRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::model::{Catalog, Footprint, LatticeBrick, SpecError, TargetSpec};

use super::{PlanConfig, Rule, plan};

/// The WorkBenchMark tasks' lattice origin on the assembly plate.
pub const BENCHMARK_LATTICE_ORIGIN_M: [f64; 2] = [0.0, 0.004];
/// Colours of the benchmark's bricks.
pub const BENCHMARK_COLORS: [&str; 4] = ["red", "blue", "green", "yellow"];
/// Draws tried per structure before giving up.
const MAX_DRAWS: usize = 20_000;

/// A family of large structures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// A running-bond wall of 4x2 bricks, two studs thick, 2x2 bricks closing every other course.
    Wall,
    /// Parallel rows of 4x2 bricks with one-stud gaps, each layer shifted and narrower.
    Pyramid,
    /// Towers of 2x2 bricks joined by 4x2 bridges every third layer.
    Tower,
}

impl Family {
    pub fn name(self) -> &'static str {
        match self {
            Family::Wall => "wall",
            Family::Pyramid => "pyramid",
            Family::Tower => "tower",
        }
    }
}

/// Why structures could not be made.
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    #[error("tier {0} does not exist (tiers are 1 to 4)")]
    UnknownTier(u32),
    #[error("tier {tier}: no new feasible structure in {draws} draws (made {made})")]
    Exhausted {
        tier: u32,
        draws: usize,
        made: usize,
    },
    #[error("the catalog lacks {0}, which the generator uses")]
    MissingType(&'static str),
    #[error("a generated structure is invalid: {0}")]
    Spec(#[from] SpecError),
}

/// One brick of a draft: type, yaw, footprint, layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
struct Piece {
    long: bool,
    yaw: u32,
    min: [i32; 2],
    layer: u32,
}

impl Piece {
    fn size(&self) -> [u32; 2] {
        match (self.long, self.yaw % 180) {
            (false, _) => [2, 2],
            (true, 0) => [4, 2],
            (true, _) => [2, 4],
        }
    }

    fn footprint(&self) -> Footprint {
        Footprint {
            min: self.min,
            size: self.size(),
        }
    }
}

fn check_catalog(catalog: &Catalog) -> Result<(), GenerateError> {
    for t in ["brick_2x2", "brick_4x2"] {
        if catalog.get(t).is_none() {
            return Err(GenerateError::MissingType(t));
        }
    }
    Ok(())
}

fn to_spec(
    pieces: &[Piece],
    colors: &[&str],
    catalog: &Catalog,
) -> Result<TargetSpec, GenerateError> {
    let bricks = pieces
        .iter()
        .zip(colors.iter().cycle())
        .enumerate()
        .map(|(i, (p, color))| {
            let (type_name, label) = if p.long {
                ("brick_4x2", "4x2")
            } else {
                ("brick_2x2", "2x2")
            };
            LatticeBrick {
                name: format!("{label}_brick_{}", i + 1),
                type_name: type_name.to_string(),
                color: color.to_string(),
                yaw_deg: p.yaw,
                min: p.min,
                layer: p.layer,
            }
        })
        .collect();
    Ok(TargetSpec::from_lattice(
        bricks,
        BENCHMARK_LATTICE_ORIGIN_M,
        catalog,
    )?)
}

/// What a tier draws: brick counts, the region of the plate, and what a structure must show.
struct TierRule {
    bricks: std::ops::RangeInclusive<usize>,
    /// Cells for footprint minimum corners: x range, y range.
    region: ([i32; 2], [i32; 2]),
    max_layer: u32,
    /// Chance that a brick is dropped onto an existing one.
    stack: f64,
}

fn tier_rule(tier: u32) -> Result<TierRule, GenerateError> {
    Ok(match tier {
        1 => TierRule {
            bricks: 2..=2,
            region: ([-2, 0], [7, 9]),
            max_layer: 1,
            stack: 1.0,
        },
        2 => TierRule {
            bricks: 3..=3,
            region: ([-3, 1], [6, 10]),
            max_layer: 2,
            stack: 0.7,
        },
        3 => TierRule {
            bricks: 4..=7,
            region: ([-5, 3], [4, 11]),
            max_layer: 3,
            stack: 0.55,
        },
        4 => TierRule {
            bricks: 6..=12,
            region: ([-5, 3], [4, 11]),
            max_layer: 4,
            stack: 0.6,
        },
        t => return Err(GenerateError::UnknownTier(t)),
    })
}

/// The layer a footprint lands on when lowered onto the draft.
fn drop_layer(pieces: &[Piece], fp: &Footprint) -> u32 {
    pieces
        .iter()
        .filter(|p| p.footprint().overlaps(fp))
        .map(|p| p.layer + 1)
        .max()
        .unwrap_or(0)
}

fn draw_piece(rng: &mut ChaCha8Rng, rule: &TierRule, pieces: &[Piece]) -> Option<Piece> {
    let long = rng.random_bool(0.5);
    let yaw = *[0u32, 90].choose(rng).expect("non-empty");
    let mut piece = Piece {
        long,
        yaw,
        min: [0, 0],
        layer: 0,
    };
    let size = piece.size();
    piece.min = match pieces.choose(rng) {
        Some(base) if rng.random_bool(rule.stack) => {
            let b = base.footprint();
            [
                rng.random_range(b.min[0] - size[0] as i32 + 1..b.end()[0]),
                rng.random_range(b.min[1] - size[1] as i32 + 1..b.end()[1]),
            ]
        }
        _ => {
            let ([x0, x1], [y0, y1]) = rule.region;
            [rng.random_range(x0..=x1), rng.random_range(y0..=y1)]
        }
    };
    piece.layer = drop_layer(pieces, &piece.footprint());
    (piece.layer <= rule.max_layer).then_some(piece)
}

fn draw_draft(rng: &mut ChaCha8Rng, rule: &TierRule) -> Vec<Piece> {
    let n = rng.random_range(rule.bricks.clone());
    let mut pieces = Vec::with_capacity(n);
    let mut tries = 0;
    while pieces.len() < n && tries < 50 * n {
        tries += 1;
        if let Some(p) = draw_piece(rng, rule, &pieces) {
            pieces.push(p);
        }
    }
    pieces
}

/// The feature a tier-3 structure of this index must show, in turn.
fn shows_feature(pieces: &[Piece], index: usize) -> bool {
    let supports = |p: &Piece| {
        pieces
            .iter()
            .filter(|q| q.layer + 1 == p.layer && q.footprint().overlaps(&p.footprint()))
            .count()
    };
    let touching = |a: &Piece, b: &Piece| {
        let (fa, fb) = (a.footprint(), b.footprint());
        let grown = Footprint {
            min: [fa.min[0] - 1, fa.min[1] - 1],
            size: [fa.size[0] + 2, fa.size[1] + 2],
        };
        a.layer == b.layer && grown.overlaps(&fb)
    };
    let pairs = || {
        pieces
            .iter()
            .enumerate()
            .flat_map(|(i, a)| pieces[i + 1..].iter().map(move |b| (a, b)))
    };
    match index % 4 {
        0 => pieces.iter().any(|p| supports(p) >= 2),
        1 => pairs().any(|(a, b)| a.layer == 0 && touching(a, b)),
        2 => pairs().filter(|(a, b)| touching(a, b)).count() >= 2,
        _ => {
            let yaws: std::collections::BTreeSet<u32> =
                pieces.iter().filter(|p| p.long).map(|p| p.yaw).collect();
            yaws.len() == 2
        }
    }
}

/// Whether planning this structure needed more than taking the first brick each time: a
/// subassembly, a press the hull refused, or a backtrack.
fn needs_reasoning(spec: &TargetSpec) -> bool {
    let report = plan(spec, &PlanConfig::default());
    report.units > 0
        || report
            .rejections
            .iter()
            .any(|r| r.rule == Rule::Stability.number() || r.rule == Rule::DeadEnd.number())
}

fn in_character(
    tier: u32,
    pieces: &[Piece],
    index: usize,
    rule: &TierRule,
    spec: &TargetSpec,
) -> bool {
    let top = pieces.iter().map(|p| p.layer).max().unwrap_or(0);
    let sized = rule.bricks.contains(&pieces.len());
    sized
        && match tier {
            1 => top == 1,
            2 => top >= 1,
            3 => top >= 1 && shows_feature(pieces, index),
            _ => top >= 2 && (index % 3 == 2 || needs_reasoning(spec)),
        }
}

/// `count` distinct structures of `tier`, each feasible under the default rules.
pub fn tier_structures(
    tier: u32,
    count: usize,
    seed: u64,
    catalog: &Catalog,
) -> Result<Vec<TargetSpec>, GenerateError> {
    check_catalog(catalog)?;
    let rule = tier_rule(tier)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ ((tier as u64) << 32));
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let made = out.len();
        let found = (0..MAX_DRAWS).find_map(|_| {
            let pieces = draw_draft(&mut rng, &rule);
            let mut key = pieces.clone();
            key.sort();
            if seen.contains(&key) {
                return None;
            }
            let colors: Vec<&str> = pieces
                .iter()
                .map(|_| *BENCHMARK_COLORS.choose(&mut rng).expect("colours"))
                .collect();
            let spec = to_spec(&pieces, &colors, catalog).ok()?;
            let ok = plan(&spec, &PlanConfig::default()).is_feasible()
                && in_character(tier, &pieces, made, &rule, &spec);
            ok.then(|| {
                seen.insert(key);
                spec
            })
        });
        match found {
            Some(spec) => out.push(spec),
            None => {
                return Err(GenerateError::Exhausted {
                    tier,
                    draws: MAX_DRAWS,
                    made,
                });
            }
        }
    }
    Ok(out)
}

/// A structure of `family` with exactly `bricks` bricks (at least 1).
pub fn family_structure(
    family: Family,
    bricks: usize,
    catalog: &Catalog,
) -> Result<TargetSpec, GenerateError> {
    check_catalog(catalog)?;
    let bricks = bricks.max(1);
    let pieces = match family {
        Family::Wall => wall(bricks),
        Family::Pyramid => pyramid(bricks),
        Family::Tower => towers(bricks),
    };
    to_spec(&pieces, &BENCHMARK_COLORS, catalog)
}

fn long(x: i32, y: i32, layer: u32, yaw: u32) -> Piece {
    Piece {
        long: true,
        yaw,
        min: [x, y],
        layer,
    }
}

fn square(x: i32, y: i32, layer: u32) -> Piece {
    Piece {
        long: false,
        yaw: 0,
        min: [x, y],
        layer,
    }
}

/// Courses of `per_course` 4x2 bricks; odd courses shifted two studs, closed by 2x2 bricks.
fn wall(n: usize) -> Vec<Piece> {
    let per_course = ((n as f64 / 2.0).sqrt().ceil() as i32).max(1);
    let x0 = -2 * per_course;
    let mut out = Vec::with_capacity(n);
    let mut layer = 0;
    while out.len() < n {
        let mut course = Vec::new();
        if layer % 2 == 0 {
            course.extend((0..per_course).map(|k| long(x0 + 4 * k, 8, layer, 0)));
        } else {
            course.push(square(x0, 8, layer));
            course.extend((0..per_course - 1).map(|k| long(x0 + 2 + 4 * k, 8, layer, 0)));
            course.push(square(x0 + 4 * per_course - 2, 8, layer));
        }
        out.extend(course.into_iter().take(n - out.len()));
        layer += 1;
    }
    out
}

/// Rows of 4x2 bricks three studs apart; layer k is shifted one stud in y and two in x, one
/// row and one brick a row fewer.
fn pyramid(n: usize) -> Vec<Piece> {
    let side = ((n as f64 * 3.0).cbrt().ceil() as i32 + 1).max(2);
    let mut out = Vec::with_capacity(n);
    let mut layer = 0u32;
    while out.len() < n {
        let k = layer as i32;
        let (rows, per_row) = ((side - k).max(1), (side - k).max(1));
        for r in 0..rows {
            for b in 0..per_row {
                if out.len() < n {
                    out.push(long(-2 * side + 2 * k + 4 * b, 3 * r + k, layer, 0));
                }
            }
        }
        layer += 1;
    }
    out
}

/// Towers of 2x2 bricks four studs apart; every third layer, 4x2 bridges join tower pairs.
fn towers(n: usize) -> Vec<Piece> {
    let count = ((n as f64 / 4.0).sqrt().ceil() as i32).max(2);
    let mut out = Vec::with_capacity(n);
    let mut layer = 0u32;
    while out.len() < n {
        let bridge_layer = layer % 3 == 2;
        let mut course = Vec::new();
        let mut t = 0;
        while t < count {
            let x = -2 * count + 4 * t;
            if bridge_layer && t + 1 < count {
                course.push(long(x + 1, 8, layer, 0));
                t += 2;
            } else {
                course.push(square(x, 8, layer));
                t += 1;
            }
        }
        out.extend(course.into_iter().take(n - out.len()));
        layer += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn families_have_the_asked_size_and_are_feasible() {
        for family in [Family::Wall, Family::Pyramid, Family::Tower] {
            for n in [1, 10, 57, 100] {
                let spec = family_structure(family, n, Catalog::embedded()).unwrap();
                assert_eq!(spec.bricks.len(), n, "{family:?} {n}");
                assert!(
                    plan(&spec, &PlanConfig::default()).is_feasible(),
                    "{family:?} {n}"
                );
            }
        }
    }

    #[test]
    fn tiers_are_deterministic_distinct_and_feasible() {
        let a = tier_structures(3, 4, 7, Catalog::embedded()).unwrap();
        let b = tier_structures(3, 4, 7, Catalog::embedded()).unwrap();
        assert_eq!(a, b);
        for spec in &a {
            assert!((4..=7).contains(&spec.bricks.len()));
            assert!(plan(spec, &PlanConfig::default()).is_feasible());
        }
        let yaml: Vec<String> = a.iter().map(TargetSpec::to_reference_yaml).collect();
        let unique: std::collections::BTreeSet<&String> = yaml.iter().collect();
        assert_eq!(unique.len(), yaml.len());
    }

    #[test]
    fn unknown_tier_is_an_error() {
        assert!(matches!(
            tier_structures(5, 1, 0, Catalog::embedded()),
            Err(GenerateError::UnknownTier(5))
        ));
    }
}
