//! Virtual depth camera: ray casting pinhole images against posed triangle meshes
//! (docs/ALGORITHMS.md §1) with parry's BVH-accelerated `TriMesh`, and an optional ground plane
//! (the table top) intersected in closed form.

use crate::camera::{CameraPose, Intrinsics};
use crate::error::{GeomError, Result};
use crate::rng;
use nalgebra::{Matrix3, Point3, Vector3};
use parry3d::partitioning::BvhNode;
use parry3d::query::{Ray, RayCast};
use parry3d::shape::TriMesh;
use rayon::prelude::*;

/// A mesh given to [`Scene::new`]: vertices (mesh frame, metres), triangles, `T_world_mesh` (row-major).
pub type PosedMesh<'a> = (&'a [[f32; 3]], &'a [[u32; 3]], [[f64; 4]; 4]);

/// The table top as a ray-cast surface: the square `|x|, |y| ≤ half_extent_m` of the plane
/// `z = z_m` (world frame, metres). Both sides count, like triangles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundPlane {
    /// Height of the table top, metres.
    pub z_m: f64,
    /// Half the side of the square table top centred on the world origin, metres (may be infinite).
    pub half_extent_m: f64,
}

/// A scene of triangle meshes placed in the world, ready for ray casting.
pub struct Scene {
    meshes: Vec<TriMesh>,
    /// World AABB of each mesh, padded so that the slab test never rejects a ray parry would hit.
    bounds: Vec<Bounds>,
    plane: Option<GroundPlane>,
}

/// A padded axis-aligned box, metres.
#[derive(Debug, Clone, Copy)]
struct Bounds {
    lo: [f64; 3],
    hi: [f64; 3],
}

/// A world ray prepared once for all meshes: parry's `f32` ray with the reciprocals of its
/// direction (for the BVH node tests), and the `f64` origin and inverse direction used by the
/// mesh slab tests.
struct PreparedRay {
    ray: Ray,
    /// `1 / ray.dir[i]` in `f32`, exactly as parry's AABB test computes it.
    denom: [f32; 3],
    origin: [f64; 3],
    inv_dir: [f64; 3],
}

impl PreparedRay {
    fn new(origin: &Vector3<f64>, dir: &Vector3<f64>) -> Self {
        let ray = Ray::new(
            Point3::new(origin.x as f32, origin.y as f32, origin.z as f32),
            Vector3::new(dir.x as f32, dir.y as f32, dir.z as f32),
        );
        PreparedRay {
            denom: [1.0 / ray.dir.x, 1.0 / ray.dir.y, 1.0 / ray.dir.z],
            ray,
            origin: [origin.x, origin.y, origin.z],
            inv_dir: [1.0 / dir.x, 1.0 / dir.y, 1.0 / dir.z],
        }
    }

    /// parry's BVH node cost for a ray cast, `Aabb::cast_local_ray(ray, max_t, solid = true)`
    /// or `f32::MAX` for a miss, with the same `f32` operations in the same order (so the same
    /// value) but with the reciprocals computed once per ray instead of per node and axis.
    #[inline]
    fn node_entry(&self, node: &BvhNode, max_t: f32) -> f32 {
        let (mins, maxs) = (node.mins(), node.maxs());
        let mut tmin = 0.0f32;
        let mut tmax = max_t;
        for i in 0..3 {
            let o = self.ray.origin[i];
            if self.ray.dir[i] == 0.0 {
                if o < mins[i] || o > maxs[i] {
                    return f32::MAX;
                }
            } else {
                let mut near = (mins[i] - o) * self.denom[i];
                let mut far = (maxs[i] - o) * self.denom[i];
                if near > far {
                    std::mem::swap(&mut near, &mut far);
                }
                tmin = tmin.max(near);
                tmax = tmax.min(far);
                if tmin > tmax {
                    return f32::MAX;
                }
            }
        }
        tmin
    }
}

