//! Pinhole depth cameras (docs/ALGORITHMS.md §1). Camera frames follow OpenCV: x right, y down,
//! z forward along the optical axis.

use crate::error::{GeomError, Result};
pub use crate::pose::Pose;
use crate::validate;
use nalgebra::{Matrix3, Vector3};

/// Pinhole intrinsics in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width (columns), pixels.
    pub width: usize,
    /// Image height (rows), pixels.
    pub height: usize,
    /// Focal lengths, pixels.
    pub fx: f64,
    pub fy: f64,
    /// Principal point, pixels.
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// The paper's simulated sensor: 128×128, f = 220, centre 64.
    pub const PAPER: Intrinsics = Intrinsics {
        width: 128,
        height: 128,
        fx: 220.0,
        fy: 220.0,
        cx: 64.0,
        cy: 64.0,
    };
    /// A real structured-light sensor: 640×480, f = 568.
    pub const REAL_SENSOR: Intrinsics = Intrinsics {
        width: 640,
        height: 480,
        fx: 568.0,
        fy: 568.0,
        cx: 320.0,
        cy: 240.0,
    };

    /// Checks that the image is non-empty and the focal lengths are positive.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(GeomError::invalid(
                "intrinsics",
                format!(
                    "image size must be positive, got {}x{}",
                    self.width, self.height
                ),
            ));
        }
        if self.width.saturating_mul(self.height) > 1 << 26 {
            return Err(GeomError::invalid(
                "intrinsics",
                "image larger than 2^26 pixels",
            ));
        }
        validate::positive("intrinsics.fx", self.fx)?;
        validate::positive("intrinsics.fy", self.fy)?;
        validate::finite("intrinsics.cx", self.cx)?;
        validate::finite("intrinsics.cy", self.cy)?;
        Ok(())
    }

    /// Unnormalised ray direction through the centre of pixel (row `v`, column `u`) in the camera
    /// frame; its z is 1, so a hit at parameter t lies at depth t.
    #[inline]
    pub fn pixel_ray(&self, v: usize, u: usize) -> Vector3<f64> {
        Vector3::new(
            (u as f64 + 0.5 - self.cx) / self.fx,
            (v as f64 + 0.5 - self.cy) / self.fy,
            1.0,
        )
    }
}

/// A camera pose `T_world_camera`; its origin is the camera's eye.
pub type CameraPose = Pose;

/// Pose of a camera at `eye` looking at `target`, image "up" as close to world +z as possible.
pub fn look_at(eye: [f64; 3], target: [f64; 3]) -> Result<CameraPose> {
    let eye = Vector3::from(eye);
    let target = Vector3::from(target);
    if !(eye.iter().chain(target.iter()).all(|v| v.is_finite())) {
        return Err(GeomError::invalid("eye", "eye and target must be finite"));
    }
    let f = target - eye;
    if f.norm() < 1e-9 {
        return Err(GeomError::invalid("eye", "eye and target coincide"));
    }
    let f = f.normalize();
    let r = f.cross(&Vector3::z());
    if r.norm() < 1e-9 {
        return Err(GeomError::invalid(
            "eye",
            "line of sight is vertical: image orientation undefined",
        ));
    }
    let r = r.normalize();
    let down = f.cross(&r);
    Ok(Pose {
        rotation: Matrix3::from_columns(&[r, down, f]),
        origin: eye,
    })
}

/// Cameras on a circle around `target` at `distance` and `elevation_deg`, one per azimuth.
/// The paper's views are azimuths 0° and 180° at 45° elevation and 0.5 m.
pub fn orbit_cameras(
    target: [f64; 3],
    distance: f64,
    elevation_deg: f64,
    azimuths_deg: &[f64],
) -> Result<Vec<CameraPose>> {
    validate::positive("distance", distance)?;
    validate::finite("elevation_deg", elevation_deg)?;
    let el = elevation_deg.to_radians();
    azimuths_deg
        .iter()
        .map(|&az_deg| {
            validate::finite("azimuths_deg", az_deg)?;
            let az = az_deg.to_radians();
            let eye = [
                target[0] + distance * el.cos() * az.cos(),
                target[1] + distance * el.cos() * az.sin(),
                target[2] + distance * el.sin(),
            ];
            look_at(eye, target)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_views_are_ninety_degrees_apart_and_look_at_the_target() {
        let cams = orbit_cameras([0.0; 3], 0.5, 45.0, &[0.0, 180.0]).unwrap();
        let a = cams[0].rotation.column(2).into_owned();
        let b = cams[1].rotation.column(2).into_owned();
        assert!((a.dot(&b)).abs() < 1e-12);
        for c in &cams {
            assert!((c.origin.norm() - 0.5).abs() < 1e-12);
            let to_target = (-c.origin).normalize();
            assert!((to_target - c.rotation.column(2)).norm() < 1e-12);
            assert!((c.rotation.determinant() - 1.0).abs() < 1e-12);
            // Image "down" points downwards in the world.
            assert!(c.rotation[(2, 1)] < 0.0);
        }
    }

    #[test]
    fn vertical_look_at_is_an_error() {
        assert!(look_at([0.0, 0.0, 1.0], [0.0; 3]).is_err());
    }
}
