//! Queries that select bricks, in the reference system's spirit: `--query "red 2x4 on
//! pick_plate"` (colour, type, region).
//!
//! This is a query over the catalog's known colours and types, not a learned open-vocabulary
//! model: a word is a palette colour, a catalog footprint or a region name, or it is an error
//! (with the nearest known word when it is a near miss). The reference system asks an
//! open-vocabulary detector for a phrase; here the per-frame detector names every brick by the
//! catalog, and a query only selects among its [`Detection`]s (or fused tracks). The detector sits
//! behind a trait so that a learned detector could be added; a query would then select its
//! detections unchanged.
//!
//! Grammar (words separated by white space, case-insensitive, in any order, each kind at most
//! once):
//! - a colour of the palette (`red`), or `any` / `all` for any colour and type;
//! - a type, written `2x4`, `4x2`, `brick_2x4` or `brick_4x2`: one footprint, so a query for
//!   either matches both names (perception names one type per footprint);
//! - a region, `assembly_plate`, `pick_plate` or `table`, optionally after `on`, `in` or `at`;
//! - `brick` or `bricks`, which say nothing.
//!
//! This module owns [`Query`], [`Region`] and [`QueryError`]; it does no I/O.

use std::collections::BTreeSet;

use super::detection::Detection;
use crate::model::Catalog;
use crate::model::yaml::closest_known;

/// Where a brick stands, as [`Detection::region`] names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Region {
    AssemblyPlate,
    PickPlate,
    Table,
}

impl Region {
    /// Every region, in the order errors list them.
    pub const ALL: [Region; 3] = [Region::AssemblyPlate, Region::PickPlate, Region::Table];

    /// The name a detection and a query write.
    pub fn as_str(self) -> &'static str {
        match self {
            Region::AssemblyPlate => "assembly_plate",
            Region::PickPlate => "pick_plate",
            Region::Table => "table",
        }
    }

    /// The region called `name`.
    pub fn from_name(name: &str) -> Option<Region> {
        Region::ALL.into_iter().find(|r| r.as_str() == name)
    }
}

/// A query's type: one footprint and the catalog type names that have it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TypeFilter {
    /// Stud counts, the smaller first (`[2, 4]` for `2x4` and `4x2`).
    pub footprint: [u32; 2],
    /// The catalog's type names of that footprint (`brick_2x4`, `brick_4x2`).
    pub type_names: BTreeSet<String>,
}

/// A parsed query; every part left out matches anything.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Query {
    /// The text it was parsed from.
    pub text: String,
    pub color: Option<String>,
    pub brick_type: Option<TypeFilter>,
    pub region: Option<Region>,
}

/// Why a query could not be read. Every message names the query.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum QueryError {
    #[error("query {query:?} is empty (write e.g. \"red 2x4 on pick_plate\")")]
    Empty { query: String },
    #[error("query {query:?}: unknown word {word:?}{}; known {known}", did_you_mean(.suggestion.as_deref()))]
    UnknownWord {
        query: String,
        word: String,
        /// The nearest known word, for a near miss.
        suggestion: Option<String>,
        /// The known colours, types and regions, written out.
        known: String,
    },
    #[error("query {query:?} names two {kind}s, {first:?} and {second:?}; write at most one")]
    Repeated {
        query: String,
        kind: &'static str,
        first: String,
        second: String,
    },
    #[error("query {query:?}: {preposition:?} needs a region after it ({regions})")]
    MissingRegion {
        query: String,
        preposition: String,
        regions: String,
    },
}

fn did_you_mean(suggestion: Option<&str>) -> String {
    suggestion.map_or_else(String::new, |s| format!(" (did you mean {s:?}?)"))
}

/// Words that introduce a region.
const PREPOSITIONS: [&str; 3] = ["on", "in", "at"];
/// Words that select any colour and type.
const WILDCARDS: [&str; 2] = ["any", "all"];
/// Words that say nothing.
const FILLERS: [&str; 2] = ["brick", "bricks"];

/// The words a catalog gives meaning to.
struct Vocabulary<'a> {
    catalog: &'a Catalog,
    /// Footprints (smaller count first) of the catalog's types.
    footprints: BTreeSet<[u32; 2]>,
}