/// First hit of `ray` on `mesh` with `t < max_t`, exactly as `TriMesh::cast_local_ray(ray, max_t,
/// false)` (the same best-first BVH search, node costs and triangle tests), only faster.
#[inline]
fn cast_mesh(mesh: &TriMesh, ray: &PreparedRay, max_t: f32) -> Option<f32> {
    let (_, t) = mesh.bvh().find_best(
        max_t,
        |node: &BvhNode, best: f32| ray.node_entry(node, best),
        |triangle: u32, best: f32| {
            mesh.triangle(triangle)
                .cast_local_ray(&ray.ray, best, false)
        },
    )?;
    (t < max_t).then_some(t)
}

impl Bounds {
    /// The world AABB of `points`, padded by 0.1 mm plus 1e-5 of each coordinate's magnitude:
    /// far more than the float32 rounding of parry's ray (about 1e-7 relative), so the test
    /// below only rejects rays that parry would report as misses.
    fn around(points: &[Point3<f32>]) -> Self {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for d in 0..3 {
                lo[d] = lo[d].min(p[d] as f64);
                hi[d] = hi[d].max(p[d] as f64);
            }
        }
        for d in 0..3 {
            lo[d] -= 1e-4 + 1e-5 * lo[d].abs();
            hi[d] += 1e-4 + 1e-5 * hi[d].abs();
        }
        Bounds { lo, hi }
    }

    /// True when the ray may meet the box for some `t ∈ [0, max_t]` (slab test).
    #[inline]
    fn may_hit(&self, ray: &PreparedRay, max_t: f64) -> bool {
        let (mut t0, mut t1) = (0.0f64, max_t);
        for d in 0..3 {
            let o = ray.origin[d];
            let inv = ray.inv_dir[d];
            if inv.is_infinite() {
                // Parallel to the slab (direction component ±0): inside it or never.
                if o < self.lo[d] || o > self.hi[d] {
                    return false;
                }
                continue;
            }
            let a = (self.lo[d] - o) * inv;
            let b = (self.hi[d] - o) * inv;
            let (near, far) = if a <= b { (a, b) } else { (b, a) };
            t0 = t0.max(near);
            t1 = t1.min(far);
            if t0 > t1 {
                return false;
            }
        }
        true
    }
}

impl GroundPlane {
    /// Checks that the height is finite and the half extent positive (infinity allowed).
    pub fn validate(&self) -> Result<()> {
        crate::validate::finite("table_z", self.z_m)?;
        if self.half_extent_m.is_nan() || self.half_extent_m <= 0.0 {
            return Err(GeomError::invalid(
                "table_half_extent",
                format!("must be > 0, got {}", self.half_extent_m),
            ));
        }
        Ok(())
    }

    /// Ray parameter `t ∈ (0, max_t]` where `origin + t·dir` meets the table top, in `f64`.
    #[inline]
    pub fn cast(&self, origin: &Vector3<f64>, dir: &Vector3<f64>, max_t: f64) -> Option<f64> {
        if dir.z == 0.0 {
            return None;
        }
        let t = (self.z_m - origin.z) / dir.z;
        if !(t > 0.0 && t <= max_t) {
            return None;
        }
        let x = origin.x + t * dir.x;
        let y = origin.y + t * dir.y;
        (x.abs() <= self.half_extent_m && y.abs() <= self.half_extent_m).then_some(t)
    }
}

/// Depth images and the world-frame points they contain.
#[derive(Debug, Clone, Default)]
pub struct DepthViews {
    /// `views × height × width` depths along each camera's optical axis, metres; 0 = no return.
    pub depth: Vec<f32>,
    /// World-frame points of every return, view by view, row-major.
    pub points: Vec<[f32; 3]>,
    /// View index of each point.
    pub view_index: Vec<u8>,
    /// Index of the mesh each point lies on.
    pub mesh_index: Vec<u32>,
}

