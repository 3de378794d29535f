//! Rigid transforms `T_a_b` (pose of frame b in frame a) as a rotation and an origin, the one
//! pose type of the core: camera poses, hand poses and mesh poses all use it.

use crate::error::Result;
use crate::validate;
use nalgebra::{Matrix3, Vector3};

/// A rigid transform: rotation (columns are frame b's axes in frame a) and origin of b in a, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub rotation: Matrix3<f64>,
    pub origin: Vector3<f64>,
}

impl Pose {
    /// From a row-major 4×4 rigid transform; `arg` names the argument in errors.
    pub fn from_matrix(arg: &'static str, t: &[[f64; 4]; 4]) -> Result<Pose> {
        validate::rigid(arg, t)?;
        Ok(Pose {
            rotation: Matrix3::from_fn(|i, j| t[i][j]),
            origin: Vector3::new(t[0][3], t[1][3], t[2][3]),
        })
    }

    /// Row-major 4×4.
    pub fn to_matrix(&self) -> [[f64; 4]; 4] {
        let (r, o) = (&self.rotation, &self.origin);
        [
            [r[(0, 0)], r[(0, 1)], r[(0, 2)], o.x],
            [r[(1, 0)], r[(1, 1)], r[(1, 2)], o.y],
            [r[(2, 0)], r[(2, 1)], r[(2, 2)], o.z],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }
}