impl<'a> Vocabulary<'a> {
    fn new(catalog: &'a Catalog) -> Vocabulary<'a> {
        Vocabulary {
            catalog,
            footprints: catalog.types().map(|t| footprint(t.studs)).collect(),
        }
    }

    fn is_color(&self, word: &str) -> bool {
        self.catalog.palette.contains_key(word)
    }

    /// The footprint a type word names: a catalog type name, or `NxM` / `brick_NxM` of a
    /// footprint the catalog has.
    fn footprint_of(&self, word: &str) -> Option<[u32; 2]> {
        if let Some(t) = self.catalog.get(word) {
            return Some(footprint(t.studs));
        }
        let (a, b) = word
            .strip_prefix("brick_")
            .unwrap_or(word)
            .split_once('x')?;
        let studs = footprint([a.parse().ok()?, b.parse().ok()?]);
        self.footprints.contains(&studs).then_some(studs)
    }

    fn type_filter(&self, studs: [u32; 2]) -> TypeFilter {
        TypeFilter {
            footprint: studs,
            type_names: self
                .catalog
                .types()
                .filter(|t| footprint(t.studs) == studs)
                .map(|t| t.name.clone())
                .collect(),
        }
    }

    fn type_words(&self) -> Vec<String> {
        self.footprints
            .iter()
            .map(|[a, b]| format!("{a}x{b}"))
            .collect()
    }

    /// Every word a query may hold, for suggestions.
    fn all_words(&self) -> Vec<String> {
        let mut words: Vec<String> = self.catalog.palette.keys().cloned().collect();
        words.extend(self.type_words());
        words.extend(self.catalog.types().map(|t| t.name.clone()));
        words.extend(Region::ALL.map(|r| r.as_str().to_string()));
        words.extend(
            PREPOSITIONS
                .iter()
                .chain(&WILDCARDS)
                .chain(&FILLERS)
                .map(|w| w.to_string()),
        );
        words
    }

    /// The known colours, types and regions, as an error lists them.
    fn known(&self) -> String {
        let colors: Vec<&str> = self.catalog.palette.keys().map(String::as_str).collect();
        format!(
            "colours: {}; types: {}; regions: {}",
            colors.join(", "),
            self.type_words().join(", "),
            region_names()
        )
    }
}

fn region_names() -> String {
    Region::ALL.map(Region::as_str).join(", ")
}

/// Stud counts with the smaller first.
fn footprint(studs: [u32; 2]) -> [u32; 2] {
    [studs[0].min(studs[1]), studs[0].max(studs[1])]
}

/// Set `slot` to `value`, or fail when the query already named one of that kind.
fn set_once<T: Clone>(
    slot: &mut Option<(T, String)>,
    value: T,
    word: &str,
    kind: &'static str,
    query: &str,
) -> Result<(), QueryError> {
    if let Some((_, first)) = slot {
        return Err(QueryError::Repeated {
            query: query.to_string(),
            kind,
            first: first.clone(),
            second: word.to_string(),
        });
    }
    *slot = Some((value, word.to_string()));
    Ok(())
}

impl Query {
    /// Read `text` against `catalog`'s palette and types.
    pub fn parse(text: &str, catalog: &Catalog) -> Result<Query, QueryError> {
        let vocabulary = Vocabulary::new(catalog);
        let words: Vec<String> = text.split_whitespace().map(str::to_lowercase).collect();
        if words.is_empty() {
            return Err(QueryError::Empty {
                query: text.to_string(),
            });
        }
        let mut color: Option<(String, String)> = None;
        let mut footprint: Option<([u32; 2], String)> = None;
        let mut region: Option<(Region, String)> = None;
        let mut words = words.iter().peekable();
        while let Some(word) = words.next() {
            let word = word.as_str();
            if PREPOSITIONS.contains(&word) {
                let place = words
                    .next_if(|w| Region::from_name(w).is_some())
                    .and_then(|w| Region::from_name(w));
                match (place, words.peek()) {
                    (Some(r), _) => set_once(&mut region, r, word, "region", text)?,
                    // A misspelt region is reported as an unknown word.
                    (None, Some(next)) if !is_known(&vocabulary, next) => {
                        return Err(unknown_word(text, next, &vocabulary));
                    }
                    (None, _) => {
                        return Err(QueryError::MissingRegion {
                            query: text.to_string(),
                            preposition: word.to_string(),
                            regions: region_names(),
                        });
                    }
                }
            } else if let Some(r) = Region::from_name(word) {
                set_once(&mut region, r, word, "region", text)?;
            } else if vocabulary.is_color(word) {
                set_once(&mut color, word.to_string(), word, "colour", text)?;
            } else if let Some(studs) = vocabulary.footprint_of(word) {
                set_once(&mut footprint, studs, word, "type", text)?;
            } else if !WILDCARDS.contains(&word) && !FILLERS.contains(&word) {
                return Err(unknown_word(text, word, &vocabulary));
            }
        }
        Ok(Query {
            text: text.to_string(),
            color: color.map(|(c, _)| c),
            brick_type: footprint.map(|(studs, _)| vocabulary.type_filter(studs)),
            region: region.map(|(r, _)| r),
        })
    }

