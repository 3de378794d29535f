//! A three-state occupancy grid (unknown / free / occupied) built by ray traversal from each
//! camera (docs/ALGORITHMS.md §4, 15-channel variant).

use crate::camera::{CameraPose, Intrinsics};
use crate::error::{GeomError, Result};
use crate::validate;
use nalgebra::Vector3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU8, Ordering};

/// Cell states.
pub const UNKNOWN: u8 = 0;
pub const FREE: u8 = 1;
pub const OCCUPIED: u8 = 2;

/// A voxel grid over an axis-aligned box.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    pub lo: [f64; 3],
    pub voxel: f64,
    pub dims: [usize; 3],
    /// States, index `(ix·ny + iy)·nz + iz`.
    pub cells: Vec<u8>,
}

impl OccupancyGrid {
    /// Index of the voxel containing world point `w`, if inside the grid.
    #[inline]
    pub fn index_of(&self, w: &Vector3<f64>) -> Option<[usize; 3]> {
        let mut ijk = [0usize; 3];
        for d in 0..3 {
            let f = ((w[d] - self.lo[d]) / self.voxel).floor();
            if !(f >= 0.0 && f < self.dims[d] as f64) {
                return None;
            }
            ijk[d] = f as usize;
        }
        Some(ijk)
    }

    #[inline]
    fn flat(&self, ijk: [usize; 3]) -> usize {
        (ijk[0] * self.dims[1] + ijk[1]) * self.dims[2] + ijk[2]
    }

    /// True for unknown cells and for everything outside the grid.
    #[inline]
    pub fn is_unknown(&self, w: &Vector3<f64>) -> bool {
        self.index_of(w)
            .is_none_or(|ijk| self.cells[self.flat(ijk)] == UNKNOWN)
    }

    /// Builds the grid: points mark occupied voxels; each pixel's ray marks the voxels it crosses
    /// before its hit (or up to `max_depth` for a miss) as free.
    #[allow(clippy::too_many_arguments)]
    pub fn from_views(
        points: &[[f32; 3]],
        depth: &[f32],
        intrinsics: &Intrinsics,
        cameras: &[CameraPose],
        lo: [f64; 3],
        hi: [f64; 3],
        voxel: f64,
        max_depth: f64,
    ) -> Result<OccupancyGrid> {
        validate::points("points", points, 0)?;
        intrinsics.validate()?;
        validate::positive("voxel", voxel)?;
        validate::positive("max_depth", max_depth)?;
        let (w, h) = (intrinsics.width, intrinsics.height);
        if depth.len() != cameras.len() * w * h {
            return Err(GeomError::invalid(
                "depth",
                format!(
                    "has {} values; expected views·height·width = {}",
                    depth.len(),
                    cameras.len() * w * h
                ),
            ));
        }
        if depth.iter().any(|d| !d.is_finite() || *d < 0.0) {
            return Err(GeomError::invalid(
                "depth",
                "depths must be finite and >= 0",
            ));
        }
        let mut dims = [0usize; 3];
        for d in 0..3 {
            if !(lo[d].is_finite() && hi[d].is_finite() && lo[d] < hi[d]) {
                return Err(GeomError::invalid(
                    "bounds",
                    format!("axis {d}: need finite lo < hi"),
                ));
            }
            let n = (hi[d] - lo[d]) / voxel;
            let rounded = n.round();
            dims[d] = if (n - rounded).abs() < 1e-9 {
                rounded as usize
            } else {
                n.ceil() as usize
            };
        }
        let total = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
        if total > 1 << 28 {
            return Err(GeomError::invalid(
                "voxel",
                format!("grid of {total} voxels is too large"),
            ));
        }
        let mut grid = OccupancyGrid {
            lo,
            voxel,
            dims,
            cells: Vec::new(),
        };
        let atomic: Vec<AtomicU8> = (0..total).map(|_| AtomicU8::new(UNKNOWN)).collect();
        for (view, cam) in cameras.iter().enumerate() {
            (0..h).into_par_iter().for_each(|v| {
                for u in 0..w {
                    let t = depth[view * w * h + v * w + u] as f64;
                    let dir = cam.rotation * intrinsics.pixel_ray(v, u);
                    let hit = t > 0.0;
                    let end = cam.origin + dir * if hit { t } else { max_depth };
                    grid.traverse(&cam.origin, &end, hit, |idx| {
                        atomic[idx].store(FREE, Ordering::Relaxed)
                    });
                }
            });
        }
        grid.cells = atomic.into_iter().map(|a| a.into_inner()).collect();
        for p in points {
            let wpt = Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            if let Some(ijk) = grid.index_of(&wpt) {
                let i = grid.flat(ijk);
                grid.cells[i] = OCCUPIED;
            }
        }
        Ok(grid)
    }