impl Scene {
    /// Builds a scene from meshes given as `(vertices, triangles, T_world_mesh)`.
    /// Each mesh must have finite vertices, in-range indices and at least one triangle of
    /// non-zero area; zero-area triangles are dropped.
    pub fn new(meshes: &[PosedMesh<'_>]) -> Result<Self> {
        if meshes.is_empty() {
            return Err(GeomError::invalid(
                "meshes",
                "the scene needs at least one mesh",
            ));
        }
        let built = meshes
            .iter()
            .enumerate()
            .map(|(m, (vertices, triangles, pose))| build_mesh(m, vertices, triangles, pose))
            .collect::<Result<Vec<_>>>()?;
        let bounds = built.iter().map(|m| Bounds::around(m.vertices())).collect();
        Ok(Scene {
            meshes: built,
            bounds,
            plane: None,
        })
    }

    /// Adds the table top as a ray-cast surface; its hits get mesh index [`Scene::len`].
    pub fn with_ground_plane(mut self, plane: GroundPlane) -> Result<Self> {
        plane.validate()?;
        self.plane = Some(plane);
        Ok(self)
    }

    /// The ground plane, if any.
    pub fn ground_plane(&self) -> Option<&GroundPlane> {
        self.plane.as_ref()
    }

    /// Number of meshes (the ground plane not counted).
    pub fn len(&self) -> usize {
        self.meshes.len()
    }

    /// True when the scene has no mesh (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.meshes.is_empty()
    }

    /// First hit of a world ray `origin + t·dir`, `t ∈ (0, max_t]`: `(t, mesh index)`.
    /// The ground plane, if any, has index [`Scene::len`] and loses exact ties to meshes.
    pub fn cast(
        &self,
        origin: &Vector3<f64>,
        dir: &Vector3<f64>,
        max_t: f64,
    ) -> Option<(f64, u32)> {
        let ray = PreparedRay::new(origin, dir);
        let mut best: Option<(f64, u32)> = None;
        let mut limit = max_t as f32;
        for (m, (mesh, bounds)) in self.meshes.iter().zip(&self.bounds).enumerate() {
            // Most rays of an isolation scene miss the object: a slab test is far cheaper than
            // parry's traversal, and only skips meshes parry would miss (bounds are padded).
            if !bounds.may_hit(&ray, limit as f64) {
                continue;
            }
            if let Some(t) = cast_mesh(mesh, &ray, limit) {
                if t > 0.0 && best.is_none_or(|(b, _)| (t as f64) < b) {
                    best = Some((t as f64, m as u32));
                    limit = t;
                }
            }
        }
        if let Some(plane) = &self.plane {
            if let Some(t) = plane.cast(origin, dir, max_t) {
                if best.is_none_or(|(b, _)| t < b) {
                    best = Some((t, self.meshes.len() as u32));
                }
            }
        }
        best
    }

    /// Renders depth images from every camera. `noise_std_m` adds seeded Gaussian depth noise.
    pub fn render(
        &self,
        intrinsics: &Intrinsics,
        cameras: &[CameraPose],
        max_depth_m: f64,
        noise_std_m: f64,
        seed: u64,
    ) -> Result<DepthViews> {
        intrinsics.validate()?;
        if cameras.is_empty() {
            return Err(GeomError::invalid(
                "camera_poses",
                "at least one camera is needed",
            ));
        }
        if cameras.len() > 8 {
            return Err(GeomError::invalid(
                "camera_poses",
                format!(
                    "at most 8 views are supported (view masks are 8 bits), got {}",
                    cameras.len()
                ),
            ));
        }
        if !(max_depth_m.is_finite() && max_depth_m > 0.0) {
            return Err(GeomError::invalid(
                "max_depth",
                format!("must be finite and > 0, got {max_depth_m}"),
            ));
        }
        if !(noise_std_m.is_finite() && noise_std_m >= 0.0) {
            return Err(GeomError::invalid(
                "noise_std",
                format!("must be finite and >= 0, got {noise_std_m}"),
            ));
        }
        let (w, h) = (intrinsics.width, intrinsics.height);
        let mut out = DepthViews {
            depth: vec![0.0; cameras.len() * w * h],
            ..Default::default()
        };
        // Per pixel: (depth, world point, mesh index), mesh index u32::MAX for no return.
        let mut pixels = vec![(0.0f32, [0.0f32; 3], u32::MAX); w * h];
        for (view, cam) in cameras.iter().enumerate() {
            // Rows in parallel; each pixel is independent (the noise is a counter-based hash of
            // its index), so the result does not depend on the number of threads.
            pixels.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
                for (u, px) in row.iter_mut().enumerate() {
                    *px = (0.0, [0.0; 3], u32::MAX);
                    let dir = cam.rotation * intrinsics.pixel_ray(v, u);
                    let Some((mut t, mesh)) = self.cast(&cam.origin, &dir, max_depth_m) else {
                        continue;
                    };
                    if noise_std_m > 0.0 {
                        let k = (view * w * h + v * w + u) as u64;
                        t += noise_std_m * rng::normal(seed, rng::STREAM_DEPTH_NOISE, k);
                        if t <= 0.0 {
                            continue;
                        }
                    }
                    let p = cam.origin + dir * t;
                    *px = (t as f32, [p.x as f32, p.y as f32, p.z as f32], mesh);
                }
            });
            let image = &mut out.depth[view * w * h..(view + 1) * w * h];
            for (d, &(t, p, mesh)) in image.iter_mut().zip(&pixels) {
                if mesh == u32::MAX {
                    continue;
                }
                *d = t;
                out.points.push(p);
                out.view_index.push(view as u8);
                out.mesh_index.push(mesh);
            }
        }
        Ok(out)
    }
}

