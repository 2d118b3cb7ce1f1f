//! Denavit–Hartenberg link transforms, both conventions.

use nalgebra::{Isometry3, Translation3, Vector3};

use crate::model::pose::{rot_x, rot_z};

/// One row of a DH table: link length `a`, link offset `d`, link twist `alpha`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DhRow {
    pub a_m: f64,
    pub d_m: f64,
    pub alpha_rad: f64,
}

impl DhRow {
    pub const fn new(a_m: f64, d_m: f64, alpha_rad: f64) -> Self {
        DhRow {
            a_m,
            d_m,
            alpha_rad,
        }
    }
}

/// Standard (distal) DH: `prev_from_next = Rz(θ) · Tz(d) · Tx(a) · Rx(α)`.
pub(crate) fn standard_dh(row: &DhRow, theta_rad: f64) -> Isometry3<f64> {
    let rz = rot_z(theta_rad);
    let translation = rz * Vector3::new(row.a_m, 0.0, row.d_m);
    Isometry3::from_parts(Translation3::from(translation), rz * rot_x(row.alpha_rad))
}

/// Modified (proximal, Craig) DH, the row holding `a_{i-1}`, `α_{i-1}`, `d_i`:
/// `prev_from_next = Rx(α) · Tx(a) · Rz(θ) · Tz(d)`.
pub(crate) fn modified_dh(row: &DhRow, theta_rad: f64) -> Isometry3<f64> {
    let rx = rot_x(row.alpha_rad);
    let translation = Vector3::new(row.a_m, 0.0, 0.0) + rx * Vector3::new(0.0, 0.0, row.d_m);
    Isometry3::from_parts(Translation3::from(translation), rx * rot_z(theta_rad))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn standard_dh_matches_elementary_product() {
        let row = DhRow::new(0.3, 0.2, FRAC_PI_2);
        let theta = 0.7;
        let expected = Isometry3::from_parts(Translation3::identity(), rot_z(theta))
            * Isometry3::translation(0.0, 0.0, row.d_m)
            * Isometry3::translation(row.a_m, 0.0, 0.0)
            * Isometry3::from_parts(Translation3::identity(), rot_x(row.alpha_rad));
        let got = standard_dh(&row, theta);
        assert!((got.to_homogeneous() - expected.to_homogeneous()).norm() < 1e-15);
    }

    #[test]
    fn modified_dh_matches_elementary_product() {
        let row = DhRow::new(-0.0825, 0.384, -FRAC_PI_2);
        let theta = -1.1;
        let expected = Isometry3::from_parts(Translation3::identity(), rot_x(row.alpha_rad))
            * Isometry3::translation(row.a_m, 0.0, 0.0)
            * Isometry3::from_parts(Translation3::identity(), rot_z(theta))
            * Isometry3::translation(0.0, 0.0, row.d_m);
        let got = modified_dh(&row, theta);
        assert!((got.to_homogeneous() - expected.to_homogeneous()).norm() < 1e-15);
    }
}
