//! Grasp descriptors (docs/ALGORITHMS.md §4): the cloud inside a hand-frame cuboid projected onto
//! three orthogonal planes, four channels each (|n_x|, |n_y|, |n_z|, 1 − depth), dilated and
//! min–max normalised. The 15-channel variant appends one unknown-space channel per projection.

use crate::error::{GeomError, Result};
use crate::kdtree::KdTree;
use crate::occupancy::OccupancyGrid;
use crate::validate;
use nalgebra::Vector3;
use rayon::prelude::*;

/// A hand-frame cuboid, metres (x = approach from the palm, y = closing, z = hand axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Volume {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

impl Volume {
    /// The paper's standard volume: 10 cm deep from the palm, 10 cm wide, ±10 cm along the hand axis.
    pub const STANDARD: Volume = Volume {
        lo: [0.0, -0.05, -0.10],
        hi: [0.10, 0.05, 0.10],
    };
    /// The paper's large volume (LV): 20 × 20 × 40 cm.
    pub const LARGE: Volume = Volume {
        lo: [0.0, -0.10, -0.20],
        hi: [0.20, 0.10, 0.20],
    };

    fn validate(&self) -> Result<()> {
        for d in 0..3 {
            if !(self.lo[d].is_finite() && self.hi[d].is_finite() && self.lo[d] < self.hi[d]) {
                return Err(GeomError::invalid(
                    "volume",
                    format!("axis {d}: need finite lo < hi"),
                ));
            }
        }
        Ok(())
    }

    fn centre_and_radius(&self) -> (Vector3<f64>, f64) {
        let c = Vector3::new(
            0.5 * (self.lo[0] + self.hi[0]),
            0.5 * (self.lo[1] + self.hi[1]),
            0.5 * (self.lo[2] + self.hi[2]),
        );
        let half = Vector3::new(
            0.5 * (self.hi[0] - self.lo[0]),
            0.5 * (self.hi[1] - self.lo[1]),
            0.5 * (self.hi[2] - self.lo[2]),
        );
        // Slightly enlarged so that points on the cuboid's corners are never lost to rounding.
        (c, half.norm() * (1.0 + 1e-9) + 1e-12)
    }
}

/// Descriptor settings; defaults are the paper's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DescriptorParams {
    pub volume: Volume,
    /// Image side in pixels (paper: 60).
    pub resolution: usize,
    /// Also drop points farther than this from each hand's given centre (the authors' 10 cm ball).
    pub ball_radius: Option<f64>,
    /// Lattice side used to sample unknown space (15-channel variant).
    pub unknown_lattice: usize,
}

impl Default for DescriptorParams {
    fn default() -> Self {
        DescriptorParams {
            volume: Volume::STANDARD,
            resolution: 60,
            ball_radius: None,
            unknown_lattice: 30,
        }
    }
}

/// Channels of the paper's descriptor.
pub const CHANNELS: usize = 12;
/// Channels of the unknown-space variant.
pub const CHANNELS_WITH_UNKNOWN: usize = 15;

/// (row axis, column axis, depth axis) of projections P0, P1, P2.
pub const PROJECTIONS: [[usize; 3]; 3] = [[0, 1, 2], [2, 1, 0], [0, 2, 1]];

pub use crate::pose::Pose;

/// Per-thread scratch: accumulators per projection and cell, and the cells touched.
struct Scratch {
    /// [projection][cell] → (Σm_x, Σm_y, Σm_z, Σd, count).
    acc: Vec<[f64; 5]>,
    touched: Vec<usize>,
    tmp: Vec<f32>,
    nbrs: Vec<usize>,
}

impl Scratch {
    fn new(r: usize) -> Self {
        Scratch {
            acc: vec![[0.0; 5]; 3 * r * r],
            touched: Vec::new(),
            tmp: vec![0.0; r * r],
            nbrs: Vec::new(),
        }
    }
}

/// Cell of coordinate `c ≥ lo` given `scale = r / (hi − lo)`; `c = hi` falls in the last cell.
/// The expression is the one of docs/ALGORITHMS.md, so that the reference bins identically;
/// truncation is floor here because `c − lo ≥ 0` (and avoids a libm call).
#[inline]
fn cell(c: f64, lo: f64, scale: f64, r: usize) -> usize {
    (((c - lo) * scale) as usize).min(r - 1)
}

/// Maximum of three non-NaN values (plain comparisons vectorise; `f32::max` does not).
#[inline(always)]
fn max3(a: f32, b: f32, c: f32) -> f32 {
    let m = if a > b { a } else { b };
    if m > c {
        m
    } else {
        c
    }
}

