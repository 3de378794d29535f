//! A static k-d tree over 3-D points for k-nearest-neighbour and radius queries.
//!
//! Results are exact and deterministic: distances are computed as `dx² + dy² + dz²` in `f64`
//! (the same expression the NumPy reference uses), ties are broken by point index, and radius
//! queries return indices in increasing order.

const LEAF_SIZE: usize = 16;

/// Depth of the fixed traversal stacks: a median-split tree over < 2^40 points is < 40 levels
/// deep, and a depth-first traversal holds at most two entries per level.
const STACK: usize = 128;

#[derive(Debug, Clone)]
struct Node {
    /// Range of `order` covered by this node.
    start: usize,
    end: usize,
    lo: [f64; 3],
    hi: [f64; 3],
    /// Children, or `usize::MAX` for a leaf.
    left: usize,
    right: usize,
}

/// A k-d tree over a fixed set of points.
#[derive(Debug, Clone)]
pub struct KdTree {
    points: Vec<[f64; 3]>,
    order: Vec<usize>,
    /// `points` permuted into `order`, so that a leaf's points are contiguous in memory.
    sorted: Vec<[f64; 3]>,
    nodes: Vec<Node>,
}

/// Squared distance, in the fixed evaluation order shared with the reference.
#[inline]
pub fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let dz = a[2] - b[2];
    dx * dx + dy * dy + dz * dz
}

impl KdTree {
    /// Builds the tree; `points` may be empty.
    pub fn new(points: Vec<[f64; 3]>) -> Self {
        let order: Vec<usize> = (0..points.len()).collect();
        let mut tree = KdTree {
            points,
            order,
            sorted: Vec::new(),
            nodes: Vec::new(),
        };
        if !tree.points.is_empty() {
            let n = tree.points.len();
            tree.build(0, n);
        }
        tree.sorted = tree.order.iter().map(|&i| tree.points[i]).collect();
        tree
    }

    /// Builds from `f32` points.
    pub fn from_f32(points: &[[f32; 3]]) -> Self {
        Self::new(
            points
                .iter()
                .map(|p| [p[0] as f64, p[1] as f64, p[2] as f64])
                .collect(),
        )
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when the tree holds no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The point with index `i`.
    pub fn point(&self, i: usize) -> &[f64; 3] {
        &self.points[i]
    }

    /// Point indices in tree order (leaf by leaf): consecutive entries are spatially close, which
    /// makes it a good order for querying every point of the tree in turn.
    pub fn tree_order(&self) -> &[usize] {
        &self.order
    }

    fn build(&mut self, start: usize, end: usize) -> usize {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &i in &self.order[start..end] {
            let p = &self.points[i];
            for d in 0..3 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        let id = self.nodes.len();
        self.nodes.push(Node {
            start,
            end,
            lo,
            hi,
            left: usize::MAX,
            right: usize::MAX,
        });
        if end - start > LEAF_SIZE {
            let axis = (0..3)
                .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
                .unwrap_or(0);
            let mid = start + (end - start) / 2;
            let pts = &self.points;
            self.order[start..end].select_nth_unstable_by(mid - start, |&a, &b| {
                pts[a][axis].total_cmp(&pts[b][axis]).then(a.cmp(&b))
            });
            let left = self.build(start, mid);
            let right = self.build(mid, end);
            self.nodes[id].left = left;
            self.nodes[id].right = right;
        }
        id
    }

    /// Squared distance from `q` to the node's box (0 inside); branch-free per axis.
    #[inline]
    fn box_dist2(node: &Node, q: &[f64; 3]) -> f64 {
        let mut s = 0.0;
        for ((&c, &lo), &hi) in q.iter().zip(&node.lo).zip(&node.hi) {
            let v = (lo - c).max(c - hi).max(0.0);
            s += v * v;
        }
        s
    }

    /// Squared distance from `q` to the farthest corner of the node's box.
    #[inline]
    fn box_max_dist2(node: &Node, q: &[f64; 3]) -> f64 {
        let mut s = 0.0;
        for ((&c, &lo), &hi) in q.iter().zip(&node.lo).zip(&node.hi) {
            let v = (c - lo).abs().max((hi - c).abs());
            s += v * v;
        }
        s
    }

    /// Indices of all points with squared distance `≤ r²` from `q`, in increasing index order.
    pub fn within_radius(&self, q: &[f64; 3], r: f64, out: &mut Vec<usize>) {
        self.within_radius_unsorted(q, r, out);
        out.sort_unstable();
    }

    /// Like [`KdTree::within_radius`] but in the tree's (deterministic) traversal order, which
    /// saves the sort where the order does not matter.
    pub fn within_radius_unsorted(&self, q: &[f64; 3], r: f64, out: &mut Vec<usize>) {
        out.clear();
        if self.nodes.is_empty() {
            return;
        }
        self.for_each_within_radius(q, r, |i, _| out.push(i));
    }

    /// Calls `f(index, point)` for every point with squared distance `≤ r²` from `q`, in the
    /// tree's deterministic traversal order, without collecting indices (hot loops).
    #[inline]
    pub fn for_each_within_radius(
        &self,
        q: &[f64; 3],
        r: f64,
        mut f: impl FnMut(usize, &[f64; 3]),
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let r2 = r * r;
        let mut stack = [0usize; STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top]];
            if Self::box_dist2(node, q) > r2 {
                continue;
            }
            if node.left == usize::MAX {
                let range = node.start..node.end;
                for (&i, p) in self.order[range.clone()].iter().zip(&self.sorted[range]) {
                    if dist2(p, q) <= r2 {
                        f(i, p);
                    }
                }
            } else {
                stack[top] = node.left;
                stack[top + 1] = node.right;
                top += 2;
            }
        }
    }