fn build_mesh(
    m: usize,
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    pose: &[[f64; 4]; 4],
) -> Result<TriMesh> {
    let name = || format!("meshes[{m}]");
    crate::validate::rigid("mesh_poses", pose).map_err(|e| GeomError::DegenerateMesh {
        arg: name(),
        msg: format!("bad pose: {e}"),
    })?;
    if vertices.is_empty() || triangles.is_empty() {
        return Err(GeomError::DegenerateMesh {
            arg: name(),
            msg: format!(
                "has {} vertices and {} triangles; both must be > 0",
                vertices.len(),
                triangles.len()
            ),
        });
    }
    if let Some(i) = vertices
        .iter()
        .position(|v| !v.iter().all(|c| c.is_finite()))
    {
        return Err(GeomError::DegenerateMesh {
            arg: name(),
            msg: format!("vertex {i} is not finite"),
        });
    }
    let n = vertices.len() as u32;
    if let Some(t) = triangles.iter().position(|tri| tri.iter().any(|&i| i >= n)) {
        return Err(GeomError::DegenerateMesh {
            arg: name(),
            msg: format!("triangle {t} indexes a vertex >= {n}"),
        });
    }
    let r = Matrix3::from_fn(|i, j| pose[i][j]);
    let tr = Vector3::new(pose[0][3], pose[1][3], pose[2][3]);
    let world: Vec<Point3<f32>> = vertices
        .iter()
        .map(|v| {
            let p = r * Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64) + tr;
            Point3::new(p.x as f32, p.y as f32, p.z as f32)
        })
        .collect();
    let kept: Vec<[u32; 3]> = triangles
        .iter()
        .copied()
        .filter(|t| {
            let (a, b, c) = (
                world[t[0] as usize],
                world[t[1] as usize],
                world[t[2] as usize],
            );
            (b - a).cross(&(c - a)).norm() > 1e-12
        })
        .collect();
    if kept.is_empty() {
        return Err(GeomError::DegenerateMesh {
            arg: name(),
            msg: "every triangle has zero area".into(),
        });
    }
    TriMesh::new(world, kept).map_err(|e| GeomError::DegenerateMesh {
        arg: name(),
        msg: format!("{e:?}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::look_at;

    fn quad(z: f32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        (
            vec![
                [-1.0, -1.0, z],
                [1.0, -1.0, z],
                [1.0, 1.0, z],
                [-1.0, 1.0, z],
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
    }

    #[test]
    fn looking_down_at_a_plane_gives_its_distance_as_depth() {
        let (v, f) = quad(0.0);
        let id = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let scene = Scene::new(&[(&v, &f, id)]).unwrap();
        let cam = look_at([0.0, -0.3, 0.5], [0.0, 0.0, 0.0]).unwrap();
        let intr = Intrinsics {
            width: 16,
            height: 12,
            fx: 20.0,
            fy: 20.0,
            cx: 8.0,
            cy: 6.0,
        };
        let views = scene.render(&intr, &[cam], 5.0, 0.0, 0).unwrap();
        assert_eq!(views.points.len(), 16 * 12);
        for p in &views.points {
            assert!(p[2].abs() < 1e-5, "{p:?}");
        }
    }

    #[test]
    fn nearer_mesh_occludes_the_farther_one() {
        let (v0, f0) = quad(0.0);
        let (v1, f1) = quad(0.2);
        let id = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let scene = Scene::new(&[(&v0, &f0, id), (&v1, &f1, id)]).unwrap();
        let cam = look_at([0.0, -0.01, 1.0], [0.0, 0.0, 0.0]).unwrap();
        let views = scene
            .render(&Intrinsics::PAPER, &[cam], 5.0, 0.0, 0)
            .unwrap();
        assert!(views.mesh_index.iter().all(|&m| m == 1));
    }

    const ID: [[f64; 4]; 4] = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];

    #[test]
    fn ground_plane_matches_a_table_quad_and_takes_the_next_mesh_index() {
        // A small object above a 0.3 m table, seen from above so that the table edges are in view.
        let (obj_v, obj_f) = quad(0.0);
        let obj_v: Vec<[f32; 3]> = obj_v
            .iter()
            .map(|p| [p[0] * 0.02, p[1] * 0.02, 0.05])
            .collect();
        let (mut tv, tf) = quad(0.0);
        for p in &mut tv {
            p[0] *= 0.3;
            p[1] *= 0.3;
        }
        let cams = [look_at([0.05, -0.02, 0.6], [0.0, 0.0, 0.0]).unwrap()];
        let intr = Intrinsics {
            width: 40,
            height: 30,
            fx: 20.0,
            fy: 20.0,
            cx: 20.0,
            cy: 15.0,
        };
        let with_mesh = Scene::new(&[(&obj_v, &obj_f, ID), (&tv, &tf, ID)])
            .unwrap()
            .render(&intr, &cams, 5.0, 0.0, 0)
            .unwrap();
        let plane = GroundPlane {
            z_m: 0.0,
            half_extent_m: 0.3,
        };
        let with_plane = Scene::new(&[(&obj_v, &obj_f, ID)])
            .unwrap()
            .with_ground_plane(plane)
            .unwrap()
            .render(&intr, &cams, 5.0, 0.0, 0)
            .unwrap();
        assert_eq!(with_mesh.mesh_index, with_plane.mesh_index);
        assert!(with_plane.mesh_index.contains(&0) && with_plane.mesh_index.contains(&1));
        // Some pixels see past the table edge.
        assert!(with_plane.depth.contains(&0.0));
        for (a, b) in with_mesh.depth.iter().zip(&with_plane.depth) {
            assert!((a - b).abs() < 1e-6, "{a} {b}");
        }
    }

    #[test]
    fn replica_of_parrys_search_gives_the_same_bits() {
        // A UV sphere seen by a full camera: hits, misses and rays grazing shared edges.
        let (rings, segments) = (12usize, 20usize);
        let mut v = vec![[0.0f32, 0.0, 0.1]];
        for r in 1..rings {
            let polar = std::f32::consts::PI * r as f32 / rings as f32;
            for s in 0..segments {
                let az = 2.0 * std::f32::consts::PI * s as f32 / segments as f32;
                let (x, y) = (polar.sin() * az.cos(), polar.sin() * az.sin());
                v.push([0.05 * x, 0.05 * y, 0.05 + 0.05 * polar.cos()]);
            }
        }
        v.push([0.0, 0.0, 0.0]);
        let ring = |r: usize, s: usize| (1 + (r - 1) * segments + s % segments) as u32;
        let mut f = Vec::new();
        for s in 0..segments {
            f.push([0, ring(1, s), ring(1, s + 1)]);
            f.push([
                v.len() as u32 - 1,
                ring(rings - 1, s + 1),
                ring(rings - 1, s),
            ]);
            for r in 1..rings - 1 {
                f.push([ring(r, s), ring(r + 1, s), ring(r + 1, s + 1)]);
                f.push([ring(r, s), ring(r + 1, s + 1), ring(r, s + 1)]);
            }
        }
        let scene = Scene::new(&[(&v, &f, ID)]).unwrap();
        let intr = Intrinsics::PAPER;
        let mut hits = 0;
        for eye in [[0.35, 0.0, 0.35], [0.0, -0.4, 0.2], [-0.3, 0.1, 0.4]] {
            let cam = look_at(eye, [0.0, 0.0, 0.05]).unwrap();
            for row in 0..intr.height {
                for col in 0..intr.width {
                    let dir = cam.rotation * intr.pixel_ray(row, col);
                    let ray = PreparedRay::new(&cam.origin, &dir);
                    let parry = scene.meshes[0].cast_local_ray(&ray.ray, 10.0, false);
                    let ours = cast_mesh(&scene.meshes[0], &ray, 10.0);
                    assert_eq!(parry.map(f32::to_bits), ours.map(f32::to_bits));
                    hits += parry.is_some() as usize;
                }
            }
        }
        assert!(hits > 3000, "{hits}");
    }

    #[test]
    fn ground_plane_needs_a_positive_extent() {
        let (v, f) = quad(0.1);
        for half_extent_m in [0.0, -1.0, f64::NAN] {
            let plane = GroundPlane {
                z_m: 0.0,
                half_extent_m,
            };
            let scene = Scene::new(&[(&v, &f, ID)]).unwrap();
            assert!(scene.with_ground_plane(plane).is_err());
        }
        let plane = GroundPlane {
            z_m: f64::INFINITY,
            half_extent_m: 1.0,
        };
        let scene = Scene::new(&[(&v, &f, ID)]).unwrap();
        assert!(scene.with_ground_plane(plane).is_err());
    }

    #[test]
    fn slab_test_accepts_every_ray_parry_hits() {
        // Rays through a small box mesh from many directions, including axis-parallel ones.
        let v = vec![
            [-0.01, -0.01, 0.0],
            [0.01, -0.01, 0.0],
            [0.01, 0.01, 0.0],
            [-0.01, 0.01, 0.0],
            [0.0, 0.0, 0.02],
        ];
        let f = vec![
            [0, 1, 4],
            [1, 2, 4],
            [2, 3, 4],
            [3, 0, 4],
            [0, 1, 2],
            [0, 2, 3],
        ];
        let scene = Scene::new(&[(&v, &f, ID)]).unwrap();
        let mut hits = 0;
        for i in 0..400 {
            let a = i as f64 * 0.37;
            let origin = Vector3::new(0.3 * a.cos(), 0.3 * a.sin(), 0.1 * (i % 7) as f64 - 0.3);
            let target = Vector3::new(
                0.012 * (i % 5) as f64 - 0.024,
                0.012 * (i % 3) as f64 - 0.012,
                0.005 * (i % 4) as f64,
            );
            let mut dir = target - origin;
            if i % 10 == 0 {
                dir.z = 0.0;
            }
            let ray = PreparedRay::new(&origin, &dir);
            let parry = scene.meshes[0].cast_local_ray(&ray.ray, 10.0, false);
            // The replica of parry's search gives the same bits.
            let ours = cast_mesh(&scene.meshes[0], &ray, 10.0);
            assert_eq!(parry.map(f32::to_bits), ours.map(f32::to_bits), "ray {i}");
            if parry.is_some() {
                hits += 1;
                assert!(scene.bounds[0].may_hit(&ray, 10.0), "ray {i}");
            }
        }
        assert!(hits > 50, "{hits}");
    }

    #[test]
    fn degenerate_meshes_are_rejected_by_name() {
        let id = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let v = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        let f = vec![[0u32, 1, 2]];
        let err = Scene::new(&[(&v, &f, id)]).err().unwrap();
        assert!(err.to_string().contains("meshes[0]"), "{err}");
        let f_bad = vec![[0u32, 1, 7]];
        assert!(Scene::new(&[(&v, &f_bad, id)]).is_err());
    }
}