/// 3×3 grey dilation of an `r × r` image in place (separable: rows then columns). Written as
/// slice zips so that the compiler vectorises the interior.
fn dilate(img: &mut [f32], tmp: &mut [f32], r: usize) {
    if r == 1 {
        return;
    }
    for (src, dst) in img.chunks_exact(r).zip(tmp.chunks_exact_mut(r)) {
        dst[0] = max3(src[0], src[0], src[1]);
        dst[r - 1] = max3(src[r - 1], src[r - 1], src[r - 2]);
        for ((d, a), (b, c)) in dst[1..r - 1]
            .iter_mut()
            .zip(&src[..r - 2])
            .zip(src[1..r - 1].iter().zip(&src[2..]))
        {
            *d = max3(*a, *b, *c);
        }
    }
    for row in 0..r {
        let up = row.saturating_sub(1);
        let down = (row + 1).min(r - 1);
        let (a, b, c) = (
            &tmp[up * r..up * r + r],
            &tmp[row * r..row * r + r],
            &tmp[down * r..down * r + r],
        );
        for (((d, x), y), z) in img[row * r..row * r + r].iter_mut().zip(a).zip(b).zip(c) {
            *d = max3(*x, *y, *z);
        }
    }
}

/// Min–max normalises the given channels jointly in place (zeros if flat). Lanes of eight with
/// plain comparisons so that the compiler vectorises both passes (values are never NaN).
fn normalise(channels: &mut [f32]) {
    let mut lo8 = [f32::INFINITY; 8];
    let mut hi8 = [f32::NEG_INFINITY; 8];
    let mut chunks = channels.chunks_exact(8);
    for c in &mut chunks {
        for k in 0..8 {
            lo8[k] = if c[k] < lo8[k] { c[k] } else { lo8[k] };
            hi8[k] = if c[k] > hi8[k] { c[k] } else { hi8[k] };
        }
    }
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for &v in lo8.iter().chain(chunks.remainder()) {
        lo = if v < lo { v } else { lo };
    }
    for &v in hi8.iter().chain(chunks.remainder()) {
        hi = if v > hi { v } else { hi };
    }
    let range = hi as f64 - lo as f64;
    // NaN-safe: a NaN range also counts as flat.
    if range.is_nan() || range < 1e-12 {
        channels.fill(0.0);
        return;
    }
    let inv = (1.0 / range) as f32;
    for v in channels.iter_mut() {
        *v = (*v - lo) * inv;
    }
}

/// Renders one descriptor into `out` (12 × r × r, zeroed on entry).
#[allow(clippy::too_many_arguments)]
fn render_one(
    tree: &KdTree,
    normals: &[[f32; 3]],
    pose: &Pose,
    ball: Option<(Vector3<f64>, f64)>,
    p: &DescriptorParams,
    scratch: &mut Scratch,
    out: &mut [f32],
) {
    let r = p.resolution;
    let v = &p.volume;
    let (c_local, radius) = v.centre_and_radius();
    let centre = pose.origin + pose.rotation * c_local;
    tree.within_radius_unsorted(&[centre.x, centre.y, centre.z], radius, &mut scratch.nbrs);
    let rt = pose.rotation.transpose();
    let scale = [0, 1, 2].map(|d| r as f64 / (v.hi[d] - v.lo[d]));
    let inv_extent = [0, 1, 2].map(|d| 1.0 / (v.hi[d] - v.lo[d]));
    for &i in &scratch.nbrs {
        let w = Vector3::from(*tree.point(i));
        if let Some((bc, br)) = ball {
            if (w - bc).norm_squared() > br * br {
                continue;
            }
        }
        let q = rt * (w - pose.origin);
        if !(0..3).all(|d| q[d] >= v.lo[d] && q[d] <= v.hi[d]) {
            continue;
        }
        let n = Vector3::new(
            normals[i][0] as f64,
            normals[i][1] as f64,
            normals[i][2] as f64,
        );
        let m = rt * n;
        for (proj, axes) in PROJECTIONS.iter().enumerate() {
            let [ra, ca, da] = *axes;
            let idx = proj * r * r
                + cell(q[ra], v.lo[ra], scale[ra], r) * r
                + cell(q[ca], v.lo[ca], scale[ca], r);
            let depth = (q[da] - v.lo[da]) * inv_extent[da];
            let a = &mut scratch.acc[idx];
            if a[4] == 0.0 {
                scratch.touched.push(idx);
            }
            a[0] += m.x;
            a[1] += m.y;
            a[2] += m.z;
            a[3] += depth;
            a[4] += 1.0;
        }
    }
    let rr = r * r;
    for &idx in &scratch.touched {
        let a = scratch.acc[idx];
        let (proj, pix) = (idx / rr, idx % rr);
        let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let base = proj * 4 * rr;
        if norm > 0.0 {
            for k in 0..3 {
                out[base + k * rr + pix] = (a[k] / norm).abs() as f32;
            }
        }
        out[base + 3 * rr + pix] = (1.0 - a[3] / a[4]) as f32;
        scratch.acc[idx] = [0.0; 5];
    }
    let empty = scratch.touched.is_empty();
    scratch.touched.clear();
    if empty {
        // Nothing inside the cuboid: the descriptor is all zeros already.
        return;
    }
    for proj in 0..3 {
        let base = proj * 4 * rr;
        for k in 0..4 {
            dilate(
                &mut out[base + k * rr..base + (k + 1) * rr],
                &mut scratch.tmp,
                r,
            );
        }
        normalise(&mut out[base..base + 3 * rr]);
        normalise(&mut out[base + 3 * rr..base + 4 * rr]);
    }
}

