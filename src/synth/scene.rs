//! PLACEHOLDER until the renderer branch lands (it owns this file): the constants the
//! simulation needs.

pub const STUD_RADIUS_M: f64 = 0.0047;
pub const STUD_HEIGHT_M: f64 = 0.0045;
pub const PLATE_THICKNESS_M: f64 = 0.0032;
