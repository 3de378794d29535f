//! Surface normals by PCA over the k nearest neighbours, oriented toward a camera that saw the
//! point (docs/ALGORITHMS.md §2).

use crate::error::{GeomError, Result};
use crate::kdtree::KdTree;
use crate::validate;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rayon::prelude::*;

/// Index of the smallest (or largest) eigenvalue, first index on ties.
pub(crate) fn arg_extreme(values: &Vector3<f64>, largest: bool) -> usize {
    let mut best = 0;
    for i in 1..3 {
        let better = if largest {
            values[i] > values[best]
        } else {
            values[i] < values[best]
        };
        if better {
            best = i;
        }
    }
    best
}

/// Normals of `points` (k nearest, point included), flipped to face the eye of the lowest view in
/// each point's `view_mask`. `camera_eyes[v]` is the eye of view v.
pub fn estimate_normals(
    points: &[[f32; 3]],
    view_mask: &[u8],
    camera_eyes: &[[f64; 3]],
    k: usize,
) -> Result<Vec<[f32; 3]>> {
    validate::points("points", points, 3)?;
    validate::per_point("view_mask", view_mask.len(), points.len())?;
    if k < 3 {
        return Err(GeomError::invalid(
            "k",
            format!("needs at least 3 neighbours, got {k}"),
        ));
    }
    if camera_eyes.iter().flatten().any(|v| !v.is_finite()) {
        return Err(GeomError::invalid(
            "camera_positions",
            "contains non-finite values",
        ));
    }
    for (i, &m) in view_mask.iter().enumerate() {
        let first = m.trailing_zeros() as usize;
        if m == 0 || first >= camera_eyes.len() {
            return Err(GeomError::invalid(
                "view_mask",
                format!(
                    "point {i} has mask {m:#010b} but {} camera(s) were given",
                    camera_eyes.len()
                ),
            ));
        }
    }
    let tree = KdTree::from_f32(points);
    let normals = (0..points.len())
        .into_par_iter()
        .map_init(Vec::new, |nbrs, i| {
            let p = *tree.point(i);
            tree.nearest(&p, k, nbrs);
            let n = nbrs.len() as f64;
            let mut mean = Vector3::zeros();
            for &(_, j) in nbrs.iter() {
                mean += Vector3::from(*tree.point(j));
            }
            mean /= n;
            let mut cov = Matrix3::zeros();
            for &(_, j) in nbrs.iter() {
                let d = Vector3::from(*tree.point(j)) - mean;
                cov += d * d.transpose();
            }
            let eig = SymmetricEigen::new(cov);
            let mut normal = eig
                .eigenvectors
                .column(arg_extreme(&eig.eigenvalues, false))
                .into_owned();
            let eye = Vector3::from(camera_eyes[view_mask[i].trailing_zeros() as usize]);
            if normal.dot(&(eye - Vector3::from(p))) < 0.0 {
                normal = -normal;
            }
            [normal.x as f32, normal.y as f32, normal.z as f32]
        })
        .collect();
    Ok(normals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_normals_face_the_camera() {
        let mut pts = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                pts.push([i as f32 * 0.002, j as f32 * 0.002, 0.01]);
            }
        }
        let masks = vec![1u8; pts.len()];
        let n = estimate_normals(&pts, &masks, &[[0.0, 0.0, 1.0]], 30).unwrap();
        assert!(n.iter().all(|v| (v[2] - 1.0).abs() < 1e-5));
        let n = estimate_normals(&pts, &masks, &[[0.0, 0.0, -1.0]], 30).unwrap();
        assert!(n.iter().all(|v| (v[2] + 1.0).abs() < 1e-5));
    }

    #[test]
    fn too_few_points_is_an_error() {
        assert!(estimate_normals(&[[0.0; 3], [1.0, 0.0, 0.0]], &[1, 1], &[[0.0; 3]], 30).is_err());
    }
}
