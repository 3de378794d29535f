//! GPD-style grasp candidates (docs/ALGORITHMS.md §3): for each sample's local frame, eight hand
//! orientations are searched for a collision-free two-finger placement, deepened onto the object,
//! filtered by width, table and cloud collision, and returned with their 180° twins.

use crate::cloud::voxelize;
use crate::error::{GeomError, Result};
use crate::frames::{draw_samples, filter_samples, local_frames, LocalFrame};
use crate::kdtree::KdTree;
use crate::pose::Pose;
use crate::rng;
use crate::validate;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// A Robotiq-85-like parallel-jaw hand, metres. Hand frame: x = approach (palm → fingertips),
/// y = closing direction, z = hand axis; origin at the palm centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandGeometry {
    /// Finger thickness along the closing direction.
    pub finger_width: f64,
    /// Outer width across both fingers (inner aperture = outer − 2·finger).
    pub outer_width: f64,
    /// Finger length from the palm to the fingertips.
    pub depth: f64,
    /// Half of the hand's extent along the hand axis.
    pub half_height: f64,
    /// Palm plate thickness behind the finger roots (for table and cloud collision).
    pub palm_thickness: f64,
}

impl Default for HandGeometry {
    fn default() -> Self {
        HandGeometry {
            finger_width: 0.01,
            outer_width: 0.105,
            depth: 0.06,
            half_height: 0.02,
            palm_thickness: 0.01,
        }
    }
}

/// Every parameter of the candidate sampler; defaults are the paper's values (isolation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CandidateParams {
    pub hand: HandGeometry,
    /// Samples drawn from the cloud (paper: 100 isolation, 150 clutter, 200 multi-step).
    pub n_samples: usize,
    /// A sample is kept with more than this many other points within `neighbour_radius`.
    pub min_neighbours: usize,
    pub neighbour_radius: f64,
    /// Radius of the normals that define a sample's local frame.
    pub frame_radius: f64,
    /// Voxel size of the cloud the hand search runs on.
    pub search_voxel: f64,
    /// Points farther than this from the sample are ignored by the hand search.
    pub search_radius: f64,
    /// Hand orientations per sample, evenly spaced over [−90°, 90°).
    pub n_orientations: usize,
    /// Probability of the "lip" family (rotation about the binormal) per orientation.
    pub p_lip: f64,
    /// Lateral finger placements evaluated per orientation.
    pub n_placements: usize,
    /// First bite (fingertip distance beyond the sample) and deepening step.
    pub initial_bite: f64,
    pub deepen_step: f64,
    /// Allowed object width between the fingers.
    pub min_width: f64,
    pub max_width: f64,
    /// Height of the table top; hands must stay above it.
    pub table_z: f64,
    /// Reject hands whose finger or palm boxes contain a point anywhere in the cloud (ours).
    pub check_cloud_collision: bool,
}

impl Default for CandidateParams {
    fn default() -> Self {
        CandidateParams {
            hand: HandGeometry::default(),
            n_samples: 100,
            min_neighbours: 20,
            neighbour_radius: 0.01,
            frame_radius: 0.01,
            search_voxel: 0.003,
            search_radius: 0.095,
            n_orientations: 8,
            p_lip: 0.5,
            n_placements: 10,
            initial_bite: 0.015,
            deepen_step: 0.005,
            min_width: 0.002,
            max_width: 0.10,
            table_z: 0.0,
            check_cloud_collision: true,
        }
    }
}

impl CandidateParams {
    /// Checks ranges; every length must be positive.
    pub fn validate(&self) -> Result<()> {
        let h = &self.hand;
        for (name, v) in [
            ("hand.finger_width", h.finger_width),
            ("hand.outer_width", h.outer_width),
            ("hand.depth", h.depth),
            ("hand.half_height", h.half_height),
            ("neighbour_radius", self.neighbour_radius),
            ("frame_radius", self.frame_radius),
            ("search_voxel", self.search_voxel),
            ("search_radius", self.search_radius),
            ("initial_bite", self.initial_bite),
            ("deepen_step", self.deepen_step),
        ] {
            validate::positive(name, v)?;
        }
        validate::finite("hand.palm_thickness", h.palm_thickness)?;
        validate::finite("table_z", self.table_z)?;
        if h.palm_thickness < 0.0 {
            return Err(GeomError::invalid("hand.palm_thickness", "must be >= 0"));
        }
        if h.outer_width <= 2.0 * h.finger_width {
            return Err(GeomError::invalid(
                "hand.outer_width",
                "must exceed twice the finger width",
            ));
        }
        if self.n_placements < 2 {
            return Err(GeomError::invalid(
                "n_placements",
                "needs at least 2 finger placements",
            ));
        }
        if self.n_orientations == 0 || self.n_orientations > 256 {
            return Err(GeomError::invalid("n_orientations", "must be in 1..=256"));
        }
        if !(0.0..=1.0).contains(&self.p_lip) {
            return Err(GeomError::invalid(
                "p_lip",
                format!("must be a probability, got {}", self.p_lip),
            ));
        }
        if !(self.min_width.is_finite()
            && self.max_width.is_finite()
            && self.min_width <= self.max_width)
        {
            return Err(GeomError::invalid(
                "min_width",
                "need finite min_width <= max_width",
            ));
        }
        Ok(())
    }
}

