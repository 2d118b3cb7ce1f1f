//! Target specs: the structure a run must build, read from the reference YAML (`blocks:` with
//! `name`, `type`, `color`, `pos` in metres, `rotation` in degrees) or from its newer
//! `schema_version: 1` form (`blocks[].id`, `type`, `color`, `target: {position, yaw_deg}`),
//! and snapped to the structure's own 16 mm stud lattice, to layers and to quarter turns.
//!
//! `pos` x, y is the footprint centre and z the brick bottom, in the `assembly_plate` frame.
//! The lattice origin is the structure's own: the offset (modulo one stud pitch) of footprint
//! corners that most bricks agree on. Every check names the brick and the field it failed.

use serde::Deserialize;

use super::catalog::{BrickType, Catalog};
use super::structure::{Footprint, Placement, Structure};
use super::yaml::{YamlError, parse_yaml};

/// Snapping tolerance for positions (metres).
pub const POSITION_TOLERANCE_M: f64 = 0.002;
/// Snapping tolerance for angles (degrees).
pub const ANGLE_TOLERANCE_DEG: f64 = 2.0;
/// The reference spec writes layers this far apart; accepted beside the catalog's height.
pub const REFERENCE_LAYER_STEP_M: f64 = 0.0191;
/// Coordinates beyond this are rejected before any snapping (metres).
pub const MAX_COORDINATE_M: f64 = 100.0;

/// A brick of a target spec, snapped to the lattice.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecBrick {
    pub name: String,
    pub type_name: String,
    pub color: String,
    /// Studs along the type's own x and y axes.
    pub studs: [u32; 2],
    /// Yaw about z: 0, 90, 180 or 270 degrees.
    pub yaw_deg: u32,
    pub footprint: Footprint,
    pub layer: u32,
    pub height_m: f64,
}

/// A validated target structure.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetSpec {
    /// The lattice origin (cell (0, 0)'s minimum corner) in the `assembly_plate` frame.
    pub lattice_origin_m: [f64; 2],
    pub stud_pitch_m: f64,
    pub layer_height_m: f64,
    pub bricks: Vec<SpecBrick>,
}