    /// Whether the query selects `detection` (its colour, type and region).
    pub fn matches(&self, detection: &Detection) -> bool {
        self.matches_brick(&detection.color, &detection.brick_type, &detection.region)
    }

    /// Whether the query selects a brick of `color` and type `brick_type` standing in `region`.
    pub fn matches_brick(&self, color: &str, brick_type: &str, region: &str) -> bool {
        self.color.as_deref().is_none_or(|c| c == color)
            && self
                .brick_type
                .as_ref()
                .is_none_or(|t| t.type_names.contains(brick_type))
            && self.region.is_none_or(|r| r.as_str() == region)
    }
}

fn is_known(vocabulary: &Vocabulary, word: &str) -> bool {
    PREPOSITIONS.contains(&word)
        || WILDCARDS.contains(&word)
        || FILLERS.contains(&word)
        || Region::from_name(word).is_some()
        || vocabulary.is_color(word)
        || vocabulary.footprint_of(word).is_some()
}

fn unknown_word(query: &str, word: &str, vocabulary: &Vocabulary) -> QueryError {
    let words = vocabulary.all_words();
    QueryError::UnknownWord {
        query: query.to_string(),
        word: word.to_string(),
        suggestion: closest_known(word, words.iter().map(String::as_str)).map(str::to_string),
        known: vocabulary.known(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::detection::{FitQuality, GripperRelation};
    use nalgebra::Isometry3;

    fn catalog() -> &'static Catalog {
        Catalog::embedded()
    }

    fn parse(text: &str) -> Query {
        Query::parse(text, catalog()).unwrap_or_else(|e| panic!("{text}: {e}"))
    }

    fn detection(color: &str, brick_type: &str, region: &str) -> Detection {
        Detection {
            stamp_ns: 0,
            frame_index: 0,
            index: 0,
            color: color.to_string(),
            brick_type: brick_type.to_string(),
            color_delta_e: 0.0,
            color_linear: [0.0; 3],
            box_size_m: [0.064, 0.032],
            score: 1.0,
            camera_pose: Isometry3::identity(),
            base_pose: Some(Isometry3::identity()),
            tilt_deg: 0.0,
            bottom_height_m: 0.0,
            fit: FitQuality::default(),
            visible_fraction: 1.0,
            pixels: 100,
            bbox: [0, 0, 10, 10],
            gripper: GripperRelation::Free,
            partial: false,
            region: region.to_string(),
        }
    }

    fn names(filter: &Option<TypeFilter>) -> Vec<&str> {
        filter
            .as_ref()
            .map(|t| t.type_names.iter().map(String::as_str).collect())
            .unwrap_or_default()
    }

    #[test]
    fn the_reference_phrasings_parse() {
        let q = parse("red 2x4 on pick_plate");
        assert_eq!(q.color.as_deref(), Some("red"));
        assert_eq!(names(&q.brick_type), ["brick_2x4", "brick_4x2"]);
        assert_eq!(q.brick_type.as_ref().unwrap().footprint, [2, 4]);
        assert_eq!(q.region, Some(Region::PickPlate));

        let q = parse("blue 2x2");
        assert_eq!(
            (q.color.as_deref(), names(&q.brick_type), q.region),
            (Some("blue"), vec!["brick_2x2"], None)
        );
        let q = parse("green");
        assert_eq!((q.color.as_deref(), &q.brick_type), (Some("green"), &None));
        let q = parse("2x4");
        assert_eq!(
            (&q.color, names(&q.brick_type)),
            (&None, vec!["brick_2x4", "brick_4x2"])
        );
        let q = parse("any on assembly_plate");
        assert_eq!(
            (&q.color, &q.brick_type, q.region),
            (&None, &None, Some(Region::AssemblyPlate))
        );
        let q = parse("Red brick_4x2 in pick_plate");
        assert_eq!(q.color.as_deref(), Some("red"));
        assert_eq!(names(&q.brick_type), ["brick_2x4", "brick_4x2"]);
        assert_eq!(q.region, Some(Region::PickPlate));
        assert_eq!(q.text, "Red brick_4x2 in pick_plate");
        // A bare region and the filler word.
        assert_eq!(parse("yellow bricks table").region, Some(Region::Table));
    }

    #[test]
    fn a_query_for_either_orientation_of_a_footprint_matches_both_names() {
        for text in ["red 2x4", "red 4x2", "red brick_2x4", "red brick_4x2"] {
            let q = parse(text);
            assert!(
                q.matches(&detection("red", "brick_4x2", "pick_plate")),
                "{text}"
            );
            assert!(q.matches(&detection("red", "brick_2x4", "table")), "{text}");
            assert!(
                !q.matches(&detection("red", "brick_2x2", "table")),
                "{text}"
            );
            assert!(
                !q.matches(&detection("blue", "brick_4x2", "table")),
                "{text}"
            );
        }
    }

    #[test]
    fn matching_checks_colour_type_and_region() {
        let q = parse("red 2x4 on pick_plate");
        assert!(q.matches(&detection("red", "brick_4x2", "pick_plate")));
        assert!(!q.matches(&detection("red", "brick_4x2", "assembly_plate")));
        assert!(!q.matches(&detection("red", "brick_4x2", "")));
        assert!(!q.matches(&detection("red", "brick_2x3", "pick_plate")));
        assert!(!q.matches(&detection("orange", "brick_4x2", "pick_plate")));
        let any = parse("any");
        assert!(any.matches(&detection("black", "brick_1x2", "")));
        let plate = parse("any on assembly_plate");
        assert!(plate.matches(&detection("white", "brick_2x3", "assembly_plate")));
        assert!(!plate.matches(&detection("white", "brick_2x3", "table")));
    }

    #[test]
    fn a_near_miss_is_named_with_the_word_meant_and_the_known_words() {
        let e = Query::parse("rde 2x4 on pick_plate", catalog()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "query \"rde 2x4 on pick_plate\": unknown word \"rde\" (did you mean \"red\"?); \
             known colours: black, blue, green, lime, orange, red, white, yellow; \
             types: 1x2, 2x2, 2x3, 2x4; regions: assembly_plate, pick_plate, table"
        );
        let suggestion = |text: &str| match Query::parse(text, catalog()).unwrap_err() {
            QueryError::UnknownWord { suggestion, .. } => suggestion,
            other => panic!("{text}: {other}"),
        };
        assert_eq!(
            suggestion("red 2x4 on pick_plat").as_deref(),
            Some("pick_plate")
        );
        assert_eq!(
            suggestion("red 2x4 on pickplate").as_deref(),
            Some("pick_plate")
        );
        assert_eq!(suggestion("bleu").as_deref(), Some("blue"));
        assert_eq!(suggestion("red brick_2x44").as_deref(), Some("brick_2x4"));
        // A far miss has no suggestion, only the known words.
        let e = Query::parse("purple", catalog()).unwrap_err();
        assert_eq!(suggestion("purple"), None);
        assert!(
            e.to_string().starts_with(
                "query \"purple\": unknown word \"purple\"; known colours: black, blue,"
            )
        );
        // A footprint the catalog has no type of is an unknown word.
        assert!(matches!(
            Query::parse("red 3x3", catalog()).unwrap_err(),
            QueryError::UnknownWord { word, .. } if word == "3x3"
        ));
    }

    #[test]
    fn two_words_of_one_kind_and_a_dangling_preposition_are_errors() {
        assert_eq!(
            Query::parse("red blue", catalog()).unwrap_err().to_string(),
            "query \"red blue\" names two colours, \"red\" and \"blue\"; write at most one"
        );
        assert!(matches!(
            Query::parse("2x4 4x2", catalog()).unwrap_err(),
            QueryError::Repeated { kind: "type", .. }
        ));
        assert!(matches!(
            Query::parse("on pick_plate table", catalog()).unwrap_err(),
            QueryError::Repeated { kind: "region", .. }
        ));
        assert_eq!(
            Query::parse("red on", catalog()).unwrap_err().to_string(),
            "query \"red on\": \"on\" needs a region after it (assembly_plate, pick_plate, table)"
        );
        assert!(matches!(
            Query::parse("red on 2x4", catalog()).unwrap_err(),
            QueryError::MissingRegion { .. }
        ));
        assert_eq!(
            Query::parse("  ", catalog()).unwrap_err().to_string(),
            "query \"  \" is empty (write e.g. \"red 2x4 on pick_plate\")"
        );
    }

    #[test]
    fn a_new_catalog_type_is_a_query_word_without_code() {
        let text = crate::model::catalog::EMBEDDED_CATALOG_YAML.replace(
            "types:\n",
            "types:\n  brick_2x6:\n    studs: [2, 6]\n    height_m: 0.0192\n    mass_kg: 0.03\n    colors: [red]\n",
        );
        let catalog = Catalog::from_yaml(&text).unwrap();
        let q = Query::parse("red 6x2", &catalog).unwrap();
        assert_eq!(names(&q.brick_type), ["brick_2x6"]);
        assert!(Query::parse("red 6x2", Catalog::embedded()).is_err());
    }
}