/// One grasp candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hand {
    /// Rotation (columns approach, closing, hand axis) of `T_world_hand`.
    pub rotation: Matrix3<f64>,
    /// Palm centre in the world.
    pub origin: Vector3<f64>,
    /// Object width between the fingers, metres.
    pub width: f64,
    /// Position of the sample in the kept-sample list.
    pub sample: usize,
    /// Orientation index k (θ = −90° + k·180°/n).
    pub orientation: u16,
    /// 0 = rotation about the curvature axis, 1 = lip family (about the binormal).
    pub family: u8,
    /// Fingertip reach beyond the sample, metres.
    pub bite: f64,
    /// True for the 180° twin of the previous hand.
    pub is_twin: bool,
}

impl Hand {
    /// Row-major `T_world_hand`.
    pub fn pose(&self) -> [[f64; 4]; 4] {
        Pose {
            rotation: self.rotation,
            origin: self.origin,
        }
        .to_matrix()
    }

    /// The 180° rotation about the approach through the palm centre.
    pub fn twin(&self) -> Hand {
        let mut t = *self;
        let (x, y, z) = (
            self.rotation.column(0),
            self.rotation.column(1),
            self.rotation.column(2),
        );
        t.rotation = Matrix3::from_columns(&[x.into_owned(), -y.into_owned(), -z.into_owned()]);
        t.is_twin = true;
        t
    }
}

/// The outcome of the whole sampler.
#[derive(Debug, Clone, Default)]
pub struct Candidates {
    pub hands: Vec<Hand>,
    /// Point index (into the input cloud) of each kept sample, in order.
    pub samples: Vec<usize>,
    /// Local frame of each kept sample.
    pub frames: Vec<LocalFrame>,
}

/// Free state of every finger placement at `bite`, or `None` when the palm hits a point or no
/// point is within reach of the fingers. `slab` holds hand-search coordinates q.
fn free_placements(slab: &[[f64; 3]], bite: f64, p: &CandidateParams) -> Option<Vec<bool>> {
    let h = &p.hand;
    let top = bite;
    let bottom = bite - h.depth;
    let mut any_in_reach = false;
    for q in slab {
        if q[0] < top {
            if q[0] < bottom {
                return None;
            }
            any_in_reach = true;
        }
    }
    if !any_in_reach {
        return None;
    }
    let fw = h.finger_width;
    let span = h.outer_width - fw;
    let n = p.n_placements;
    let step = span / (n - 1) as f64;
    // Left edge of left finger j; the right finger's is `left(j) + span` (docs/ALGORITHMS.md §3.5).
    let left = |j: usize| j as f64 * span / (n - 1) as f64 - span;
    let mut blocked = vec![false; 2 * n];
    let mut block = |y: f64, j: usize| {
        let l = left(j);
        if y > l && y < l + fw {
            blocked[j] = true;
        }
        let rgt = l + span;
        if y > rgt && y < rgt + fw {
            blocked[n + j] = true;
        }
    };
    for q in slab.iter().filter(|q| q[0] < top) {
        // Only slots whose edges lie within one finger width of y can contain it; the exact test
        // in `block` decides, so this range only needs to be generous.
        for shift in [0.0, span] {
            let t = (q[1] - shift + span) / step;
            let lo = ((t - fw / step).floor() - 1.0).max(0.0) as usize;
            let hi = ((t.ceil() + 1.0).max(0.0) as usize).min(n - 1);
            for j in lo..=hi {
                block(q[1], j);
            }
        }
    }
    Some((0..n).map(|j| !blocked[j] && !blocked[n + j]).collect())
}

/// Rotation of orientation k of a frame: `B·Rz(θ)` (curvature family) or `B·Ry(θ)` (lip family).
fn hand_rotation(frame: &LocalFrame, theta: f64, lip: bool) -> Matrix3<f64> {
    let base = Matrix3::from_columns(&[-frame.normal, frame.binormal, -frame.axis]);
    let (s, c) = theta.sin_cos();
    let rot = if lip {
        Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
    } else {
        Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    };
    base * rot
}

