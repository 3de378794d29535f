//! Input checks shared by the public functions (and by the bindings, which must check arrays
//! before building the structures some core functions take).

use crate::error::{GeomError, Result};

/// Every coordinate finite; `min_len` points at least.
pub fn points(arg: &'static str, pts: &[[f32; 3]], min_len: usize) -> Result<()> {
    if pts.len() < min_len {
        return Err(GeomError::invalid(
            arg,
            format!("needs at least {min_len} point(s), got {}", pts.len()),
        ));
    }
    if let Some(i) = pts.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(GeomError::invalid(
            arg,
            format!("point {i} is not finite: {:?}", pts[i]),
        ));
    }
    Ok(())
}

/// A strictly positive, finite length.
pub fn positive(arg: &'static str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        return Err(GeomError::invalid(
            arg,
            format!("must be finite and > 0, got {v}"),
        ));
    }
    Ok(())
}

/// A finite number.
pub fn finite(arg: &'static str, v: f64) -> Result<()> {
    if !v.is_finite() {
        return Err(GeomError::invalid(arg, format!("must be finite, got {v}")));
    }
    Ok(())
}

/// A rigid transform: finite, rotation block orthonormal with determinant +1, last row (0,0,0,1).
pub fn rigid(arg: &'static str, t: &[[f64; 4]; 4]) -> Result<()> {
    if !t.iter().flatten().all(|v| v.is_finite()) {
        return Err(GeomError::invalid(arg, "pose contains non-finite values"));
    }
    let r = nalgebra::Matrix3::from_fn(|i, j| t[i][j]);
    let err = (r.transpose() * r - nalgebra::Matrix3::identity())
        .abs()
        .max();
    if err > 1e-4 || r.determinant() < 0.0 {
        return Err(GeomError::invalid(
            arg,
            format!("rotation block is not a proper rotation (orthonormality error {err:.2e})"),
        ));
    }
    let last = t[3];
    if last[0].abs() > 1e-9
        || last[1].abs() > 1e-9
        || last[2].abs() > 1e-9
        || (last[3] - 1.0).abs() > 1e-9
    {
        return Err(GeomError::invalid(arg, "last row must be (0, 0, 0, 1)"));
    }
    Ok(())
}

/// `values` has one entry per point.
pub fn per_point(arg: &'static str, len: usize, n_points: usize) -> Result<()> {
    if len != n_points {
        return Err(GeomError::invalid(
            arg,
            format!("has {len} entries for {n_points} points"),
        ));
    }
    Ok(())
}
