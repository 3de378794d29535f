//! Closed-form eigenvectors of symmetric 3×3 matrices (D. Eberly, "A Robust Eigensolver for 3×3
//! Symmetric Matrices", 2014): eigenvalues from the trigonometric solution of the characteristic
//! cubic, then the eigenvector of the better-separated extreme eigenvalue from cross products of
//! the rows of `A − λI`, and the rest from a 2×2 problem in its orthogonal complement. About ten
//! times cheaper than an iterative solver, and accurate to rounding wherever the eigenvector is
//! well defined.

/// Cross product.
#[inline]
fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Unit null vector of the rank-2 matrix with rows `r`: the largest cross product of two rows.
#[inline]
fn null_vector(r: &[[f64; 3]; 3]) -> Option<[f64; 3]> {
    let candidates = [
        cross(&r[0], &r[1]),
        cross(&r[0], &r[2]),
        cross(&r[1], &r[2]),
    ];
    let mut best = candidates[0];
    let mut best_n2 = dot(&best, &best);
    for c in &candidates[1..] {
        let n2 = dot(c, c);
        if n2 > best_n2 {
            best = *c;
            best_n2 = n2;
        }
    }
    if best_n2.is_nan() || best_n2 <= 0.0 {
        return None;
    }
    let inv = 1.0 / best_n2.sqrt();
    Some([best[0] * inv, best[1] * inv, best[2] * inv])
}