    /// True when `pred` holds for some point with squared distance `≤ r²` from `q`; stops at the
    /// first such point.
    pub fn any_within_radius(
        &self,
        q: &[f64; 3],
        r: f64,
        pred: impl FnMut(&[f64; 3]) -> bool,
    ) -> bool {
        self.any_within_radius_outside(q, r, q, -1.0, pred)
    }

    /// Like [`KdTree::any_within_radius`] but ignoring every point within `inner_r` of `inner`
    /// (squared distance `≤ inner_r²`); whole subtrees inside that ball are skipped.
    pub fn any_within_radius_outside(
        &self,
        q: &[f64; 3],
        r: f64,
        inner: &[f64; 3],
        inner_r: f64,
        mut pred: impl FnMut(&[f64; 3]) -> bool,
    ) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let r2 = r * r;
        let inner_r2 = if inner_r < 0.0 {
            -1.0
        } else {
            inner_r * inner_r
        };
        let mut stack = [0usize; STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top]];
            if Self::box_dist2(node, q) > r2 || Self::box_max_dist2(node, inner) <= inner_r2 {
                continue;
            }
            if node.left == usize::MAX {
                for p in &self.sorted[node.start..node.end] {
                    if dist2(p, q) <= r2 && dist2(p, inner) > inner_r2 && pred(p) {
                        return true;
                    }
                }
            } else {
                stack[top] = node.left;
                stack[top + 1] = node.right;
                top += 2;
            }
        }
        false
    }

    /// Number of points with squared distance `≤ r²` from `q`.
    pub fn count_within_radius(&self, q: &[f64; 3], r: f64) -> usize {
        if self.nodes.is_empty() {
            return 0;
        }
        let mut count = 0;
        self.for_each_within_radius(q, r, |_, _| count += 1);
        count
    }

    /// The `k` nearest points to `q` as `(squared distance, index)`, sorted by distance then index.
    /// Returns all points when fewer than `k` exist.
    pub fn nearest(&self, q: &[f64; 3], k: usize, out: &mut Vec<(f64, usize)>) {
        out.clear();
        if self.nodes.is_empty() || k == 0 {
            return;
        }
        // `out` is kept sorted by (distance, index); k is small (≈ 30), so insertion into a short
        // array beats a heap. Stack entries carry their box distance, computed once.
        let mut stack = [(0.0f64, 0usize); STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (bound, id) = stack[top];
            if out.len() == k && bound > out[k - 1].0 {
                continue;
            }
            let node = &self.nodes[id];
            if node.left == usize::MAX {
                let range = node.start..node.end;
                for (&i, p) in self.order[range.clone()].iter().zip(&self.sorted[range]) {
                    let d = dist2(p, q);
                    if out.len() == k {
                        let worst = out[k - 1];
                        if d > worst.0 || (d == worst.0 && i > worst.1) {
                            continue;
                        }
                        out.pop();
                    }
                    // Shift larger entries up from the end: new neighbours mostly land near it.
                    let mut pos = out.len();
                    while pos > 0 {
                        let e = out[pos - 1];
                        if e.0 < d || (e.0 == d && e.1 < i) {
                            break;
                        }
                        pos -= 1;
                    }
                    out.insert(pos, (d, i));
                }
            } else {
                // Visit the nearer child first so the bound tightens early.
                let (a, b) = (node.left, node.right);
                let da = Self::box_dist2(&self.nodes[a], q);
                let db = Self::box_dist2(&self.nodes[b], q);
                let (near, far) = if da <= db {
                    ((da, a), (db, b))
                } else {
                    ((db, b), (da, a))
                };
                stack[top] = far;
                stack[top + 1] = near;
                top += 2;
            }
        }
    }

    /// The same neighbours as [`KdTree::nearest`] (the `k` smallest `(squared distance, index)`),
    /// but in the tree's traversal order and found with the help of `bound2`: a squared distance
    /// that at least `k` points lie within, e.g. the largest `dist2(point(j), q)` over any `k`
    /// points j. Only points within `bound2` are collected and the `k` best are selected once,
    /// which is several times cheaper than keeping a sorted list while searching. The order of the
    /// result depends on `q` only, not on `bound2`: pruning removes subtrees without reordering
    /// the others. A `bound2` that is too small is detected and costs one [`KdTree::nearest`].
    pub fn nearest_bounded(
        &self,
        q: &[f64; 3],
        k: usize,
        bound2: f64,
        out: &mut Vec<(f64, usize)>,
        scratch: &mut Vec<u64>,
    ) {
        out.clear();
        if self.nodes.is_empty() || k == 0 {
            return;
        }
        let k = k.min(self.points.len());
        // The branches of this search are unpredictable, so its hot parts are branch-free.
        let mut stack = [0usize; STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top]];
            if node.left == usize::MAX {
                let range = node.start..node.end;
                let mut leaf = [(0.0f64, 0usize); LEAF_SIZE];
                let mut n = 0;
                for (&i, p) in self.order[range.clone()].iter().zip(&self.sorted[range]) {
                    let d = dist2(p, q);
                    leaf[n] = (d, i);
                    n += (d <= bound2) as usize;
                }
                out.extend_from_slice(&leaf[..n]);
            } else {
                // Push only children that may hold points within the bound, the nearer on top.
                let (a, b) = (node.left, node.right);
                let da = Self::box_dist2(&self.nodes[a], q);
                let db = Self::box_dist2(&self.nodes[b], q);
                let ((near, dn), (far, df)) = if da <= db {
                    ((a, da), (b, db))
                } else {
                    ((b, db), (a, da))
                };
                stack[top] = far;
                top += (df <= bound2) as usize;
                stack[top] = near;
                top += (dn <= bound2) as usize;
            }
        }
        if out.len() < k {
            // The bound was not one: the exact sorted search gives a valid one.
            let mut sorted = Vec::with_capacity(k);
            self.nearest(q, k, &mut sorted);
            return self.nearest_bounded(q, k, sorted[k - 1].0, out, scratch);
        }
        if out.len() > k {
            // Distances are >= 0, so their bit patterns order like the values.
            scratch.clear();
            scratch.extend(out.iter().map(|e| e.0.to_bits()));
            let kth = f64::from_bits(*scratch.select_nth_unstable(k - 1).1);
            let below = out.iter().filter(|e| e.0 < kth).count();
            let tied = out.iter().filter(|e| e.0 == kth).count();
            // Keep d < kth, and of the points at exactly kth the lowest indices.
            let last_tied = if below + tied == k {
                usize::MAX
            } else {
                let mut at_kth: Vec<usize> =
                    out.iter().filter(|e| e.0 == kth).map(|e| e.1).collect();
                at_kth.sort_unstable();
                at_kth[k - below - 1]
            };
            let mut kept = 0;
            for r in 0..out.len() {
                let e = out[r];
                out[kept] = e;
                kept += (e.0 < kth || (e.0 == kth && e.1 <= last_tied)) as usize;
            }
            out.truncate(kept);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn brute_knn(pts: &[[f64; 3]], q: &[f64; 3], k: usize) -> Vec<(f64, usize)> {
        let mut all: Vec<(f64, usize)> = pts
            .iter()
            .enumerate()
            .map(|(i, p)| (dist2(p, q), i))
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        all.truncate(k);
        all
    }

    proptest! {
        #[test]
        fn knn_and_radius_match_brute_force(
            raw in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 1..300),
            q in (-1.2f64..1.2, -1.2f64..1.2, -1.2f64..1.2),
            k in 1usize..40,
            r in 0.0f64..1.0,
        ) {
            // Snap to a coarse lattice so that exact distance ties occur.
            let pts: Vec<[f64; 3]> = raw.iter().map(|&(x, y, z)| [(x * 8.0).round() / 8.0, (y * 8.0).round() / 8.0, (z * 8.0).round() / 8.0]).collect();
            let q = [q.0, q.1, q.2];
            let tree = KdTree::new(pts.clone());
            let mut got = Vec::new();
            tree.nearest(&q, k, &mut got);
            let want = brute_knn(&pts, &q, k);
            prop_assert_eq!(&got, &want);
            // Bounded search: the same neighbours, for a valid bound (any k points), a loose one,
            // and one too small (which must fall back).
            let mut scratch = Vec::new();
            let mut bounded = Vec::new();
            let kk = k.min(pts.len());
            let some_k = pts.iter().take(kk).map(|p| dist2(p, &q)).fold(0.0f64, f64::max);
            for bound2 in [some_k, want[kk - 1].0, f64::INFINITY, 0.5 * want[kk - 1].0] {
                tree.nearest_bounded(&q, k, bound2, &mut bounded, &mut scratch);
                let order_free = bounded.clone();
                bounded.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                prop_assert_eq!(&bounded, &want);
                // The traversal order does not depend on the bound.
                let mut again = Vec::new();
                tree.nearest_bounded(&q, k, want[kk - 1].0, &mut again, &mut scratch);
                prop_assert_eq!(&order_free, &again);
            }
            let mut idx = Vec::new();
            tree.within_radius(&q, r, &mut idx);
            let want: Vec<usize> = (0..pts.len()).filter(|&i| dist2(&pts[i], &q) <= r * r).collect();
            prop_assert_eq!(&idx, &want);
            prop_assert_eq!(tree.count_within_radius(&q, r), want.len());
            // Early-exit search outside an inner ball, with a predicate, against brute force.
            let inner = [q[0] + 0.1, q[1], q[2]];
            let pred = |p: &[f64; 3]| p[2] > 0.0;
            let brute = pts.iter().any(|p| dist2(p, &q) <= r * r && dist2(p, &inner) > 0.25 * r * r && pred(p));
            prop_assert_eq!(tree.any_within_radius_outside(&q, r, &inner, 0.5 * r, pred), brute);
            let mut visited = 0;
            tree.for_each_within_radius(&q, r, |_, _| visited += 1);
            prop_assert_eq!(visited, want.len());
        }
    }
}
