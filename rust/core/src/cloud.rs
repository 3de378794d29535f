//! Point-cloud processing: cropping and deterministic voxelization (docs/ALGORITHMS.md §2).

use crate::error::{GeomError, Result};
use crate::validate;

/// An axis-aligned workspace box, metres; bounds inclusive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

impl Workspace {
    /// The whole space.
    pub const UNBOUNDED: Workspace = Workspace {
        lo: [f64::NEG_INFINITY; 3],
        hi: [f64::INFINITY; 3],
    };
}

/// Mask of the points kept by table removal and the workspace box:
/// `z ≥ table_z + min_height_m` and inside `workspace`.
pub fn crop_mask(
    points: &[[f32; 3]],
    table_z: f64,
    min_height_m: f64,
    workspace: &Workspace,
) -> Result<Vec<bool>> {
    validate::points("points", points, 0)?;
    validate::finite("table_z", table_z)?;
    validate::finite("min_height", min_height_m)?;
    for d in 0..3 {
        if workspace.lo[d].is_nan() || workspace.hi[d].is_nan() || workspace.lo[d] > workspace.hi[d]
        {
            return Err(GeomError::invalid(
                "workspace",
                format!(
                    "axis {d}: lower bound {} above upper bound {}",
                    workspace.lo[d], workspace.hi[d]
                ),
            ));
        }
    }
    let z_min = table_z + min_height_m;
    Ok(points
        .iter()
        .map(|p| {
            let q = [p[0] as f64, p[1] as f64, p[2] as f64];
            q[2] >= z_min && (0..3).all(|d| q[d] >= workspace.lo[d] && q[d] <= workspace.hi[d])
        })
        .collect())
}

/// A voxelized cloud: one centroid per occupied voxel and the OR of the view bits of its points.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Voxelized {
    pub points: Vec<[f32; 3]>,
    pub view_mask: Vec<u8>,
}

/// Merges points sharing a voxel of edge `voxel_size_m` into their centroid. Output order is the
/// lexicographic order of voxel keys, so the result is independent of the input order up to
/// floating-point summation order (sums are in input order).
pub fn voxelize(points: &[[f32; 3]], view_mask: &[u8], voxel_size_m: f64) -> Result<Voxelized> {
    validate::points("points", points, 0)?;
    validate::positive("voxel_size", voxel_size_m)?;
    validate::per_point("view_mask", view_mask.len(), points.len())?;
    let mut keyed: Vec<([i64; 3], usize)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let k = [0, 1, 2].map(|d| (p[d] as f64 / voxel_size_m).floor() as i64);
            (k, i)
        })
        .collect();
    keyed.sort_unstable();
    let mut out = Voxelized::default();
    let mut start = 0;
    while start < keyed.len() {
        let key = keyed[start].0;
        let mut end = start;
        let mut sum = [0.0f64; 3];
        let mut mask = 0u8;
        while end < keyed.len() && keyed[end].0 == key {
            let i = keyed[end].1;
            for (s, &c) in sum.iter_mut().zip(points[i].iter()) {
                *s += c as f64;
            }
            mask |= view_mask[i];
            end += 1;
        }
        let n = (end - start) as f64;
        out.points.push([
            (sum[0] / n) as f32,
            (sum[1] / n) as f32,
            (sum[2] / n) as f32,
        ]);
        out.view_mask.push(mask);
        start = end;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voxel_centroids_and_masks() {
        let pts = [
            [0.001, 0.001, 0.001],
            [0.003, 0.001, 0.001],
            [0.0015, 0.0005, 0.0005],
            [-0.001, 0.0, 0.0],
        ];
        let masks = [1, 1, 2, 1];
        let v = voxelize(&pts, &masks, 0.002).unwrap();
        assert_eq!(v.points.len(), 3);
        // Lexicographic key order: (-1,0,0), (0,0,0), (1,0,0).
        assert!((v.points[0][0] + 0.001).abs() < 1e-7);
        assert!((v.points[1][0] - 0.00125).abs() < 1e-7);
        assert_eq!(v.view_mask, vec![1, 3, 1]);
    }

    #[test]
    fn crop_removes_the_table() {
        let pts = [
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0019],
            [0.0, 0.0, 0.002],
            [0.5, 0.0, 0.1],
        ];
        let ws = Workspace {
            lo: [-0.3, -0.3, -1.0],
            hi: [0.3, 0.3, 1.0],
        };
        assert_eq!(
            crop_mask(&pts, 0.0, 0.002, &ws).unwrap(),
            vec![false, false, true, false]
        );
    }

    #[test]
    fn nan_points_are_rejected() {
        let pts = [[0.0, f32::NAN, 0.0]];
        let err = voxelize(&pts, &[1], 0.002).unwrap_err();
        assert_eq!(err.argument(), "points");
    }
}