/// Why a target spec was rejected. Every variant names the brick (or the YAML position).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    #[error("malformed YAML: {0}")]
    Yaml(YamlError),
    /// A key the spec format does not have (named with the closest known key).
    #[error("{0}")]
    UnknownField(YamlError),
    #[error("field schema_version: version {0} is not supported (this reader knows 1)")]
    UnsupportedVersion(u32),
    #[error("field blocks: the spec lists no bricks")]
    Empty,
    #[error("brick {brick:?}: field {field}: {message}")]
    Field {
        brick: String,
        field: &'static str,
        message: String,
    },
    #[error("brick {brick:?}: field name: duplicate name")]
    DuplicateName { brick: String },
    #[error("bricks {first:?} and {second:?} overlap at cell {cell:?} (i, j, layer)")]
    Overlap {
        first: String,
        second: String,
        cell: [i32; 3],
    },
    #[error(
        "brick {brick:?}: field pos: not connected to the plate through any chain of stud connections"
    )]
    Disconnected { brick: String },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDoc {
    #[serde(default)]
    schema_version: Option<u32>,
    #[serde(default)]
    blocks: Option<Vec<RawBlock>>,
    /// A WorkBenchMark ground-truth file's loose bricks (read by synth's `--initial`): a ground
    /// truth file is also a valid spec of its target.
    #[serde(default)]
    #[allow(dead_code)]
    initial_blocks: Option<serde::de::IgnoredAny>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawId {
    Text(String),
    Number(i64),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBlock {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    id: Option<RawId>,
    #[serde(default, rename = "type")]
    type_name: Option<String>,
    #[serde(default)]
    color: Option<String>,
    #[serde(default)]
    pos: Option<Vec<f64>>,
    #[serde(default)]
    rotation: Option<Vec<f64>>,
    #[serde(default)]
    target: Option<RawTarget>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTarget {
    #[serde(default)]
    position: Option<Vec<f64>>,
    #[serde(default)]
    yaw_deg: Option<f64>,
    #[serde(default)]
    roll_deg: Option<f64>,
    #[serde(default)]
    pitch_deg: Option<f64>,
}

impl From<YamlError> for SpecError {
    fn from(e: YamlError) -> Self {
        if e.message.starts_with("unknown field") {
            SpecError::UnknownField(e)
        } else {
            SpecError::Yaml(e)
        }
    }
}

/// A block as written, before snapping: one shape for both formats.
struct Block {
    name: String,
    type_name: String,
    color: String,
    pos_m: [f64; 3],
    rpy_deg: [f64; 3],
}

/// A brick given directly on the lattice (for generators).
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeBrick {
    pub name: String,
    pub type_name: String,
    pub color: String,
    /// 0, 90, 180 or 270.
    pub yaw_deg: u32,
    /// The footprint's minimum cell.
    pub min: [i32; 2],
    pub layer: u32,
}

impl TargetSpec {
    /// A spec from bricks already on the lattice, checked like a parsed one.
    pub fn from_lattice(
        bricks: Vec<LatticeBrick>,
        lattice_origin_m: [f64; 2],
        catalog: &Catalog,
    ) -> Result<TargetSpec, SpecError> {
        if bricks.is_empty() {
            return Err(SpecError::Empty);
        }
        let mut out = Vec::with_capacity(bricks.len());
        for b in bricks {
            let block = Block {
                name: b.name.clone(),
                type_name: b.type_name.clone(),
                color: b.color.clone(),
                pos_m: [0.0; 3],
                rpy_deg: [0.0, 0.0, b.yaw_deg as f64],
            };
            let brick_type = check_type_and_color(&block, catalog)?;
            let yaw_deg = snap_orientation(&block)?;
            out.push(SpecBrick {
                name: b.name,
                type_name: b.type_name,
                color: b.color,
                studs: brick_type.studs,
                yaw_deg,
                footprint: Footprint {
                    min: b.min,
                    size: footprint_size(brick_type.studs, yaw_deg),
                },
                layer: b.layer,
                height_m: brick_type.height_m,
            });
        }
        check_unique_names(out.iter().map(|b| b.name.as_str()))?;
        let spec = TargetSpec {
            lattice_origin_m,
            stud_pitch_m: catalog.stud_pitch_m,
            layer_height_m: catalog.layer_height_m,
            bricks: out,
        };
        spec.check_structure()?;
        Ok(spec)
    }

    /// Read a spec in either format and validate it against `catalog`.
    pub fn from_yaml(text: &str, catalog: &Catalog) -> Result<TargetSpec, SpecError> {
        let doc: RawDoc = parse_yaml(text).map_err(SpecError::from)?;
        let version = doc.schema_version;
        if let Some(v) = version.filter(|&v| v != 1) {
            return Err(SpecError::UnsupportedVersion(v));
        }
        let raw = doc.blocks.unwrap_or_default();
        if raw.is_empty() {
            return Err(SpecError::Empty);
        }
        let blocks = raw
            .into_iter()
            .enumerate()
            .map(|(i, b)| match version {
                Some(_) => block_from_v1(i, b),
                None => block_from_reference(i, b),
            })
            .collect::<Result<Vec<_>, _>>()?;
        Self::from_blocks(blocks, catalog)
    }

    fn from_blocks(blocks: Vec<Block>, catalog: &Catalog) -> Result<TargetSpec, SpecError> {
        check_unique_names(blocks.iter().map(|b| b.name.as_str()))?;
        let pitch = catalog.stud_pitch_m;
        let mut typed = Vec::with_capacity(blocks.len());
        for block in &blocks {
            let brick_type = check_type_and_color(block, catalog)?;
            let yaw_deg = snap_orientation(block)?;
            typed.push((brick_type, yaw_deg));
        }
        let corners: Vec<[f64; 2]> = blocks
            .iter()
            .zip(&typed)
            .map(|(b, (t, yaw))| footprint_corner_m(b, footprint_size(t.studs, *yaw), pitch))
            .collect();
        let origin = [
            lattice_offset(corners.iter().map(|c| c[0]), pitch),
            lattice_offset(corners.iter().map(|c| c[1]), pitch),
        ];
        let mut bricks = Vec::with_capacity(blocks.len());
        for ((block, (brick_type, yaw_deg)), corner) in blocks.iter().zip(&typed).zip(&corners) {
            let min = snap_corner(block, *corner, origin, pitch)?;
            let layer = snap_layer(block, catalog.layer_height_m)?;
            bricks.push(SpecBrick {
                name: block.name.clone(),
                type_name: brick_type.name.clone(),
                color: block.color.clone(),
                studs: brick_type.studs,
                yaw_deg: *yaw_deg,
                footprint: Footprint {
                    min,
                    size: footprint_size(brick_type.studs, *yaw_deg),
                },
                layer,
                height_m: brick_type.height_m,
            });
        }
        let spec = TargetSpec {
            lattice_origin_m: origin,
            stud_pitch_m: pitch,
            layer_height_m: catalog.layer_height_m,
            bricks,
        };
        spec.check_structure()?;
        Ok(spec)
    }

    /// The voxel structure of the spec (bricks in spec order).
    pub fn structure(&self) -> Structure {
        Structure::new(self.placements()).expect("a validated spec has no overlap")
    }

    fn placements(&self) -> Vec<Placement> {
        self.bricks
            .iter()
            .map(|b| Placement {
                footprint: b.footprint,
                layer: b.layer,
            })
            .collect()
    }

    fn check_structure(&self) -> Result<(), SpecError> {
        let structure = Structure::new(self.placements()).map_err(|o| SpecError::Overlap {
            first: self.bricks[o.first].name.clone(),
            second: self.bricks[o.second].name.clone(),
            cell: o.cell,
        })?;
        match structure.disconnected().first() {
            Some(&i) => Err(SpecError::Disconnected {
                brick: self.bricks[i].name.clone(),
            }),
            None => Ok(()),
        }
    }

    /// A point given in half-cell units of the lattice, in metres in the plate frame.
    pub fn doubled_to_m(&self, doubled: [i64; 2]) -> [f64; 2] {
        [
            self.lattice_origin_m[0] + doubled[0] as f64 * self.stud_pitch_m / 2.0,
            self.lattice_origin_m[1] + doubled[1] as f64 * self.stud_pitch_m / 2.0,
        ]
    }

    /// Height of the bottom of `layer` in metres.
    pub fn layer_bottom_m(&self, layer: u32) -> f64 {
        layer as f64 * self.layer_height_m
    }

    /// The footprint centre (x, y) and bottom (z) of a brick, snapped, in the plate frame.
    pub fn brick_position_m(&self, brick: &SpecBrick) -> [f64; 3] {
        let [x, y] = self.doubled_to_m(brick.footprint.centre_doubled());
        [x, y, self.layer_bottom_m(brick.layer)]
    }

    /// The spec in the reference `blocks:` format (snapped values; layers at the catalog's
    /// height), in brick order.
    pub fn to_reference_yaml(&self) -> String {
        let mut out = String::from("blocks:\n");
        for b in &self.bricks {
            let [x, y, z] = self.brick_position_m(b);
            out.push_str(&format!(
                "- {{name: {:?}, type: {:?}, color: {:?}, pos: [{}, {}, {}], rotation: [0, 0, {}]}}\n",
                b.name,
                b.type_name,
                b.color,
                round_m(x),
                round_m(y),
                round_m(z),
                b.yaw_deg
            ));
        }
        out
    }
}

/// Metres rounded to 0.1 mm, written without float noise.
fn round_m(v: f64) -> f64 {
    let r = (v * 10_000.0).round() / 10_000.0;
    if r == 0.0 { 0.0 } else { r }
}

fn label(index: usize, name: Option<String>) -> String {
    name.unwrap_or_else(|| format!("block #{}", index + 1))
}

fn field_error(brick: &str, field: &'static str, message: String) -> SpecError {
    SpecError::Field {
        brick: brick.to_string(),
        field,
        message,
    }
}

fn required<T>(value: Option<T>, brick: &str, field: &'static str) -> Result<T, SpecError> {
    value.ok_or_else(|| field_error(brick, field, "missing".to_string()))
}

fn triple(values: Vec<f64>, brick: &str, field: &'static str) -> Result<[f64; 3], SpecError> {
    let arr: [f64; 3] = values.as_slice().try_into().map_err(|_| {
        field_error(
            brick,
            field,
            format!("expected 3 numbers, got {}", values.len()),
        )
    })?;
    if let Some(v) = arr.iter().find(|v| !v.is_finite()) {
        return Err(field_error(
            brick,
            field,
            format!("{v} is not a finite number"),
        ));
    }
    Ok(arr)
}

fn block_from_reference(index: usize, raw: RawBlock) -> Result<Block, SpecError> {
    let name = label(index, raw.name);
    let rotation = match raw.rotation {
        Some(r) => triple(r, &name, "rotation")?,
        None => [0.0; 3],
    };
    Ok(Block {
        type_name: required(raw.type_name, &name, "type")?,
        color: required(raw.color, &name, "color")?,
        pos_m: triple(required(raw.pos, &name, "pos")?, &name, "pos")?,
        rpy_deg: rotation,
        name,
    })
}

fn block_from_v1(index: usize, raw: RawBlock) -> Result<Block, SpecError> {
    let id = raw.id.map(|id| match id {
        RawId::Text(s) => s,
        RawId::Number(n) => n.to_string(),
    });
    let name = label(index, id.or(raw.name));
    let target = required(raw.target, &name, "target")?;
    let position = required(target.position, &name, "target.position")?;
    let rpy_deg = [
        target.roll_deg.unwrap_or(0.0),
        target.pitch_deg.unwrap_or(0.0),
        target.yaw_deg.unwrap_or(0.0),
    ];
    if let Some(v) = rpy_deg.iter().find(|v| !v.is_finite()) {
        return Err(field_error(
            &name,
            "target.yaw_deg",
            format!("{v} is not a finite number"),
        ));
    }
    Ok(Block {
        type_name: required(raw.type_name, &name, "type")?,
        color: required(raw.color, &name, "color")?,
        pos_m: triple(position, &name, "target.position")?,
        rpy_deg,
        name,
    })
}

fn check_unique_names<'a>(names: impl IntoIterator<Item = &'a str>) -> Result<(), SpecError> {
    let mut seen = std::collections::HashSet::new();
    for name in names {
        if !seen.insert(name) {
            return Err(SpecError::DuplicateName {
                brick: name.to_string(),
            });
        }
    }
    Ok(())
}

fn check_type_and_color<'c>(
    block: &Block,
    catalog: &'c Catalog,
) -> Result<&'c BrickType, SpecError> {
    let brick_type = catalog.get(&block.type_name).ok_or_else(|| {
        let known: Vec<&str> = catalog.types().map(|t| t.name.as_str()).collect();
        field_error(
            &block.name,
            "type",
            format!(
                "unknown brick type {:?} (the catalog has {})",
                block.type_name,
                known.join(", ")
            ),
        )
    })?;
    if !brick_type.allows_color(&block.color) {
        return Err(field_error(
            &block.name,
            "color",
            format!(
                "unknown colour {:?} for {} (allowed: {})",
                block.color,
                brick_type.name,
                brick_type.colors.join(", ")
            ),
        ));
    }
    Ok(brick_type)
}

