//! The brick catalog: brick types (studs, height, mass, allowed colours, mesh) and the Duplo
//! palette, read from `datasets/catalog.yaml`. Types are data: a new type in the YAML needs no
//! code change. The repository's catalog is embedded in the binary ([`Catalog::embedded`]);
//! another can be loaded from a file ([`Catalog::from_yaml`]).

use std::collections::BTreeMap;
use std::sync::OnceLock;

use serde::Deserialize;

use super::yaml::{YamlError, parse_yaml};

/// The catalog shipped in `datasets/catalog.yaml`.
pub const EMBEDDED_CATALOG_YAML: &str = include_str!("../../datasets/catalog.yaml");

/// Largest stud count accepted along one axis of a brick type.
pub const MAX_STUDS: u32 = 64;

/// One brick type of the catalog.
#[derive(Debug, Clone, PartialEq)]
pub struct BrickType {
    /// Type name, e.g. `brick_4x2`.
    pub name: String,
    /// Studs along the brick's local x and y axes.
    pub studs: [u32; 2],
    /// Height of the body without studs.
    pub height_m: f64,
    pub mass_kg: f64,
    /// Colour names this type comes in (all in the palette).
    pub colors: Vec<String>,
    /// LDraw part file of the same footprint, if the library has one.
    pub mesh: Option<String>,
    /// Quarter turn between the LDraw part's axes and this type's axes.
    pub mesh_yaw_deg: f64,
}

impl BrickType {
    /// Whether `color` is one of the colours this type comes in.
    pub fn allows_color(&self, color: &str) -> bool {
        self.colors.iter().any(|c| c == color)
    }
}

/// Brick types by name, and the palette.
#[derive(Debug, Clone, PartialEq)]
pub struct Catalog {
    pub stud_pitch_m: f64,
    pub layer_height_m: f64,
    /// Colour name → nominal sRGB.
    pub palette: BTreeMap<String, [u8; 3]>,
    types: BTreeMap<String, BrickType>,
}

/// Why a catalog could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CatalogError {
    #[error(transparent)]
    Yaml(#[from] YamlError),
    #[error("type {type_name:?}: field {field}: {message}")]
    Invalid {
        type_name: String,
        field: &'static str,
        message: String,
    },
    #[error("field {field}: {message}")]
    InvalidTop {
        field: &'static str,
        message: String,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CatalogFile {
    stud_pitch_m: f64,
    layer_height_m: f64,
    colors: BTreeMap<String, [u8; 3]>,
    types: BTreeMap<String, TypeEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TypeEntry {
    studs: [u32; 2],
    height_m: f64,
    mass_kg: f64,
    colors: Vec<String>,
    #[serde(default)]
    mesh: Option<String>,
    #[serde(default)]
    mesh_yaw_deg: f64,
}

impl Catalog {
    /// The catalog of this repository, parsed once.
    pub fn embedded() -> &'static Catalog {
        static CATALOG: OnceLock<Catalog> = OnceLock::new();
        CATALOG.get_or_init(|| {
            Catalog::from_yaml(EMBEDDED_CATALOG_YAML)
                .expect("datasets/catalog.yaml is valid (checked by tests)")
        })
    }

    /// Parse and validate a catalog document.
    pub fn from_yaml(text: &str) -> Result<Catalog, CatalogError> {
        let file: CatalogFile = parse_yaml(text)?;
        check_positive("stud_pitch_m", file.stud_pitch_m)?;
        check_positive("layer_height_m", file.layer_height_m)?;
        let mut types = BTreeMap::new();
        for (name, entry) in file.types {
            let brick_type = validate_type(name.clone(), entry, &file.colors)?;
            types.insert(name, brick_type);
        }
        Ok(Catalog {
            stud_pitch_m: file.stud_pitch_m,
            layer_height_m: file.layer_height_m,
            palette: file.colors,
            types,
        })
    }

    /// The table `duplo-batch catalog` prints: a type a line with its studs, height, mass,
    /// mesh (the LDraw part, with its quarter turn where it has one) and colours.
    pub fn to_text(&self) -> String {
        let mut out = format!(
            "{:<12} {:>7} {:>9} {:>8}  {:<18} colours\n",
            "type", "studs", "height_m", "mass_kg", "mesh"
        );
        for t in self.types() {
            let mesh = match (&t.mesh, t.mesh_yaw_deg) {
                (None, _) => "-".to_string(),
                (Some(m), 0.0) => m.clone(),
                (Some(m), yaw) => format!("{m} (yaw {yaw})"),
            };
            out.push_str(&format!(
                "{:<12} {:>7} {:>9} {:>8}  {:<18} {}\n",
                t.name,
                format!("{}x{}", t.studs[0], t.studs[1]),
                t.height_m,
                t.mass_kg,
                mesh,
                t.colors.join(", ")
            ));
        }
        out
    }

    /// The type called `name`.
    pub fn get(&self, name: &str) -> Option<&BrickType> {
        self.types.get(name)
    }

    /// All types, by name.
    pub fn types(&self) -> impl Iterator<Item = &BrickType> {
        self.types.values()
    }
}

fn check_positive(field: &'static str, value: f64) -> Result<(), CatalogError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(CatalogError::InvalidTop {
            field,
            message: format!("must be a positive number, got {value}"),
        })
    }
}

