//! Sample draw, neighbourhood filter and local reference frames of grasp samples
//! (docs/ALGORITHMS.md §3 steps 1–3).

use crate::kdtree::KdTree;
use crate::normals::arg_extreme;
use crate::rng;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rayon::prelude::*;

/// A sample's local frame: outward surface normal ν, binormal b = a × ν and curvature axis a
/// (the direction of least normal variation), all unit vectors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    pub sample: Vector3<f64>,
    pub normal: Vector3<f64>,
    pub binormal: Vector3<f64>,
    pub axis: Vector3<f64>,
}

/// The first `min(n_samples, n_points)` point indices in the seeded hash order.
pub fn draw_samples(n_points: usize, n_samples: usize, seed: u64) -> Vec<usize> {
    let mut keyed: Vec<(u64, usize)> = (0..n_points)
        .map(|i| (rng::mix(seed, rng::STREAM_SAMPLES, i as u64), i))
        .collect();
    let take = n_samples.min(n_points);
    if take < n_points && take > 0 {
        keyed.select_nth_unstable(take - 1);
    }
    keyed.truncate(take);
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Keeps the samples with more than `min_neighbours` other points within `radius_m`.
pub fn filter_samples(
    tree: &KdTree,
    samples: &[usize],
    min_neighbours: usize,
    radius_m: f64,
) -> Vec<usize> {
    samples
        .iter()
        .copied()
        .filter(|&i| {
            tree.count_within_radius(tree.point(i), radius_m)
                .saturating_sub(1)
                > min_neighbours
        })
        .collect()
}

/// Flips `v` so that its component of largest magnitude is positive (first on ties).
fn canonical_sign(v: Vector3<f64>) -> Vector3<f64> {
    let mut best = 0;
    for i in 1..3 {
        if v[i].abs() > v[best].abs() {
            best = i;
        }
    }
    if v[best] < 0.0 {
        -v
    } else {
        v
    }
}

/// The local frame at point `i` from the normals within `radius_m`; `None` if not finite.
pub fn local_frame(
    tree: &KdTree,
    normals: &[[f32; 3]],
    i: usize,
    radius_m: f64,
    nbrs: &mut Vec<usize>,
) -> Option<LocalFrame> {
    let s = *tree.point(i);
    tree.within_radius(&s, radius_m, nbrs);
    let mut m = Matrix3::zeros();
    let mut sum = Vector3::zeros();
    for &j in nbrs.iter() {
        let n = Vector3::new(
            normals[j][0] as f64,
            normals[j][1] as f64,
            normals[j][2] as f64,
        );
        m += n * n.transpose();
        sum += n;
    }
    let eig = SymmetricEigen::new(m);
    let (largest, smallest) = (
        arg_extreme(&eig.eigenvalues, true),
        arg_extreme(&eig.eigenvalues, false),
    );
    if largest == smallest {
        // All eigenvalues equal: no preferred normal or axis.
        return None;
    }
    let mut normal = eig.eigenvectors.column(largest).into_owned();
    if normal.dot(&sum) < 0.0 {
        normal = -normal;
    }
    let axis = canonical_sign(eig.eigenvectors.column(smallest).into_owned());
    let binormal = axis.cross(&normal);
    let frame = LocalFrame {
        sample: Vector3::from(s),
        normal,
        binormal,
        axis,
    };
    let finite = [normal, binormal, axis]
        .iter()
        .all(|v| v.iter().all(|c| c.is_finite()));
    finite.then_some(frame)
}

/// Local frames of many samples, in parallel, in sample order.
pub fn local_frames(
    tree: &KdTree,
    normals: &[[f32; 3]],
    samples: &[usize],
    radius_m: f64,
) -> Vec<Option<LocalFrame>> {
    samples
        .par_iter()
        .map_init(Vec::new, |nbrs, &i| {
            local_frame(tree, normals, i, radius_m, nbrs)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draw_is_a_prefix_of_a_fixed_permutation() {
        let all = draw_samples(500, 500, 3);
        let some = draw_samples(500, 40, 3);
        assert_eq!(&all[..40], &some[..]);
        let mut sorted = all.clone();
        sorted.sort();
        assert_eq!(sorted, (0..500).collect::<Vec<_>>());
        assert_ne!(draw_samples(500, 40, 4), some);
    }

    #[test]
    fn cylinder_frame_axis_is_the_cylinder_axis() {
        let mut pts = Vec::new();
        let mut normals = Vec::new();
        for i in 0..64 {
            let a = i as f64 / 64.0 * std::f64::consts::TAU;
            for j in 0..20 {
                pts.push([
                    (0.03 * a.cos()) as f32,
                    (0.03 * a.sin()) as f32,
                    j as f32 * 0.002,
                ]);
                normals.push([a.cos() as f32, a.sin() as f32, 0.0]);
            }
        }
        let tree = KdTree::from_f32(&pts);
        let mut nbrs = Vec::new();
        let f = local_frame(&tree, &normals, 10, 0.01, &mut nbrs).unwrap();
        assert!((f.axis - Vector3::z()).norm() < 1e-6);
        assert!((f.normal - Vector3::new(1.0, 0.0, 0.0)).norm() < 0.05);
        assert!((f.normal.cross(&f.binormal) - f.axis).norm() < 1e-9);
    }
}