/// Distance of `deg` to the nearest multiple of `step` degrees, and that multiple's index.
fn nearest_multiple(deg: f64, step: f64) -> (f64, i64) {
    let k = (deg / step).round();
    ((deg - k * step).abs(), k as i64)
}

fn snap_orientation(block: &Block) -> Result<u32, SpecError> {
    let [roll, pitch, yaw] = block.rpy_deg;
    for (axis, value) in [("roll", roll), ("pitch", pitch)] {
        if nearest_multiple(value, 360.0).0 > ANGLE_TOLERANCE_DEG {
            return Err(field_error(
                &block.name,
                "rotation",
                format!("{axis} is {value}°; bricks stand upright (roll and pitch 0)"),
            ));
        }
    }
    let (off, k) = nearest_multiple(yaw, 90.0);
    if off > ANGLE_TOLERANCE_DEG {
        return Err(field_error(
            &block.name,
            "rotation",
            format!("yaw {yaw}° is not a multiple of 90°"),
        ));
    }
    Ok((k.rem_euclid(4) * 90) as u32)
}

/// The footprint's extent in cells along the plate's x and y for a brick at `yaw_deg`.
pub fn footprint_size(studs: [u32; 2], yaw_deg: u32) -> [u32; 2] {
    if (yaw_deg / 90).is_multiple_of(2) {
        studs
    } else {
        [studs[1], studs[0]]
    }
}

