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

/// Element type of descriptor images: `f32` in [0, 1], or `u8` = round(255·v).
pub trait Pixel: Copy + Default + Send + Sync + crate::buffer::bytemuck_free::Zeroable {
    /// Converts a value in [0, 1].
    fn from_unit(v: f32) -> Self;
}

impl Pixel for f32 {
    #[inline(always)]
    fn from_unit(v: f32) -> f32 {
        v
    }
}

impl Pixel for u8 {
    #[inline(always)]
    fn from_unit(v: f32) -> u8 {
        // v ≥ 0, so adding one half and truncating rounds half away from zero like `f32::round`.
        (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
    }
}

/// Per-chunk scratch, reused for every descriptor of a chunk of poses.
struct Scratch {
    /// [projection][cell] → (Σm_x, Σm_y, Σm_z, Σd, count), all zero between descriptors.
    acc: Vec<[f32; 5]>,
    /// The same for the hand's 180° twin, filled by mirroring.
    acc_twin: Vec<[f32; 5]>,
    touched: Vec<u32>,
    touched_twin: Vec<u32>,
    /// 12 channel images, zero outside the region being finished.
    work: Vec<f32>,
    tmp: Vec<f32>,
    /// 3 unknown-space channels.
    unknown: Vec<f32>,
}

impl Scratch {
    fn new(r: usize) -> Self {
        Scratch {
            acc: vec![[0.0; 5]; 3 * r * r],
            acc_twin: vec![[0.0; 5]; 3 * r * r],
            touched: Vec::new(),
            touched_twin: Vec::new(),
            work: vec![0.0; CHANNELS * r * r],
            tmp: vec![0.0; r * r],
            unknown: vec![0.0; 3 * r * r],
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

/// Accumulates the points inside `pose`'s cuboid into per-cell sums of the three projections.
fn accumulate(
    tree: &KdTree,
    normals: &[[f32; 3]],
    pose: &Pose,
    ball: Option<(Vector3<f64>, f64)>,
    p: &DescriptorParams,
    acc: &mut [[f32; 5]],
    touched: &mut Vec<u32>,
) {
    let r = p.resolution;
    let rr = r * r;
    let v = &p.volume;
    let (c_local, radius) = v.centre_and_radius();
    let centre = pose.origin + pose.rotation * c_local;
    let rt = pose.rotation.transpose();
    let rt32 = [0, 1, 2].map(|i| [0, 1, 2].map(|j| rt[(i, j)] as f32));
    let scale = [0, 1, 2].map(|d| r as f64 / (v.hi[d] - v.lo[d]));
    let inv_extent = [0, 1, 2].map(|d| 1.0 / (v.hi[d] - v.lo[d]));
    tree.for_each_within_radius(&[centre.x, centre.y, centre.z], radius, |i, w| {
        let w = Vector3::from(*w);
        if let Some((bc, br)) = ball {
            if (w - bc).norm_squared() > br * br {
                return;
            }
        }
        let q = rt * (w - pose.origin);
        let inside = (q[0] >= v.lo[0])
            & (q[0] <= v.hi[0])
            & (q[1] >= v.lo[1])
            & (q[1] <= v.hi[1])
            & (q[2] >= v.lo[2])
            & (q[2] <= v.hi[2]);
        if !inside {
            return;
        }
        // Normals only enter sums, never binning: f32 is enough.
        let n = normals[i];
        let row = |k: usize| rt32[k][0] * n[0] + rt32[k][1] * n[1] + rt32[k][2] * n[2];
        let m = [row(0), row(1), row(2)];
        let cells = [
            cell(q[0], v.lo[0], scale[0], r),
            cell(q[1], v.lo[1], scale[1], r),
            cell(q[2], v.lo[2], scale[2], r),
        ];
        let depth = [
            ((q[0] - v.lo[0]) * inv_extent[0]) as f32,
            ((q[1] - v.lo[1]) * inv_extent[1]) as f32,
            ((q[2] - v.lo[2]) * inv_extent[2]) as f32,
        ];
        for (proj, &[ra, ca, da]) in PROJECTIONS.iter().enumerate() {
            let idx = proj * rr + cells[ra] * r + cells[ca];
            let a = &mut acc[idx];
            if a[4] == 0.0 {
                touched.push(pack(proj, cells[ra], cells[ca]));
            }
            a[0] += m[0];
            a[1] += m[1];
            a[2] += m[2];
            a[3] += depth[da];
            a[4] += 1.0;
        }
    });
}

/// A touched cell as `projection << 28 | row << 14 | column` (resolution ≤ 1024 < 2^14), so that
/// no integer division is needed to recover it.
#[inline(always)]
fn pack(proj: usize, row: usize, col: usize) -> u32 {
    ((proj << 28) | (row << 14) | col) as u32
}

#[inline(always)]
fn unpack(cell: u32) -> (usize, usize, usize) {
    let c = cell as usize;
    (c >> 28, (c >> 14) & 0x3FFF, c & 0x3FFF)
}

/// True when `b` is exactly the 180° twin of `a` about the approach (y and z negated).
fn is_twin_of(a: &Pose, b: &Pose) -> bool {
    a.origin == b.origin
        && a.rotation.column(0) == b.rotation.column(0)
        && a.rotation.column(1) == -b.rotation.column(1)
        && a.rotation.column(2) == -b.rotation.column(2)
}

/// The twin's sums from the hand's: negating y and z mirrors the cells along those axes and
/// turns a depth d along them into 1 − d (the volume is symmetric in y and z). Equal to
/// rendering the twin directly except for points exactly on a cell boundary, which are not rare:
/// voxelized clouds put many there (measured on mug scenes: 14–17 of 43 200 image values differ,
/// by up to 7/255), so a twin must be drawn with its hand for bit-identical images.
fn mirror_into_twin(
    acc: &[[f32; 5]],
    touched: &[u32],
    r: usize,
    twin: &mut [[f32; 5]],
    twin_touched: &mut Vec<u32>,
) {
    let rr = r * r;
    for &cell in touched {
        let (proj, row, col) = unpack(cell);
        let idx = proj * rr + row * r + col;
        // P0 = (x, y | z), P1 = (z, y | x), P2 = (x, z | y).
        let (row2, flip_depth) = match proj {
            1 => (r - 1 - row, false),
            _ => (row, true),
        };
        let a = acc[idx];
        let (col2, j) = (r - 1 - col, proj * rr + row2 * r + (r - 1 - col));
        twin[j] = [
            a[0],
            -a[1],
            -a[2],
            if flip_depth { a[4] - a[3] } else { a[3] },
            a[4],
        ];
        twin_touched.push(pack(proj, row2, col2));
    }
}

/// 3×3 grey dilation restricted to rows `r0..r1`, columns `c0..c1` of an `r × r` image whose
/// values outside that region are zero (values are ≥ 0, so zero neighbours never win).
fn dilate_region(
    img: &mut [f32],
    tmp: &mut [f32],
    r: usize,
    (r0, r1, c0, c1): (usize, usize, usize, usize),
) {
    // A missing neighbour (image border) is replaced by the cell itself: same maximum, and the
    // interior becomes three shifted slices that the compiler vectorises.
    let (lo, hi) = (c0.max(1), c1.min(r - 1));
    for row in r0..r1 {
        let src = &img[row * r..(row + 1) * r];
        let dst = &mut tmp[row * r..(row + 1) * r];
        if c0 == 0 {
            dst[0] = max3(src[0], src[0], src[1.min(r - 1)]);
        }
        if c1 == r && r > 1 {
            dst[r - 1] = max3(src[r - 2], src[r - 1], src[r - 1]);
        }
        if lo < hi {
            for ((d, a), (b, c)) in dst[lo..hi]
                .iter_mut()
                .zip(&src[lo - 1..hi - 1])
                .zip(src[lo..hi].iter().zip(&src[lo + 1..hi + 1]))
            {
                *d = max3(*a, *b, *c);
            }
        }
    }
    for row in r0..r1 {
        // Rows outside the region are zero, so the row itself stands in for them.
        let up = if row > r0 { row - 1 } else { row };
        let down = if row + 1 < r1 { row + 1 } else { row };
        let (a, b, c) = (
            &tmp[up * r + c0..up * r + c1],
            &tmp[row * r + c0..row * r + c1],
            &tmp[down * r + c0..down * r + c1],
        );
        for (((d, x), y), z) in img[row * r + c0..row * r + c1]
            .iter_mut()
            .zip(a)
            .zip(b)
            .zip(c)
        {
            *d = max3(*x, *y, *z);
        }
    }
}

/// Turns sums into the 12 channels, dilates and normalises them inside the touched region of each
/// projection, writes them to `out` (12 × r × r, zero on entry) and leaves `acc` and `work` zero.
fn finish<T: Pixel>(
    acc: &mut [[f32; 5]],
    touched: &mut Vec<u32>,
    r: usize,
    work: &mut [f32],
    tmp: &mut [f32],
    out: &mut [T],
) {
    let rr = r * r;
    // Per projection: min row, max row, min column, max column of the touched cells, and the
    // maxima of the normal channels (jointly) and of the depth channel. Dilation copies values, so
    // these are also the maxima after dilation.
    let mut bbox = [[usize::MAX, 0, usize::MAX, 0]; 3];
    let mut max_normal = [0.0f32; 3];
    let mut max_depth = [0.0f32; 3];
    for &cell in touched.iter() {
        let (proj, row, col) = unpack(cell);
        let pix = row * r + col;
        let idx = proj * rr + pix;
        let a = acc[idx];
        acc[idx] = [0.0; 5];
        let base = proj * 4 * rr;
        let norm2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
        if norm2 > 0.0 {
            let inv = 1.0 / norm2.sqrt();
            for k in 0..3 {
                let v = a[k].abs() * inv;
                work[base + k * rr + pix] = v;
                max_normal[proj] = if v > max_normal[proj] {
                    v
                } else {
                    max_normal[proj]
                };
            }
        }
        let d = 1.0 - a[3] / a[4];
        work[base + 3 * rr + pix] = d;
        max_depth[proj] = if d > max_depth[proj] {
            d
        } else {
            max_depth[proj]
        };
        let b = &mut bbox[proj];
        b[0] = b[0].min(row);
        b[1] = b[1].max(row);
        b[2] = b[2].min(col);
        b[3] = b[3].max(col);
    }
    touched.clear();
    for (proj, b) in bbox.iter().enumerate() {
        if b[0] == usize::MAX {
            continue;
        }
        // Dilation spreads one cell beyond the touched box; outside it everything is zero.
        let region = (
            b[0].saturating_sub(1),
            (b[1] + 2).min(r),
            b[2].saturating_sub(1),
            (b[3] + 2).min(r),
        );
        let (r0, r1, c0, c1) = region;
        let base = proj * 4 * rr;
        for k in 0..4 {
            dilate_region(
                &mut work[base + k * rr..base + (k + 1) * rr],
                tmp,
                r,
                region,
            );
        }
        // Min–max normalisation (normal channels jointly, depth alone). Values are ≥ 0 and the
        // cells outside the region are 0, so the minimum is 0 unless the region is the whole image.
        let full = r0 == 0 && c0 == 0 && r1 == r && c1 == r;
        let region_min = |first: usize, n: usize| {
            let mut lo = f32::INFINITY;
            for k in first..first + n {
                for row in r0..r1 {
                    let at = base + k * rr + row * r;
                    for &v in &work[at + c0..at + c1] {
                        lo = if v < lo { v } else { lo };
                    }
                }
            }
            lo
        };
        let scaling = |lo: f32, hi: f32| {
            let range = hi as f64 - lo as f64;
            if range.is_nan() || range < 1e-12 {
                (lo, 0.0f32) // flat: every value maps to 0
            } else {
                (lo, (1.0 / range) as f32)
            }
        };
        let normal = scaling(if full { region_min(0, 3) } else { 0.0 }, max_normal[proj]);
        let depth = scaling(if full { region_min(3, 1) } else { 0.0 }, max_depth[proj]);
        for k in 0..4 {
            let (lo, inv) = if k < 3 { normal } else { depth };
            for row in r0..r1 {
                let at = base + k * rr + row * r;
                for (o, w) in out[at + c0..at + c1]
                    .iter_mut()
                    .zip(&mut work[at + c0..at + c1])
                {
                    *o = T::from_unit((*w - lo) * inv);
                    *w = 0.0;
                }
            }
        }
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

/// Renders descriptors for every pose: `M × C × r × r` values, C = 12, or 15 when an occupancy
/// grid is given; `T = f32` gives [0, 1], `T = u8` gives round(255·v). Parallel over fixed chunks
/// of poses, so the result does not depend on the thread count. A pose immediately followed by its
/// exact 180° twin (as [`crate::candidates`] emits them) shares one pass over the points.
pub fn render_descriptors_as<T: Pixel>(
    points: &[[f32; 3]],
    normals: &[[f32; 3]],
    poses: &[Pose],
    ball_centres: Option<&[[f64; 3]]>,
    grid: Option<&OccupancyGrid>,
    p: &DescriptorParams,
) -> Result<Vec<T>> {
    check_inputs(points, normals, p, ball_centres, poses.len())?;
    let tree = KdTree::from_f32(points);
    let r = p.resolution;
    let rr = r * r;
    let channels = if grid.is_some() {
        CHANNELS_WITH_UNKNOWN
    } else {
        CHANNELS
    };
    let per = channels * rr;
    let mut out: Vec<T> = crate::buffer::zeroed(poses.len() * per);
    let v = &p.volume;
    let symmetric = v.lo[1] == -v.hi[1] && v.lo[2] == -v.hi[2];
    const POSES_PER_CHUNK: usize = 16;
    out.par_chunks_mut((per * POSES_PER_CHUNK).max(1))
        .enumerate()
        .for_each(|(chunk, imgs)| {
            let mut s = Scratch::new(r);
            let n = imgs.len() / per; // per > 0: resolution >= 1 is checked
            let first = chunk * POSES_PER_CHUNK;
            let ball_of = |m: usize| {
                p.ball_radius
                    .zip(ball_centres)
                    .map(|(br, c)| (Vector3::from(c[m]), br))
            };
            let mut k = 0;
            while k < n {
                let m = first + k;
                accumulate(
                    &tree,
                    normals,
                    &poses[m],
                    ball_of(m),
                    p,
                    &mut s.acc,
                    &mut s.touched,
                );
                let pair = symmetric
                    && k + 1 < n
                    && is_twin_of(&poses[m], &poses[m + 1])
                    && ball_centres.is_none_or(|c| c[m] == c[m + 1]);
                if pair {
                    mirror_into_twin(&s.acc, &s.touched, r, &mut s.acc_twin, &mut s.touched_twin);
                }
                let count = if pair { 2 } else { 1 };
                for j in 0..count {
                    let img = &mut imgs[(k + j) * per..(k + j + 1) * per];
                    let (acc, touched) = if j == 0 {
                        (&mut s.acc, &mut s.touched)
                    } else {
                        (&mut s.acc_twin, &mut s.touched_twin)
                    };
                    finish(
                        acc,
                        touched,
                        r,
                        &mut s.work,
                        &mut s.tmp,
                        &mut img[..CHANNELS * rr],
                    );
                    if let Some(g) = grid {
                        render_unknown(g, &poses[m + j], p, &mut s.tmp, &mut s.unknown);
                        for (o, u) in img[CHANNELS * rr..].iter_mut().zip(&s.unknown) {
                            *o = T::from_unit(*u);
                        }
                    }
                }
                k += count;
            }
        });
    Ok(out)
}

/// [`render_descriptors_as`] with `f32` images in [0, 1].
pub fn render_descriptors(
    points: &[[f32; 3]],
    normals: &[[f32; 3]],
    poses: &[Pose],
    ball_centres: Option<&[[f64; 3]]>,
    grid: Option<&OccupancyGrid>,
    p: &DescriptorParams,
) -> Result<Vec<f32>> {
    render_descriptors_as::<f32>(points, normals, poses, ball_centres, grid, p)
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
    fn twin_rendered_by_mirroring_equals_direct_rendering() {
        // A half cylinder, seen by a generic hand and its twin.
        let mut pts = Vec::new();
        let mut nrm = Vec::new();
        for i in 0..80 {
            let a = 0.013 + i as f64 / 80.0 * std::f64::consts::PI;
            for j in 0..30 {
                pts.push([
                    (0.031 * a.cos()) as f32,
                    (0.031 * a.sin()) as f32,
                    0.0071 + j as f32 * 0.0043,
                ]);
                nrm.push([a.cos() as f32, a.sin() as f32, 0.0]);
            }
        }
        let (s, c) = 0.37f64.sin_cos();
        let base = nalgebra::Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0);
        let hand = Pose {
            rotation: nalgebra::Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0) * base,
            origin: Vector3::new(0.0013, 0.0021, 0.1713),
        };
        let mut twin = hand;
        twin.rotation.set_column(1, &(-hand.rotation.column(1)));
        twin.rotation.set_column(2, &(-hand.rotation.column(2)));
        let p = DescriptorParams::default();
        let pair = render_descriptors(&pts, &nrm, &[hand, twin], None, None, &p).unwrap();
        let alone = render_descriptors(&pts, &nrm, &[twin], None, None, &p).unwrap();
        let n = 12 * 3600;
        assert!(pair[n..].iter().any(|&v| v > 0.5));
        let max_diff = pair[n..]
            .iter()
            .zip(&alone)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(max_diff < 1e-5, "max difference {max_diff}");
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