fn validate_type(
    name: String,
    entry: TypeEntry,
    palette: &BTreeMap<String, [u8; 3]>,
) -> Result<BrickType, CatalogError> {
    let invalid = |field, message: String| CatalogError::Invalid {
        type_name: name.clone(),
        field,
        message,
    };
    if entry.studs.iter().any(|&s| s == 0 || s > MAX_STUDS) {
        return Err(invalid(
            "studs",
            format!(
                "each stud count must be 1..={MAX_STUDS}, got {:?}",
                entry.studs
            ),
        ));
    }
    if !(entry.height_m.is_finite() && entry.height_m > 0.0) {
        return Err(invalid(
            "height_m",
            format!("must be positive, got {}", entry.height_m),
        ));
    }
    if !(entry.mass_kg.is_finite() && entry.mass_kg > 0.0) {
        return Err(invalid(
            "mass_kg",
            format!("must be positive, got {}", entry.mass_kg),
        ));
    }
    if entry.colors.is_empty() {
        return Err(invalid("colors", "lists no colour".to_string()));
    }
    if let Some(unknown) = entry.colors.iter().find(|c| !palette.contains_key(*c)) {
        return Err(invalid(
            "colors",
            format!("{unknown:?} is not in the palette"),
        ));
    }
    Ok(BrickType {
        name,
        studs: entry.studs,
        height_m: entry.height_m,
        mass_kg: entry.mass_kg,
        colors: entry.colors,
        mesh: entry.mesh,
        mesh_yaw_deg: entry.mesh_yaw_deg,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_catalog_has_the_required_types() {
        let catalog = Catalog::from_yaml(EMBEDDED_CATALOG_YAML).unwrap();
        for (name, studs) in [
            ("brick_2x2", [2, 2]),
            ("brick_2x4", [2, 4]),
            ("brick_4x2", [4, 2]),
            ("brick_1x2", [1, 2]),
            ("brick_2x3", [2, 3]),
        ] {
            let t = catalog
                .get(name)
                .unwrap_or_else(|| panic!("{name} missing"));
            assert_eq!(t.studs, studs, "{name}");
            assert!((t.height_m - 0.0192).abs() < 1e-9);
            assert!(t.allows_color("red"));
        }
    }

    #[test]
    fn a_new_type_is_data_only() {
        let text = EMBEDDED_CATALOG_YAML.replace(
            "types:\n",
            "types:\n  brick_2x6:\n    studs: [2, 6]\n    height_m: 0.0192\n    mass_kg: 0.03\n    colors: [red]\n",
        );
        let catalog = Catalog::from_yaml(&text).unwrap();
        assert_eq!(catalog.get("brick_2x6").unwrap().studs, [2, 6]);
    }

    #[test]
    fn unknown_palette_colour_is_rejected() {
        let text = EMBEDDED_CATALOG_YAML.replace(
            "types:\n",
            "types:\n  brick_9x9:\n    studs: [9, 9]\n    height_m: 0.0192\n    mass_kg: 0.03\n    colors: [purple]\n",
        );
        let err = Catalog::from_yaml(&text).unwrap_err().to_string();
        assert_eq!(
            err,
            "type \"brick_9x9\": field colors: \"purple\" is not in the palette"
        );
    }
}