/// Unknown-space channels (3 × r × r, zeroed on entry) of one hand from an occupancy grid.
fn render_unknown(
    grid: &OccupancyGrid,
    pose: &Pose,
    p: &DescriptorParams,
    tmp: &mut [f32],
    out: &mut [f32],
) {
    let l = p.unknown_lattice;
    let v = &p.volume;
    let step = [0, 1, 2].map(|d| (v.hi[d] - v.lo[d]) / l as f64);
    // unknown[ix][iy][iz] of the lattice of cell centres.
    let mut unknown = vec![false; l * l * l];
    for ix in 0..l {
        for iy in 0..l {
            for iz in 0..l {
                let q = Vector3::new(
                    v.lo[0] + (ix as f64 + 0.5) * step[0],
                    v.lo[1] + (iy as f64 + 0.5) * step[1],
                    v.lo[2] + (iz as f64 + 0.5) * step[2],
                );
                let w = pose.origin + pose.rotation * q;
                unknown[(ix * l + iy) * l + iz] = grid.is_unknown(&w);
            }
        }
    }
    let r = p.resolution;
    let rr = r * r;
    for (proj, axes) in PROJECTIONS.iter().enumerate() {
        let [ra, ca, da] = *axes;
        // Fraction of unknown samples per lattice column.
        let mut frac = vec![0.0f64; l * l];
        for (a, row) in frac.chunks_mut(l).enumerate() {
            for (b, f) in row.iter_mut().enumerate() {
                let mut count = 0usize;
                for c in 0..l {
                    let mut ijk = [0usize; 3];
                    ijk[ra] = a;
                    ijk[ca] = b;
                    ijk[da] = c;
                    count += unknown[(ijk[0] * l + ijk[1]) * l + ijk[2]] as usize;
                }
                *f = count as f64 / l as f64;
            }
        }
        let img = &mut out[proj * rr..(proj + 1) * rr];
        for row in 0..r {
            for col in 0..r {
                img[row * r + col] = frac[(row * l / r) * l + col * l / r] as f32;
            }
        }
        dilate(img, tmp, r);
        normalise(img);
    }
}

fn check_inputs(
    points: &[[f32; 3]],
    normals: &[[f32; 3]],
    p: &DescriptorParams,
    ball_centres: Option<&[[f64; 3]]>,
    n_poses: usize,
) -> Result<()> {
    validate::points("points", points, 0)?;
    validate::points("normals", normals, 0)?;
    if normals.len() != points.len() {
        return Err(GeomError::invalid(
            "normals",
            format!("has {} rows for {} points", normals.len(), points.len()),
        ));
    }
    p.volume.validate()?;
    if p.resolution == 0 || p.resolution > 1024 {
        return Err(GeomError::invalid(
            "resolution",
            format!("must be in 1..=1024, got {}", p.resolution),
        ));
    }
    if p.unknown_lattice == 0 || p.unknown_lattice > 256 {
        return Err(GeomError::invalid("unknown_lattice", "must be in 1..=256"));
    }
    match (p.ball_radius, ball_centres) {
        (Some(br), Some(c)) => {
            validate::positive("ball_radius", br)?;
            if c.len() != n_poses {
                return Err(GeomError::invalid(
                    "ball_centers",
                    format!("has {} rows for {} poses", c.len(), n_poses),
                ));
            }
            if c.iter().flatten().any(|v| !v.is_finite()) {
                return Err(GeomError::invalid(
                    "ball_centers",
                    "contains non-finite values",
                ));
            }
        }
        (Some(_), None) => {
            return Err(GeomError::invalid(
                "ball_centers",
                "required when ball_radius is set",
            ))
        }
        (None, Some(_)) => {
            return Err(GeomError::invalid(
                "ball_radius",
                "required when ball_centers are given",
            ))
        }
        (None, None) => {}
    }
    Ok(())
}

