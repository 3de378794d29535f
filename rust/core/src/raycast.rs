//! Virtual depth camera: ray casting pinhole images against posed triangle meshes
//! (docs/ALGORITHMS.md §1) with parry's BVH-accelerated `TriMesh`.

use crate::camera::{CameraPose, Intrinsics};
use crate::error::{GeomError, Result};
use crate::rng;
use nalgebra::{Matrix3, Point3, Vector3};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::TriMesh;
use rayon::prelude::*;

/// A mesh given to [`Scene::new`]: vertices (mesh frame, metres), triangles, `T_world_mesh` (row-major).
pub type PosedMesh<'a> = (&'a [[f32; 3]], &'a [[u32; 3]], [[f64; 4]; 4]);

/// A scene of triangle meshes placed in the world, ready for ray casting.
pub struct Scene {
    meshes: Vec<TriMesh>,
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
        Ok(Scene { meshes: built })
    }

    /// Number of meshes.
    pub fn len(&self) -> usize {
        self.meshes.len()
    }

    /// True when the scene has no mesh (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.meshes.is_empty()
    }

    /// First hit of a world ray `origin + t·dir`, `t ∈ (0, max_t]`: `(t, mesh index)`.
    pub fn cast(
        &self,
        origin: &Vector3<f64>,
        dir: &Vector3<f64>,
        max_t: f64,
    ) -> Option<(f64, u32)> {
        let ray = Ray::new(
            Point3::new(origin.x as f32, origin.y as f32, origin.z as f32),
            Vector3::new(dir.x as f32, dir.y as f32, dir.z as f32),
        );
        let mut best: Option<(f64, u32)> = None;
        let mut limit = max_t as f32;
        for (m, mesh) in self.meshes.iter().enumerate() {
            if let Some(t) = mesh.cast_local_ray(&ray, limit, false) {
                if t > 0.0 && best.is_none_or(|(b, _)| (t as f64) < b) {
                    best = Some((t as f64, m as u32));
                    limit = t;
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
        for (view, cam) in cameras.iter().enumerate() {
            let image = &mut out.depth[view * w * h..(view + 1) * w * h];
            // Rows in parallel; each pixel is independent so the result does not depend on threads.
            let rows: Vec<Vec<(f64, u32)>> = (0..h)
                .into_par_iter()
                .map(|v| {
                    (0..w)
                        .map(|u| {
                            let dir = cam.rotation * intrinsics.pixel_ray(v, u);
                            self.cast(&cam.origin, &dir, max_depth_m)
                                .unwrap_or((0.0, u32::MAX))
                        })
                        .collect()
                })
                .collect();
            for (v, row) in rows.iter().enumerate() {
                for (u, &(t0, mesh)) in row.iter().enumerate() {
                    if mesh == u32::MAX {
                        continue;
                    }
                    let mut t = t0;
                    if noise_std_m > 0.0 {
                        let k = (view * w * h + v * w + u) as u64;
                        t += noise_std_m * rng::normal(seed, rng::STREAM_DEPTH_NOISE, k);
                        if t <= 0.0 {
                            continue;
                        }
                    }
                    image[v * w + u] = t as f32;
                    let p = cam.origin + cam.rotation * intrinsics.pixel_ray(v, u) * t;
                    out.points.push([p.x as f32, p.y as f32, p.z as f32]);
                    out.view_index.push(view as u8);
                    out.mesh_index.push(mesh);
                }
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