fn footprint_corner_m(block: &Block, size: [u32; 2], pitch: f64) -> [f64; 2] {
    [
        block.pos_m[0] - size[0] as f64 * pitch / 2.0,
        block.pos_m[1] - size[1] as f64 * pitch / 2.0,
    ]
}

/// Circular distance between two offsets modulo `pitch`.
fn offset_distance(a: f64, b: f64, pitch: f64) -> f64 {
    let d = (a - b).rem_euclid(pitch);
    d.min(pitch - d)
}

/// The lattice offset (in `0..pitch`) that the most corner coordinates agree with.
fn lattice_offset(coords: impl Iterator<Item = f64>, pitch: f64) -> f64 {
    let residuals: Vec<f64> = coords
        .filter(|c| c.is_finite() && c.abs() <= MAX_COORDINATE_M)
        .map(|c| c.rem_euclid(pitch))
        .collect();
    let support = |r: f64| {
        residuals
            .iter()
            .filter(|&&o| offset_distance(o, r, pitch) <= POSITION_TOLERANCE_M)
            .count()
    };
    let mut best: Option<(usize, f64)> = None;
    for &r in &residuals {
        let n = support(r);
        if best.is_none_or(|(m, _)| n > m) {
            best = Some((n, r));
        }
    }
    let Some((_, anchor)) = best else { return 0.0 };
    // The mean of the agreeing residuals, taken around the anchor, as the origin.
    let agreeing: Vec<f64> = residuals
        .iter()
        .filter(|&&o| offset_distance(o, anchor, pitch) <= POSITION_TOLERANCE_M)
        .map(|&o| anchor + ((o - anchor + pitch / 2.0).rem_euclid(pitch) - pitch / 2.0))
        .collect();
    let mean = agreeing.iter().sum::<f64>() / agreeing.len() as f64;
    let snapped = (mean * 1e6).round() / 1e6;
    snapped.rem_euclid(pitch)
}

