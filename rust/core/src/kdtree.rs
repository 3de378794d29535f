//! A static k-d tree over 3-D points for k-nearest-neighbour and radius queries.
//!
//! Results are exact and deterministic: distances are computed as `dx² + dy² + dz²` in `f64`
//! (the same expression the NumPy reference uses), ties are broken by point index, and radius
//! queries return indices in increasing order.

const LEAF_SIZE: usize = 16;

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
            nodes: Vec::new(),
        };
        if !tree.points.is_empty() {
            let n = tree.points.len();
            tree.build(0, n);
        }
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

    #[inline]
    fn box_dist2(node: &Node, q: &[f64; 3]) -> f64 {
        let mut s = 0.0;
        for ((&c, &lo), &hi) in q.iter().zip(&node.lo).zip(&node.hi) {
            let v = if c < lo {
                lo - c
            } else if c > hi {
                c - hi
            } else {
                0.0
            };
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
        let r2 = r * r;
        let mut stack = vec![0usize];
        while let Some(id) = stack.pop() {
            let node = &self.nodes[id];
            if Self::box_dist2(node, q) > r2 {
                continue;
            }
            if node.left == usize::MAX {
                for &i in &self.order[node.start..node.end] {
                    if dist2(&self.points[i], q) <= r2 {
                        out.push(i);
                    }
                }
            } else {
                stack.push(node.left);
                stack.push(node.right);
            }
        }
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
        // A balanced tree over < 2^40 points is < 64 levels deep: a fixed stack suffices.
        let mut stack = [0usize; 128];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top]];
            if Self::box_dist2(node, q) > r2 {
                continue;
            }
            if node.left == usize::MAX {
                for &i in &self.order[node.start..node.end] {
                    let p = &self.points[i];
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
        let mut stack = [0usize; 128];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top]];
            if Self::box_dist2(node, q) > r2 || Self::box_max_dist2(node, inner) <= inner_r2 {
                continue;
            }
            if node.left == usize::MAX {
                for &i in &self.order[node.start..node.end] {
                    let p = &self.points[i];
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
        let r2 = r * r;
        let mut count = 0;
        let mut stack = vec![0usize];
        while let Some(id) = stack.pop() {
            let node = &self.nodes[id];
            if Self::box_dist2(node, q) > r2 {
                continue;
            }
            if node.left == usize::MAX {
                count += self.order[node.start..node.end]
                    .iter()
                    .filter(|&&i| dist2(&self.points[i], q) <= r2)
                    .count();
            } else {
                stack.push(node.left);
                stack.push(node.right);
            }
        }
        count
    }

    /// The `k` nearest points to `q` as `(squared distance, index)`, sorted by distance then index.
    /// Returns all points when fewer than `k` exist.
    pub fn nearest(&self, q: &[f64; 3], k: usize, out: &mut Vec<(f64, usize)>) {
        out.clear();
        if self.nodes.is_empty() || k == 0 {
            return;
        }
        // `out` is kept sorted; k is small (≈ 30), so insertion beats a heap here.
        let mut stack = vec![0usize];
        while let Some(id) = stack.pop() {
            let node = &self.nodes[id];
            let bound = Self::box_dist2(node, q);
            if out.len() == k && bound > out[k - 1].0 {
                continue;
            }
            if node.left == usize::MAX {
                for &i in &self.order[node.start..node.end] {
                    let cand = (dist2(&self.points[i], q), i);
                    if out.len() == k {
                        let worst = out[k - 1];
                        if cand.0 > worst.0 || (cand.0 == worst.0 && cand.1 > worst.1) {
                            continue;
                        }
                    }
                    let pos =
                        out.partition_point(|e| e.0 < cand.0 || (e.0 == cand.0 && e.1 < cand.1));
                    out.insert(pos, cand);
                    if out.len() > k {
                        out.pop();
                    }
                }
            } else {
                // Visit the nearer child first so the bound tightens early.
                let (a, b) = (node.left, node.right);
                let da = Self::box_dist2(&self.nodes[a], q);
                let db = Self::box_dist2(&self.nodes[b], q);
                if da <= db {
                    stack.push(b);
                    stack.push(a);
                } else {
                    stack.push(a);
                    stack.push(b);
                }
            }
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
            prop_assert_eq!(got, brute_knn(&pts, &q, k));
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