/// World z of every corner of the finger and palm boxes stays above the table.
fn clears_table(r: &Matrix3<f64>, o: &Vector3<f64>, p: &CandidateParams) -> bool {
    let h = &p.hand;
    let half = h.outer_width / 2.0;
    let boxes = [
        ([0.0, h.depth], [-half, -half + h.finger_width]),
        ([0.0, h.depth], [half - h.finger_width, half]),
        ([-h.palm_thickness, 0.0], [-half, half]),
    ];
    boxes.iter().all(|(xs, ys)| {
        xs.iter().all(|&x| {
            ys.iter().all(|&y| {
                [-h.half_height, h.half_height]
                    .iter()
                    .all(|&z| o.z + r[(2, 0)] * x + r[(2, 1)] * y + r[(2, 2)] * z > p.table_z)
            })
        })
    })
}

/// Boxes shrink by this much (metres) for the cloud-collision test: a fully deepened palm rests
/// exactly on the sample point, and rounding must not decide whether that touch is a collision.
pub const COLLISION_MARGIN: f64 = 1e-6;

/// True when a point of `tree` lies strictly inside a finger or the palm of the hand (boxes
/// shrunk by [`COLLISION_MARGIN`]).
fn hits_cloud(
    tree: &KdTree,
    r: &Matrix3<f64>,
    o: &Vector3<f64>,
    sample: &Vector3<f64>,
    p: &CandidateParams,
) -> bool {
    let h = &p.hand;
    let half = h.outer_width / 2.0;
    let cx = (h.depth - h.palm_thickness) / 2.0;
    let centre = o + r.column(0) * cx;
    let radius = (((h.depth + h.palm_thickness) / 2.0).powi(2)
        + half * half
        + h.half_height * h.half_height)
        .sqrt();
    let rt = r.transpose();
    let e = COLLISION_MARGIN;
    // Points within the search radius of the sample were already tested by the hand search, whose
    // palm and finger-slot tests contain these (margin-shrunk) boxes: only farther points can hit.
    tree.any_within_radius_outside(
        &[centre.x, centre.y, centre.z],
        radius,
        &[sample.x, sample.y, sample.z],
        p.search_radius,
        |w| {
            let q = rt * (Vector3::from(*w) - o);
            if q.z <= -h.half_height + e || q.z >= h.half_height - e {
                return false;
            }
            let in_finger = q.x > e
                && q.x < h.depth - e
                && ((q.y > -half + e && q.y < -half + h.finger_width - e)
                    || (q.y > half - h.finger_width + e && q.y < half - e));
            let in_palm =
                q.x > -h.palm_thickness + e && q.x < -e && q.y > -half + e && q.y < half - e;
            in_finger || in_palm
        },
    )
}