/// Renders descriptors for every pose: `M × C × r × r` floats in [0, 1], C = 12, or 15 when an
/// occupancy grid is given. Parallel over poses; the result does not depend on the thread count.
pub fn render_descriptors(
    points: &[[f32; 3]],
    normals: &[[f32; 3]],
    poses: &[Pose],
    ball_centres: Option<&[[f64; 3]]>,
    grid: Option<&OccupancyGrid>,
    p: &DescriptorParams,
) -> Result<Vec<f32>> {
    check_inputs(points, normals, p, ball_centres, poses.len())?;
    let tree = KdTree::from_f32(points);
    let r = p.resolution;
    let channels = if grid.is_some() {
        CHANNELS_WITH_UNKNOWN
    } else {
        CHANNELS
    };
    let per = channels * r * r;
    let mut out = vec![0.0f32; poses.len() * per];
    // Fixed chunks of poses, one scratch each: the work split (and so the result) does not depend
    // on the thread count, and the scratch is not re-allocated per descriptor.
    const POSES_PER_CHUNK: usize = 16;
    out.par_chunks_mut((per * POSES_PER_CHUNK).max(1))
        .enumerate()
        .for_each(|(chunk, imgs)| {
            let mut scratch = Scratch::new(r);
            for (k, img) in imgs.chunks_mut(per).enumerate() {
                let m = chunk * POSES_PER_CHUNK + k;
                let pose = &poses[m];
                let ball = p
                    .ball_radius
                    .zip(ball_centres)
                    .map(|(br, c)| (Vector3::from(c[m]), br));
                render_one(
                    &tree,
                    normals,
                    pose,
                    ball,
                    p,
                    &mut scratch,
                    &mut img[..CHANNELS * r * r],
                );
                if let Some(g) = grid {
                    render_unknown(g, pose, p, &mut scratch.tmp, &mut img[CHANNELS * r * r..]);
                }
            }
        });
    Ok(out)
}

/// Quantises [0, 1] images to bytes: round(255·v).
pub fn to_u8(images: &[f32]) -> Vec<u8> {
    // v ≥ 0, so adding one half and truncating rounds half away from zero like `f32::round`.
    images
        .iter()
        .map(|&v| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn identity() -> Pose {
        Pose {
            rotation: nalgebra::Matrix3::identity(),
            origin: Vector3::zeros(),
        }
    }

    #[test]
    fn single_point_lights_one_dilated_block_per_projection() {
        let pts = [[0.05f32, 0.0, 0.0]];
        let nrm = [[0.0f32, 0.0, 1.0]];
        let img = render_descriptors(
            &pts,
            &nrm,
            &[identity()],
            None,
            None,
            &DescriptorParams::default(),
        )
        .unwrap();
        let rr = 3600;
        // P0 depth channel: row of x = 0.05 → 30, column of y = 0 → 30; a 3×3 block after dilation.
        let depth0 = &img[3 * rr..4 * rr];
        let lit: Vec<usize> = (0..rr).filter(|&i| depth0[i] > 0.0).collect();
        assert_eq!(lit.len(), 9);
        assert!(lit.contains(&(30 * 60 + 30)));
        // |n_z| is 1 and the other normal channels 0 in every projection.
        for proj in 0..3 {
            let base = proj * 4 * rr;
            assert!(img[base + 2 * rr + 30 * 60 + 30] > 0.99 || proj != 0);
            assert!(img[base..base + 2 * rr].iter().all(|&v| v == 0.0));
        }
    }

    #[test]
    fn empty_cloud_gives_zeros() {
        let img = render_descriptors(
            &[],
            &[],
            &[identity()],
            None,
            None,
            &DescriptorParams::default(),
        )
        .unwrap();
        assert_eq!(img.len(), 12 * 3600);
        assert!(img.iter().all(|&v| v == 0.0));
    }
}