    /// Visits the in-grid voxels crossed by the segment `a → b` (3-D DDA), skipping the voxel that
    /// contains `b` when `skip_end`.
    fn traverse(
        &self,
        a: &Vector3<f64>,
        b: &Vector3<f64>,
        skip_end: bool,
        mut visit: impl FnMut(usize),
    ) {
        let d = b - a;
        // Clip the segment to the grid box (slab method).
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for k in 0..3 {
            let lo = self.lo[k];
            let hi = self.lo[k] + self.dims[k] as f64 * self.voxel;
            if d[k].abs() < 1e-15 {
                if a[k] < lo || a[k] >= hi {
                    return;
                }
            } else {
                let (mut ta, mut tb) = ((lo - a[k]) / d[k], (hi - a[k]) / d[k]);
                if ta > tb {
                    std::mem::swap(&mut ta, &mut tb);
                }
                t0 = t0.max(ta);
                t1 = t1.min(tb);
            }
        }
        if t0 > t1 {
            return;
        }
        let end_voxel = if skip_end { self.index_of(b) } else { None };
        let start = a + d * t0;
        let mut ijk = [0i64; 3];
        let mut step = [0i64; 3];
        let mut t_max = [f64::INFINITY; 3];
        let mut t_delta = [f64::INFINITY; 3];
        for k in 0..3 {
            let f = ((start[k] - self.lo[k]) / self.voxel).floor() as i64;
            ijk[k] = f.clamp(0, self.dims[k] as i64 - 1);
            if d[k] > 0.0 {
                step[k] = 1;
                let boundary = self.lo[k] + (ijk[k] + 1) as f64 * self.voxel;
                t_max[k] = (boundary - a[k]) / d[k];
                t_delta[k] = self.voxel / d[k];
            } else if d[k] < 0.0 {
                step[k] = -1;
                let boundary = self.lo[k] + ijk[k] as f64 * self.voxel;
                t_max[k] = (boundary - a[k]) / d[k];
                t_delta[k] = -self.voxel / d[k];
            }
        }
        loop {
            let cur = [ijk[0] as usize, ijk[1] as usize, ijk[2] as usize];
            if end_voxel == Some(cur) {
                return;
            }
            visit(self.flat(cur));
            // Advance along the axis whose boundary comes first.
            let k = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
                0
            } else if t_max[1] <= t_max[2] {
                1
            } else {
                2
            };
            if t_max[k] > t1 {
                return;
            }
            ijk[k] += step[k];
            if ijk[k] < 0 || ijk[k] >= self.dims[k] as i64 {
                return;
            }
            t_max[k] += t_delta[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::look_at;

    #[test]
    fn space_behind_a_wall_is_unknown_and_in_front_free() {
        // A camera looking down at a point cloud of a horizontal square at z = 0.1.
        let intr = Intrinsics {
            width: 32,
            height: 32,
            fx: 40.0,
            fy: 40.0,
            cx: 16.0,
            cy: 16.0,
        };
        let cam = look_at([0.0, -0.001, 0.5], [0.0, 0.0, 0.0]).unwrap();
        let depth: Vec<f32> = (0..32 * 32).map(|_| 0.4).collect();
        let grid = OccupancyGrid::from_views(
            &[],
            &depth,
            &intr,
            &[cam],
            [-0.1, -0.1, 0.0],
            [0.1, 0.1, 0.2],
            0.01,
            2.0,
        )
        .unwrap();
        assert!(!grid.is_unknown(&Vector3::new(0.0, 0.0, 0.15)));
        assert!(grid.is_unknown(&Vector3::new(0.0, 0.0, 0.05)));
        assert!(grid.is_unknown(&Vector3::new(5.0, 0.0, 0.05)));
    }
}