/// Hands of one sample (steps 4–9). `point_index` seeds the family choice.
fn search_sample(
    tree: &KdTree,
    frame: &LocalFrame,
    sample_pos: usize,
    point_index: usize,
    seed: u64,
    p: &CandidateParams,
    nbrs: &mut Vec<usize>,
) -> Vec<Hand> {
    let h = &p.hand;
    let s = frame.sample;
    // Order does not matter below (only any / min / max over the points).
    tree.within_radius_unsorted(&[s.x, s.y, s.z], p.search_radius, nbrs);
    let local: Vec<Vector3<f64>> = nbrs
        .iter()
        .map(|&i| Vector3::from(*tree.point(i)) - s)
        .collect();
    let span = h.outer_width - h.finger_width;
    let mut hands = Vec::new();
    for k in 0..p.n_orientations {
        let theta = -std::f64::consts::FRAC_PI_2
            + k as f64 * std::f64::consts::PI / p.n_orientations as f64;
        let counter = (point_index * p.n_orientations + k) as u64;
        let lip = rng::unit(seed, rng::STREAM_FAMILY, counter) < p.p_lip;
        let r = hand_rotation(frame, theta, lip);
        let rt = r.transpose();
        let slab: Vec<[f64; 3]> = local
            .iter()
            .map(|d| rt * d)
            .filter(|q| q.z.abs() < h.half_height)
            .map(|q| [q.x, q.y, q.z])
            .collect();
        let Some(free) = free_placements(&slab, p.initial_bite, p) else {
            continue;
        };
        let free_idx: Vec<usize> = (0..free.len()).filter(|&j| free[j]).collect();
        if free_idx.is_empty() {
            continue;
        }
        let j = free_idx[free_idx.len().div_ceil(2) - 1];
        // Deepening (docs/ALGORITHMS.md §3.5) evaluates placement j at growing bites β. The palm
        // collides iff some slab point has q_x < β − depth, and finger j is blocked iff a point in
        // its slot has q_x < β; both reduce to minima computed once, so each step is O(1).
        let fw = h.finger_width;
        let left = j as f64 * span / (p.n_placements - 1) as f64 - span;
        let right = left + span;
        let (mut min_x_all, mut min_x_slots) = (f64::INFINITY, f64::INFINITY);
        for q in &slab {
            min_x_all = min_x_all.min(q[0]);
            if (q[1] > left && q[1] < left + fw) || (q[1] > right && q[1] < right + fw) {
                min_x_slots = min_x_slots.min(q[0]);
            }
        }
        let left_inner = j as f64 * span / (p.n_placements - 1) as f64 - span + h.finger_width;
        let right_inner = left_inner - h.finger_width + span;
        let centre = 0.5 * (left_inner + right_inner);
        let origin_at = |bite: f64| s + r * Vector3::new(bite - h.depth, centre, 0.0);
        let mut bite = p.initial_bite;
        let mut m = 1;
        loop {
            let next = p.initial_bite + m as f64 * p.deepen_step;
            if next > h.depth + 1e-9 || min_x_all < next - h.depth || min_x_slots < next {
                break;
            }
            // The table is not in the cloud, so free slots alone would push the fingers into it;
            // the hand stops where it would touch the table, as a real hand moving in would.
            if !clears_table(&r, &origin_at(next), p) {
                break;
            }
            bite = next;
            m += 1;
        }
        let top = bite;
        let bottom = bite - h.depth;
        let mut y_min = f64::INFINITY;
        let mut y_max = f64::NEG_INFINITY;
        for q in &slab {
            if q[0] > bottom && q[0] < top && q[1] > left_inner && q[1] < right_inner {
                y_min = y_min.min(q[1]);
                y_max = y_max.max(q[1]);
            }
        }
        if y_min > y_max {
            continue;
        }
        let width = y_max - y_min;
        if width < p.min_width || width > p.max_width {
            continue;
        }
        let origin = origin_at(bite);
        if !clears_table(&r, &origin, p) {
            continue;
        }
        if p.check_cloud_collision && hits_cloud(tree, &r, &origin, &s, p) {
            continue;
        }
        let hand = Hand {
            rotation: r,
            origin,
            width,
            sample: sample_pos,
            orientation: k as u16,
            family: lip as u8,
            bite,
            is_twin: false,
        };
        let twin = hand.twin();
        // The twin's boxes are the same set of boxes mirrored through the approach axis, so the
        // table and collision checks above hold for it too.
        hands.push(hand);
        hands.push(twin);
    }
    hands
}

/// Hand search over given frames (steps 4–9) on an already voxelized search cloud.
/// `point_index[s]` is the cloud index of sample s (it seeds the family choice).
pub fn hand_search(
    search_cloud: &KdTree,
    frames: &[LocalFrame],
    point_index: &[usize],
    seed: u64,
    p: &CandidateParams,
) -> Result<Vec<Hand>> {
    p.validate()?;
    if frames.len() != point_index.len() {
        return Err(GeomError::invalid(
            "sample_point_index",
            format!(
                "has {} entries for {} frames",
                point_index.len(),
                frames.len()
            ),
        ));
    }
    let per_sample: Vec<Vec<Hand>> = frames
        .par_iter()
        .enumerate()
        .map_init(Vec::new, |nbrs, (pos, f)| {
            search_sample(search_cloud, f, pos, point_index[pos], seed, p, nbrs)
        })
        .collect();
    Ok(per_sample.into_iter().flatten().collect())
}

/// The whole sampler: draw, filter, local frames, 3 mm search cloud, hand search, twins.
/// `points` and `normals` are the processed (cropped, voxelized) cloud.
pub fn sample_grasp_candidates(
    points: &[[f32; 3]],
    normals: &[[f32; 3]],
    seed: u64,
    p: &CandidateParams,
) -> Result<Candidates> {
    p.validate()?;
    validate::points("points", points, 1)?;
    validate::points("normals", normals, 0)?;
    if normals.len() != points.len() {
        return Err(GeomError::invalid(
            "normals",
            format!("has {} rows for {} points", normals.len(), points.len()),
        ));
    }
    let tree = KdTree::from_f32(points);
    let drawn = draw_samples(points.len(), p.n_samples, seed);
    let kept = filter_samples(&tree, &drawn, p.min_neighbours, p.neighbour_radius);
    let frames = local_frames(&tree, normals, &kept, p.frame_radius);
    let (samples, frames): (Vec<usize>, Vec<LocalFrame>) = kept
        .iter()
        .zip(frames)
        .filter_map(|(&i, f)| f.map(|f| (i, f)))
        .unzip();
    let search = voxelize(points, &vec![1u8; points.len()], p.search_voxel)?;
    let search_tree = KdTree::from_f32(&search.points);
    let hands = hand_search(&search_tree, &frames, &samples, seed, p)?;
    Ok(Candidates {
        hands,
        samples,
        frames,
    })
}