/// Unit eigenvector of the smallest eigenvalue of the symmetric matrix `a` (sign arbitrary; any
/// unit vector of the eigenspace when that eigenvalue is repeated; `(1, 0, 0)` for a multiple of
/// the identity, as LAPACK and nalgebra return).
pub fn smallest_eigenvector(a: &[[f64; 3]; 3]) -> [f64; 3] {
    const X: [f64; 3] = [1.0, 0.0, 0.0];
    // Scale to entries of magnitude <= 1 so that squares neither overflow nor underflow.
    let max = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(max > 0.0 && max.is_finite()) {
        return X;
    }
    let s = 1.0 / max;
    let (a00, a01, a02) = (a[0][0] * s, a[0][1] * s, a[0][2] * s);
    let (a11, a12, a22) = (a[1][1] * s, a[1][2] * s, a[2][2] * s);
    let off2 = a01 * a01 + a02 * a02 + a12 * a12;
    let q = (a00 + a11 + a22) / 3.0;
    let (b00, b11, b22) = (a00 - q, a11 - q, a22 - q);
    let p = ((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off2) / 6.0).sqrt();
    if p.is_nan() || p <= 0.0 {
        return X;
    }
    // B = (A − qI)/p has eigenvalues 2cos(θ + 2πj/3) with θ = acos(det(B)/2)/3 ∈ [0, π/3].
    let (c00, c11, c22) = (b00 / p, b11 / p, b22 / p);
    let (c01, c02, c12) = (a01 / p, a02 / p, a12 / p);
    let det = c00 * (c11 * c22 - c12 * c12) - c01 * (c01 * c22 - c12 * c02)
        + c02 * (c01 * c12 - c11 * c02);
    let half_det = (0.5 * det).clamp(-1.0, 1.0);
    let theta = half_det.acos() / 3.0;
    let rows = |lambda: f64| {
        [
            [a00 - lambda, a01, a02],
            [a01, a11 - lambda, a12],
            [a02, a12, a22 - lambda],
        ]
    };
    if half_det < 0.0 {
        // θ > π/6: the smallest eigenvalue is the better separated one; solve for it directly.
        let smallest = q + p * 2.0 * (theta + 2.0 * std::f64::consts::FRAC_PI_3).cos();
        return null_vector(&rows(smallest)).unwrap_or(X);
    }
    // The largest eigenvalue is the better separated one: its eigenvector u, then the smaller
    // eigenvector of A restricted to the plane orthogonal to u.
    let largest = q + p * 2.0 * theta.cos();
    let Some(u) = null_vector(&rows(largest)) else {
        return X;
    };
    let v1 = if u[0].abs() > u[1].abs() {
        let inv = 1.0 / (u[0] * u[0] + u[2] * u[2]).sqrt();
        [-u[2] * inv, 0.0, u[0] * inv]
    } else {
        let inv = 1.0 / (u[1] * u[1] + u[2] * u[2]).sqrt();
        [0.0, u[2] * inv, -u[1] * inv]
    };
    let v2 = cross(&u, &v1);
    let apply = |v: &[f64; 3]| {
        [
            a00 * v[0] + a01 * v[1] + a02 * v[2],
            a01 * v[0] + a11 * v[1] + a12 * v[2],
            a02 * v[0] + a12 * v[1] + a22 * v[2],
        ]
    };
    let (av1, av2) = (apply(&v1), apply(&v2));
    let (m00, m01, m11) = (dot(&v1, &av1), dot(&v1, &av2), dot(&v2, &av2));
    // (cos φ, sin φ) is the eigenvector of the larger eigenvalue of [[m00, m01], [m01, m11]].
    let phi = 0.5 * (2.0 * m01).atan2(m00 - m11);
    let (sin, cos) = phi.sin_cos();
    let w = [
        -sin * v1[0] + cos * v2[0],
        -sin * v1[1] + cos * v2[1],
        -sin * v1[2] + cos * v2[2],
    ];
    let inv = 1.0 / dot(&w, &w).sqrt();
    [w[0] * inv, w[1] * inv, w[2] * inv]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, SymmetricEigen, Vector3};
    use proptest::prelude::*;

    fn check(a: &[[f64; 3]; 3]) -> (f64, f64, f64) {
        let v = smallest_eigenvector(a);
        let m = Matrix3::from_fn(|i, j| a[i][j]);
        let eig = SymmetricEigen::new(m);
        let i = crate::normals::arg_extreme(&eig.eigenvalues, false);
        let lambda = eig.eigenvalues[i];
        let want = eig.eigenvectors.column(i).into_owned();
        let got = Vector3::from(v);
        let residual = (m * got - lambda * got).norm() / m.norm().max(1e-300);
        let mut sorted = [eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2]];
        sorted.sort_by(f64::total_cmp);
        let gap = (sorted[1] - sorted[0]) / (sorted[2] - sorted[0]).abs().max(1e-300);
        (got.dot(&want).abs(), residual, gap)
    }

    proptest! {
        #[test]
        fn matches_nalgebra_on_covariances(
            raw in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 3..40),
            squash in (0.0f64..1.0, 0.0f64..1.0, 1e-6f64..1.0),
            scale in -8i32..3,
        ) {
            // Covariances of point sets squashed along axes: planes, lines, blobs.
            let s = 10f64.powi(scale);
            let pts: Vec<Vector3<f64>> = raw
                .iter()
                .map(|&(x, y, z)| Vector3::new(x * s, y * s * squash.0, z * s * squash.1 * squash.2))
                .collect();
            let mean = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
            let c = pts.iter().fold(Matrix3::zeros(), |c, p| c + (p - mean) * (p - mean).transpose());
            let a = [0, 1, 2].map(|i| [0, 1, 2].map(|j| c[(i, j)]));
            let (dot, residual, gap) = check(&a);
            prop_assert!(residual < 1e-12, "residual {residual}");
            if gap > 1e-6 {
                prop_assert!(dot > 1.0 - 1e-9, "dot {dot}, gap {gap}");
            }
        }
    }

    #[test]
    fn degenerate_matrices() {
        let diag = |a: f64, b: f64, c: f64| [[a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, c]];
        assert_eq!(smallest_eigenvector(&diag(0.0, 0.0, 0.0)), [1.0, 0.0, 0.0]);
        assert_eq!(smallest_eigenvector(&diag(2.0, 2.0, 2.0)), [1.0, 0.0, 0.0]);
        let v = smallest_eigenvector(&diag(1.0, 1.0, 0.0));
        assert!((v[2].abs() - 1.0).abs() < 1e-15, "{v:?}");
        let v = smallest_eigenvector(&diag(3.0, 1.0, 1.0));
        assert!(v[0].abs() < 1e-15, "{v:?}");
        let v = smallest_eigenvector(&diag(1.0, 0.0, 0.0));
        assert!(v[0].abs() < 1e-15, "{v:?}");
        for a in [
            diag(1.0, 2.0, 3.0),
            diag(5.0, 1e-9, 7.0),
            diag(1e-30, 1e-28, 1e-29),
        ] {
            let (dot, residual, _) = check(&a);
            assert!(dot > 1.0 - 1e-12 && residual < 1e-14, "{a:?}");
        }
    }
}