fn snap_corner(
    block: &Block,
    corner: [f64; 2],
    origin: [f64; 2],
    pitch: f64,
) -> Result<[i32; 2], SpecError> {
    let mut cell = [0i32; 2];
    for axis in 0..2 {
        let v = block.pos_m[axis];
        if v.abs() > MAX_COORDINATE_M {
            return Err(field_error(
                &block.name,
                "pos",
                format!(
                    "{} = {v} m is beyond ±{MAX_COORDINATE_M} m",
                    ["x", "y"][axis]
                ),
            ));
        }
        let steps = (corner[axis] - origin[axis]) / pitch;
        let k = steps.round();
        let off = (steps - k).abs() * pitch;
        if off > POSITION_TOLERANCE_M {
            return Err(field_error(
                &block.name,
                "pos",
                format!(
                    "{} = {v} m is {:.1} mm off the structure's 16 mm stud lattice",
                    ["x", "y"][axis],
                    off * 1000.0
                ),
            ));
        }
        cell[axis] = k as i32;
    }
    Ok(cell)
}

fn snap_layer(block: &Block, layer_height_m: f64) -> Result<u32, SpecError> {
    let z = block.pos_m[2];
    if z.abs() > MAX_COORDINATE_M {
        return Err(field_error(
            &block.name,
            "pos",
            format!("z = {z} m is beyond ±{MAX_COORDINATE_M} m"),
        ));
    }
    let candidates = [layer_height_m, REFERENCE_LAYER_STEP_M].map(|step| {
        let k = (z / step).round();
        ((z - k * step).abs(), k)
    });
    let (off, k) = candidates
        .into_iter()
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .expect("two candidates");
    if off > POSITION_TOLERANCE_M {
        return Err(field_error(
            &block.name,
            "pos",
            format!(
                "z = {z} m is {:.1} mm off the nearest layer ({layer_height_m} m per layer)",
                off * 1000.0
            ),
        ));
    }
    if k < 0.0 {
        return Err(field_error(
            &block.name,
            "pos",
            format!("z = {z} m is below the plate"),
        ));
    }
    Ok(k as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) const REFERENCE_7: &str = include_str!("../../datasets/structures/reference-7.yaml");

    fn parse(text: &str) -> Result<TargetSpec, SpecError> {
        TargetSpec::from_yaml(text, Catalog::embedded())
    }

    fn one(fields: &str) -> String {
        format!("blocks:\n- {{{fields}}}\n")
    }

    #[test]
    fn reference_7_snaps_to_an_offset_lattice() {
        let spec = parse(REFERENCE_7).unwrap();
        assert_eq!(spec.bricks.len(), 7);
        assert!((spec.lattice_origin_m[0] - 0.0).abs() < 1e-9);
        assert!((spec.lattice_origin_m[1] - 0.004).abs() < 1e-9);
        let b3 = &spec.bricks[2];
        assert_eq!(
            (b3.footprint.min, b3.footprint.size, b3.layer),
            ([-1, 6], [4, 2], 0)
        );
        let b5 = &spec.bricks[4];
        assert_eq!((b5.footprint.min, b5.layer), ([-1, 6], 1));
    }

    #[test]
    fn schema_v1_reads_the_same_structure() {
        let v1 = "schema_version: 1\nblocks:\n\
            - {id: a, type: brick_4x2, color: red, target: {position: [0.016, 0.116, 0.0], yaw_deg: 90}}\n\
            - {id: b, type: brick_2x2, color: blue, target: {position: [0.016, 0.116, 0.0192], yaw_deg: 0}}\n";
        let spec = parse(v1).unwrap();
        assert_eq!(spec.bricks[0].footprint.size, [2, 4]);
        assert_eq!(spec.bricks[0].yaw_deg, 90);
        assert_eq!(spec.bricks[1].layer, 1);
    }

    #[test]
    fn each_bad_field_is_named() {
        let cases = [
            (
                one("name: a, type: brick_3x3, color: red, pos: [0, 0, 0]"),
                "brick \"a\": field type: unknown brick type \"brick_3x3\"",
            ),
            (
                one("name: a, type: brick_2x2, color: purple, pos: [0, 0, 0]"),
                "brick \"a\": field color: unknown colour \"purple\" for brick_2x2",
            ),
            (
                one("name: a, type: brick_2x2, color: red, pos: [0, 0, 0], rotation: [0, 0, 45]"),
                "brick \"a\": field rotation: yaw 45° is not a multiple of 90°",
            ),
            (
                one("name: a, type: brick_2x2, color: red, pos: [0, 0, 0], rotation: [5, 0, 0]"),
                "brick \"a\": field rotation: roll is 5°",
            ),
            (
                one("name: a, type: brick_2x2, color: red, pos: [0, 0, 0.009]"),
                "brick \"a\": field pos: z = 0.009 m is 9.0 mm off the nearest layer",
            ),
            (
                one("name: a, type: brick_2x2, color: red, pos: [0, 0]"),
                "brick \"a\": field pos: expected 3 numbers, got 2",
            ),
            (
                one("type: brick_2x2, color: red"),
                "brick \"block #1\": field pos: missing",
            ),
        ];
        for (text, want) in cases {
            let err = parse(&text).unwrap_err().to_string();
            assert!(
                err.starts_with(want),
                "{err:?} does not start with {want:?}"
            );
        }
    }

    #[test]
    fn off_grid_brick_is_named_against_the_majority_lattice() {
        let text = "blocks:\n\
            - {name: a, type: brick_2x2, color: red, pos: [0.0, 0.0, 0.0]}\n\
            - {name: b, type: brick_2x2, color: red, pos: [0.032, 0.0, 0.0]}\n\
            - {name: c, type: brick_2x2, color: red, pos: [0.0, 0.040, 0.0]}\n";
        let err = parse(text).unwrap_err().to_string();
        assert!(
            err.starts_with("brick \"c\": field pos: y = 0.04 m is 8.0 mm off"),
            "{err}"
        );
    }

    #[test]
    fn duplicate_overlap_and_floating_are_rejected() {
        let dup = "blocks:\n\
            - {name: a, type: brick_2x2, color: red, pos: [0.0, 0.0, 0.0]}\n\
            - {name: a, type: brick_2x2, color: red, pos: [0.064, 0.0, 0.0]}\n";
        assert_eq!(
            parse(dup).unwrap_err(),
            SpecError::DuplicateName { brick: "a".into() }
        );
        let overlap = "blocks:\n\
            - {name: a, type: brick_4x2, color: red, pos: [0.0, 0.0, 0.0]}\n\
            - {name: b, type: brick_2x2, color: red, pos: [0.016, 0.0, 0.0]}\n";
        let err = parse(overlap).unwrap_err().to_string();
        assert!(err.starts_with("bricks \"a\" and \"b\" overlap"), "{err}");
        let floating = "blocks:\n\
            - {name: a, type: brick_2x2, color: red, pos: [0.0, 0.0, 0.0]}\n\
            - {name: b, type: brick_2x2, color: red, pos: [0.064, 0.0, 0.0191]}\n";
        assert_eq!(
            parse(floating).unwrap_err(),
            SpecError::Disconnected { brick: "b".into() }
        );
    }

    #[test]
    fn hanging_brick_is_connected() {
        let text = "blocks:\n\
            - {name: pillar, type: brick_2x2, color: red, pos: [0.0, 0.0, 0.0]}\n\
            - {name: beam, type: brick_4x2, color: red, pos: [0.016, 0.0, 0.0192]}\n\
            - {name: hanging, type: brick_2x2, color: red, pos: [0.032, 0.0, 0.0]}\n";
        // `hanging` stands on the plate here; move it up one layer under the beam's far end.
        parse(text).unwrap();
        let hang = "blocks:\n\
            - {name: pillar, type: brick_2x2, color: red, pos: [0.0, 0.0, 0.0]}\n\
            - {name: mid, type: brick_2x2, color: red, pos: [0.0, 0.0, 0.0192]}\n\
            - {name: beam, type: brick_4x2, color: red, pos: [0.016, 0.0, 0.0384]}\n\
            - {name: hanging, type: brick_2x2, color: red, pos: [0.032, 0.0, 0.0192]}\n";
        parse(hang).unwrap();
    }

    #[test]
    fn malformed_yaml_has_line_and_column() {
        let err = parse("blocks:\n- {name: a, pos: [0, 0\n").unwrap_err();
        match err {
            SpecError::Yaml(YamlError { line, column, .. }) => {
                assert!(line.is_some() && column.is_some(), "{err:?}");
            }
            other => panic!("expected a YAML error, got {other:?}"),
        }
    }
}
