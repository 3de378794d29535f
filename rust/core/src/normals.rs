//! Surface normals by PCA over the k nearest neighbours, oriented toward a camera that saw the
//! point (docs/ALGORITHMS.md §2).

use crate::eigen;
use crate::error::{GeomError, Result};
use crate::kdtree::{dist2, KdTree};
use crate::validate;
use nalgebra::Vector3;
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
    let order = tree.tree_order();
    let mut tree_pos = vec![0usize; points.len()];
    for (pos, &i) in order.iter().enumerate() {
        tree_pos[i] = pos;
    }
    // Any k points bound the k-th neighbour distance of a query, and the bounded search is
    // cheap when the bound is tight: so walk from each point to its nearest neighbour not yet
    // done, and bound each query by the previous one's neighbours. Walks run within fixed chunks
    // of the tree order, in parallel. A point's neighbours, and the order in which they are
    // summed, depend on that point only, so the result is the same for any walk and any number
    // of threads.
    const CHUNK: usize = 256;
    let mut in_tree_order = vec![[0.0f32; 3]; points.len()];
    in_tree_order
        .par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(c, out)| {
            let base = c * CHUNK;
            let mut done = vec![false; out.len()];
            let mut first_open = 0;
            let mut nbrs = Vec::with_capacity(2 * k);
            let mut prev: Vec<(f64, usize)> = Vec::with_capacity(2 * k);
            let mut scratch = Vec::new();
            for _ in 0..out.len() {
                // The nearest of the previous query's neighbours still to do, else the first open.
                let next = prev
                    .iter()
                    .filter(|&&(_, j)| {
                        let pos = tree_pos[j];
                        pos >= base && pos < base + out.len() && !done[pos - base]
                    })
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|&(_, j)| tree_pos[j] - base);
                let slot = next.unwrap_or_else(|| {
                    while done[first_open] {
                        first_open += 1;
                    }
                    first_open
                });
                done[slot] = true;
                let i = order[base + slot];
                let p = tree.point(i);
                // Computed exactly as the search computes distances, so these k points qualify.
                let bound2 = if prev.is_empty() {
                    -1.0 // no bound yet: the search falls back to an exact sorted one
                } else {
                    prev.iter()
                        .map(|&(_, j)| dist2(tree.point(j), p))
                        .fold(0.0, f64::max)
                };
                tree.nearest_bounded(p, k, bound2, &mut nbrs, &mut scratch);
                let normal = pca_normal(&tree, &nbrs);
                let eye = camera_eyes[view_mask[i].trailing_zeros() as usize];
                let to_eye = [eye[0] - p[0], eye[1] - p[1], eye[2] - p[2]];
                let facing = normal[0] * to_eye[0] + normal[1] * to_eye[1] + normal[2] * to_eye[2];
                let sign = if facing < 0.0 { -1.0 } else { 1.0 };
                out[slot] = normal.map(|c| (sign * c) as f32);
                std::mem::swap(&mut prev, &mut nbrs);
            }
        });
    let mut normals = vec![[0.0f32; 3]; points.len()];
    for (&i, n) in order.iter().zip(&in_tree_order) {
        normals[i] = *n;
    }
    Ok(normals)
}

/// Eigenvector of the smallest eigenvalue of the neighbourhood covariance `Σ (q − q̄)(q − q̄)ᵀ`.
fn pca_normal(tree: &KdTree, nbrs: &[(f64, usize)]) -> [f64; 3] {
    let n = nbrs.len() as f64;
    let mut mean = [0.0f64; 3];
    for &(_, j) in nbrs {
        let q = tree.point(j);
        for d in 0..3 {
            mean[d] += q[d];
        }
    }
    mean = mean.map(|m| m / n);
    let (mut xx, mut xy, mut xz, mut yy, mut yz, mut zz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for &(_, j) in nbrs {
        let q = tree.point(j);
        let (x, y, z) = (q[0] - mean[0], q[1] - mean[1], q[2] - mean[2]);
        xx += x * x;
        xy += x * y;
        xz += x * z;
        yy += y * y;
        yz += y * z;
        zz += z * z;
    }
    eigen::smallest_eigenvector(&[[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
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
    fn the_walk_does_not_change_any_bit() {
        // A noisy cylinder patch: each normal equals the one computed for that point alone.
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..30 {
                let a = i as f64 * 0.05 + 0.01 * ((i * 7 + j * 3) % 5) as f64;
                let z = j as f64 * 0.002 + 0.0003 * ((i * 5 + j) % 3) as f64;
                pts.push([(0.04 * a.cos()) as f32, (0.04 * a.sin()) as f32, z as f32]);
            }
        }
        let masks: Vec<u8> = (0..pts.len()).map(|i| 1 + (i % 3 == 0) as u8).collect();
        let eyes = [[0.3, 0.2, 0.3], [-0.3, 0.1, 0.3]];
        let normals = estimate_normals(&pts, &masks, &eyes, 30).unwrap();
        let tree = KdTree::from_f32(&pts);
        let (mut nbrs, mut scratch) = (Vec::new(), Vec::new());
        for (i, n) in normals.iter().enumerate() {
            let p = tree.point(i);
            tree.nearest_bounded(p, 30, f64::INFINITY, &mut nbrs, &mut scratch);
            let v = pca_normal(&tree, &nbrs);
            let eye = eyes[masks[i].trailing_zeros() as usize];
            let facing = v[0] * (eye[0] - p[0]) + v[1] * (eye[1] - p[1]) + v[2] * (eye[2] - p[2]);
            let sign = if facing < 0.0 { -1.0 } else { 1.0 };
            assert_eq!(*n, v.map(|c| (sign * c) as f32), "point {i}");
            // And it is the radial direction of the cylinder.
            let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
            let dot = (n[0] as f64 * p[0] + n[1] as f64 * p[1]) / r;
            assert!(dot.abs() > 0.99, "point {i}: {dot}");
        }
    }

    #[test]
    fn too_few_points_is_an_error() {
        assert!(estimate_normals(&[[0.0; 3], [1.0, 0.0, 0.0]], &[1, 1], &[[0.0; 3]], 30).is_err());
    }
}
