//! PyO3 bindings of `pydesc-core`: array conversion and error mapping, nothing else.
//! Every heavy call releases the GIL. Bad input raises `pydesc._core.GeometryError`
//! (a `ValueError` subclass) whose message names the argument.

use nalgebra::Vector3;
use numpy::ndarray::{Array1, Array2, Array3, Array4};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyReadonlyArray3, PyUntypedArrayMethods,
};
use pydesc_core::camera::{self, CameraPose, Intrinsics};
use pydesc_core::candidates::{self, CandidateParams, Hand, HandGeometry};
use pydesc_core::descriptor::{self, DescriptorParams, Pose, Volume};
use pydesc_core::frames::{self, LocalFrame};
use pydesc_core::kdtree::KdTree;
use pydesc_core::occupancy::OccupancyGrid;
use pydesc_core::{cloud, normals, raycast, validate, GeomError};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

create_exception!(
    _core,
    GeometryError,
    PyValueError,
    "Bad input to the pydesc geometry core; the message names the argument."
);

fn to_py(e: GeomError) -> PyErr {
    GeometryError::new_err(e.to_string())
}

fn arg_err(arg: &str, msg: impl std::fmt::Display) -> PyErr {
    GeometryError::new_err(format!("invalid argument `{arg}`: {msg}"))
}

fn describe(obj: &Bound<'_, PyAny>) -> String {
    let dtype = obj
        .getattr("dtype")
        .map(|d| d.to_string())
        .unwrap_or_else(|_| "?".into());
    let shape = obj
        .getattr("shape")
        .map(|d| d.to_string())
        .unwrap_or_else(|_| "?".into());
    format!(
        "{} with dtype {dtype} and shape {shape}",
        obj.get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_default()
    )
}

/// A C-contiguous array of element type T and `ndim` dimensions, or a GeometryError naming `arg`.
macro_rules! array_arg {
    ($obj:expr, $arr:ty, $arg:expr, $want:expr) => {{
        let obj: &Bound<'_, PyAny> = $obj;
        match obj.cast::<$arr>() {
            Ok(a) => {
                let ro = a.readonly();
                if !ro.is_c_contiguous() {
                    return Err(arg_err(
                        $arg,
                        "array must be C-contiguous (use numpy.ascontiguousarray)",
                    ));
                }
                ro
            }
            Err(_) => {
                return Err(arg_err(
                    $arg,
                    format!("expected {}, got {}", $want, describe(obj)),
                ))
            }
        }
    }};
}

fn points_arg<'py>(obj: &Bound<'py, PyAny>, arg: &str) -> PyResult<PyReadonlyArray2<'py, f32>> {
    let a = array_arg!(obj, PyArray2<f32>, arg, "a float32 array of shape (N, 3)");
    if a.shape()[1] != 3 {
        return Err(arg_err(
            arg,
            format!("expected shape (N, 3), got {:?}", a.shape()),
        ));
    }
    Ok(a)
}

fn as_points<'a>(a: &'a PyReadonlyArray2<'_, f32>) -> &'a [[f32; 3]] {
    let flat = a.as_slice().expect("contiguity checked");
    flat.as_chunks::<3>().0
}

fn poses_arg(obj: &Bound<'_, PyAny>, arg: &'static str) -> PyResult<Vec<[[f64; 4]; 4]>> {
    let a: PyReadonlyArray3<'_, f64> = array_arg!(
        obj,
        PyArray3<f64>,
        arg,
        "a float64 array of shape (M, 4, 4)"
    );
    let s = a.shape();
    if s[1] != 4 || s[2] != 4 {
        return Err(arg_err(arg, format!("expected shape (M, 4, 4), got {s:?}")));
    }
    let flat = a.as_slice().expect("contiguity checked");
    Ok(flat
        .as_chunks::<16>()
        .0
        .iter()
        .map(|m| [0, 1, 2, 3].map(|r| [m[4 * r], m[4 * r + 1], m[4 * r + 2], m[4 * r + 3]]))
        .collect())
}

fn vec3_arg(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vec<[f64; 3]>> {
    let a: PyReadonlyArray2<'_, f64> =
        array_arg!(obj, PyArray2<f64>, arg, "a float64 array of shape (K, 3)");
    if a.shape()[1] != 3 {
        return Err(arg_err(
            arg,
            format!("expected shape (K, 3), got {:?}", a.shape()),
        ));
    }
    Ok(a.as_slice()
        .expect("contiguity checked")
        .as_chunks::<3>()
        .0
        .to_vec())
}

fn intrinsics_arg(t: (usize, usize, f64, f64, f64, f64)) -> PyResult<Intrinsics> {
    let i = Intrinsics {
        width: t.0,
        height: t.1,
        fx: t.2,
        fy: t.3,
        cx: t.4,
        cy: t.5,
    };
    i.validate().map_err(to_py)?;
    Ok(i)
}

fn cameras_arg(obj: &Bound<'_, PyAny>) -> PyResult<Vec<CameraPose>> {
    poses_arg(obj, "camera_poses")?
        .iter()
        .map(|m| CameraPose::from_matrix("camera_poses", m).map_err(to_py))
        .collect()
}

fn matrix_to_array(ms: &[[[f64; 4]; 4]]) -> Array3<f64> {
    Array3::from_shape_fn((ms.len(), 4, 4), |(i, r, c)| ms[i][r][c])
}

fn points_to_array(pts: &[[f32; 3]]) -> Array2<f32> {
    Array2::from_shape_fn((pts.len(), 3), |(i, d)| pts[i][d])
}

/// `T_world_camera` of a camera at `eye` looking at `target` (OpenCV camera axes).
#[pyfunction]
fn look_at<'py>(
    py: Python<'py>,
    eye: [f64; 3],
    target: [f64; 3],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let pose = camera::look_at(eye, target).map_err(to_py)?;
    let m = pose.to_matrix();
    Ok(Array2::from_shape_fn((4, 4), |(r, c)| m[r][c]).into_pyarray(py))
}

/// Camera poses on a circle around `target`: `(V, 4, 4)`.
#[pyfunction]
fn orbit_cameras<'py>(
    py: Python<'py>,
    target: [f64; 3],
    distance: f64,
    elevation_deg: f64,
    azimuths_deg: Vec<f64>,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let cams =
        camera::orbit_cameras(target, distance, elevation_deg, &azimuths_deg).map_err(to_py)?;
    let ms: Vec<_> = cams.iter().map(|c| c.to_matrix()).collect();
    Ok(matrix_to_array(&ms).into_pyarray(py))
}

type VoxelOut<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray1<u8>>);
type FramesOut<'py> = (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray1<bool>>);
type DepthOut<'py> = (
    Bound<'py, PyArray3<f32>>,
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<u8>>,
    Bound<'py, PyArray1<u32>>,
);

/// Ray casts depth images of posed meshes. Returns `(depth (V,H,W), points (P,3), view_index (P,), mesh_index (P,))`.
/// `table = (table_z, half_extent)` adds the table top `|x|, |y| ≤ half_extent` at `z = table_z`
/// as a closed-form ground plane whose returns have mesh index `len(vertices)`.
#[pyfunction]
#[pyo3(signature = (vertices, triangles, mesh_poses, camera_poses, intrinsics, max_depth=10.0, noise_std=0.0, seed=0, table=None))]
#[allow(clippy::too_many_arguments)]
fn render_depth<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyList>,
    triangles: &Bound<'py, PyList>,
    mesh_poses: &Bound<'py, PyAny>,
    camera_poses: &Bound<'py, PyAny>,
    intrinsics: (usize, usize, f64, f64, f64, f64),
    max_depth: f64,
    noise_std: f64,
    seed: u64,
    table: Option<(f64, f64)>,
) -> PyResult<DepthOut<'py>> {
    if vertices.len() != triangles.len() {
        return Err(arg_err(
            "triangles",
            format!(
                "{} triangle arrays for {} vertex arrays",
                triangles.len(),
                vertices.len()
            ),
        ));
    }
    let poses = poses_arg(mesh_poses, "mesh_poses")?;
    if poses.len() != vertices.len() {
        return Err(arg_err(
            "mesh_poses",
            format!("{} poses for {} meshes", poses.len(), vertices.len()),
        ));
    }
    let mut vs = Vec::new();
    let mut ts = Vec::new();
    for (v, t) in vertices.iter().zip(triangles.iter()) {
        vs.push(points_arg(&v, "vertices")?);
        let tri: PyReadonlyArray2<'_, u32> = array_arg!(
            &t,
            PyArray2<u32>,
            "triangles",
            "a uint32 array of shape (F, 3)"
        );
        if tri.shape()[1] != 3 {
            return Err(arg_err(
                "triangles",
                format!("expected shape (F, 3), got {:?}", tri.shape()),
            ));
        }
        ts.push(tri);
    }
    let cams = cameras_arg(camera_poses)?;
    let intr = intrinsics_arg(intrinsics)?;
    let meshes: Vec<raycast::PosedMesh<'_>> = vs
        .iter()
        .zip(ts.iter())
        .zip(poses.iter())
        .map(|((v, t), p)| {
            (
                as_points(v),
                t.as_slice().expect("contiguity checked").as_chunks::<3>().0,
                *p,
            )
        })
        .collect();
    let views = py
        .detach(|| {
            let mut scene = raycast::Scene::new(&meshes)?;
            if let Some((z_m, half_extent_m)) = table {
                scene = scene.with_ground_plane(raycast::GroundPlane { z_m, half_extent_m })?;
            }
            scene.render(&intr, &cams, max_depth, noise_std, seed)
        })
        .map_err(to_py)?;
    let depth = Array3::from_shape_vec((cams.len(), intr.height, intr.width), views.depth)
        .expect("sizes agree");
    Ok((
        depth.into_pyarray(py),
        points_to_array(&views.points).into_pyarray(py),
        Array1::from(views.view_index).into_pyarray(py),
        Array1::from(views.mesh_index).into_pyarray(py),
    ))
}

/// Mask of the points kept by table removal and the workspace box.
#[pyfunction]
#[pyo3(signature = (points, table_z=0.0, min_height=0.002, lo=[f64::NEG_INFINITY; 3], hi=[f64::INFINITY; 3]))]
fn crop_mask<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    table_z: f64,
    min_height: f64,
    lo: [f64; 3],
    hi: [f64; 3],
) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let p = points_arg(points, "points")?;
    let pts = as_points(&p);
    let mask = py
        .detach(|| cloud::crop_mask(pts, table_z, min_height, &cloud::Workspace { lo, hi }))
        .map_err(to_py)?;
    Ok(Array1::from(mask).into_pyarray(py))
}

fn mask_arg<'py>(obj: &Bound<'py, PyAny>, n: usize) -> PyResult<PyReadonlyArray1<'py, u8>> {
    let m: PyReadonlyArray1<'py, u8> = array_arg!(
        obj,
        PyArray1<u8>,
        "view_mask",
        "a uint8 array of shape (N,)"
    );
    if m.len() != n {
        return Err(arg_err(
            "view_mask",
            format!("has {} entries for {n} points", m.len()),
        ));
    }
    Ok(m)
}

/// Voxel-grid centroids and OR-ed view masks, in lexicographic voxel order.
#[pyfunction]
fn voxelize<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    view_mask: &Bound<'py, PyAny>,
    voxel_size: f64,
) -> PyResult<VoxelOut<'py>> {
    let p = points_arg(points, "points")?;
    let m = mask_arg(view_mask, p.shape()[0])?;
    let (pts, masks) = (as_points(&p), m.as_slice().expect("contiguity checked"));
    let v = py
        .detach(|| cloud::voxelize(pts, masks, voxel_size))
        .map_err(to_py)?;
    Ok((
        points_to_array(&v.points).into_pyarray(py),
        Array1::from(v.view_mask).into_pyarray(py),
    ))
}

/// PCA normals over the k nearest neighbours, facing the lowest camera in each view mask.
#[pyfunction]
#[pyo3(signature = (points, view_mask, camera_positions, k=30))]
fn estimate_normals<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    view_mask: &Bound<'py, PyAny>,
    camera_positions: &Bound<'py, PyAny>,
    k: usize,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let p = points_arg(points, "points")?;
    let m = mask_arg(view_mask, p.shape()[0])?;
    let eyes = vec3_arg(camera_positions, "camera_positions")?;
    let (pts, masks) = (as_points(&p), m.as_slice().expect("contiguity checked"));
    let n = py
        .detach(|| normals::estimate_normals(pts, masks, &eyes, k))
        .map_err(to_py)?;
    Ok(points_to_array(&n).into_pyarray(py))
}

/// The first `min(n_samples, n_points)` indices of the seeded hash order.
#[pyfunction]
fn draw_samples<'py>(
    py: Python<'py>,
    n_points: usize,
    n_samples: usize,
    seed: u64,
) -> Bound<'py, PyArray1<i64>> {
    let s: Vec<i64> = frames::draw_samples(n_points, n_samples, seed)
        .into_iter()
        .map(|i| i as i64)
        .collect();
    Array1::from(s).into_pyarray(py)
}

fn indices_arg(obj: &Bound<'_, PyAny>, arg: &str, n: usize) -> PyResult<Vec<usize>> {
    let a: PyReadonlyArray1<'_, i64> =
        array_arg!(obj, PyArray1<i64>, arg, "an int64 array of shape (S,)");
    a.as_slice()
        .expect("contiguity checked")
        .iter()
        .map(|&i| {
            if i >= 0 && (i as usize) < n {
                Ok(i as usize)
            } else {
                Err(arg_err(
                    arg,
                    format!("index {i} out of range for {n} points"),
                ))
            }
        })
        .collect()
}

/// Samples with more than `min_neighbours` other points within `radius`.
#[pyfunction]
#[pyo3(signature = (points, samples, min_neighbours=20, radius=0.01))]
fn filter_samples<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    samples: &Bound<'py, PyAny>,
    min_neighbours: usize,
    radius: f64,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let p = points_arg(points, "points")?;
    let pts = as_points(&p);
    validate::points("points", pts, 0).map_err(to_py)?;
    let s = indices_arg(samples, "samples", pts.len())?;
    let kept =
        py.detach(|| frames::filter_samples(&KdTree::from_f32(pts), &s, min_neighbours, radius));
    Ok(Array1::from(kept.into_iter().map(|i| i as i64).collect::<Vec<_>>()).into_pyarray(py))
}

fn frames_to_array(frames: &[LocalFrame]) -> Array3<f64> {
    Array3::from_shape_fn((frames.len(), 3, 3), |(i, r, c)| {
        let f = &frames[i];
        [f.normal, f.binormal, f.axis][c][r]
    })
}

/// Local frames `(S, 3, 3)` (columns normal, binormal, curvature axis) and a validity mask.
#[pyfunction]
#[pyo3(signature = (points, normals, samples, radius=0.01))]
fn local_frames<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    normals: &Bound<'py, PyAny>,
    samples: &Bound<'py, PyAny>,
    radius: f64,
) -> PyResult<FramesOut<'py>> {
    let p = points_arg(points, "points")?;
    let n = points_arg(normals, "normals")?;
    let (pts, nrm) = (as_points(&p), as_points(&n));
    validate::points("points", pts, 0).map_err(to_py)?;
    if nrm.len() != pts.len() {
        return Err(arg_err(
            "normals",
            format!("has {} rows for {} points", nrm.len(), pts.len()),
        ));
    }
    let s = indices_arg(samples, "samples", pts.len())?;
    let frames = py.detach(|| frames::local_frames(&KdTree::from_f32(pts), nrm, &s, radius));
    let valid: Vec<bool> = frames.iter().map(|f| f.is_some()).collect();
    let filled: Vec<LocalFrame> = frames
        .iter()
        .map(|f| {
            f.unwrap_or(LocalFrame {
                sample: Vector3::zeros(),
                normal: Vector3::repeat(f64::NAN),
                binormal: Vector3::repeat(f64::NAN),
                axis: Vector3::repeat(f64::NAN),
            })
        })
        .collect();
    Ok((
        frames_to_array(&filled).into_pyarray(py),
        Array1::from(valid).into_pyarray(py),
    ))
}

fn params_from_dict(d: Option<&Bound<'_, PyDict>>) -> PyResult<CandidateParams> {
    let mut p = CandidateParams::default();
    let Some(d) = d else { return Ok(p) };
    let mut h = HandGeometry::default();
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let f = || -> PyResult<f64> {
            v.extract::<f64>()
                .map_err(|_| arg_err("params", format!("`{key}` must be a number")))
        };
        let u = || -> PyResult<usize> {
            v.extract::<usize>()
                .map_err(|_| arg_err("params", format!("`{key}` must be a non-negative integer")))
        };
        match key.as_str() {
            "finger_width" => h.finger_width = f()?,
            "outer_width" => h.outer_width = f()?,
            "depth" => h.depth = f()?,
            "half_height" => h.half_height = f()?,
            "palm_thickness" => h.palm_thickness = f()?,
            "n_samples" => p.n_samples = u()?,
            "min_neighbours" => p.min_neighbours = u()?,
            "neighbour_radius" => p.neighbour_radius = f()?,
            "frame_radius" => p.frame_radius = f()?,
            "search_voxel" => p.search_voxel = f()?,
            "search_radius" => p.search_radius = f()?,
            "n_orientations" => p.n_orientations = u()?,
            "p_lip" => p.p_lip = f()?,
            "n_placements" => p.n_placements = u()?,
            "initial_bite" => p.initial_bite = f()?,
            "deepen_step" => p.deepen_step = f()?,
            "min_width" => p.min_width = f()?,
            "max_width" => p.max_width = f()?,
            "table_z" => p.table_z = f()?,
            "check_cloud_collision" => {
                p.check_cloud_collision = v
                    .extract::<bool>()
                    .map_err(|_| arg_err("params", "`check_cloud_collision` must be a bool"))?
            }
            other => return Err(arg_err("params", format!("unknown parameter `{other}`"))),
        }
    }
    p.hand = h;
    p.validate().map_err(to_py)?;
    Ok(p)
}

fn hands_to_dict<'py>(py: Python<'py>, hands: &[Hand]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let poses: Vec<_> = hands.iter().map(|h| h.pose()).collect();
    d.set_item("poses", matrix_to_array(&poses).into_pyarray(py))?;
    d.set_item(
        "widths",
        Array1::from_iter(hands.iter().map(|h| h.width)).into_pyarray(py),
    )?;
    d.set_item(
        "sample",
        Array1::from_iter(hands.iter().map(|h| h.sample as i64)).into_pyarray(py),
    )?;
    d.set_item(
        "orientation",
        Array1::from_iter(hands.iter().map(|h| h.orientation as i64)).into_pyarray(py),
    )?;
    d.set_item(
        "family",
        Array1::from_iter(hands.iter().map(|h| h.family as i64)).into_pyarray(py),
    )?;
    d.set_item(
        "bite",
        Array1::from_iter(hands.iter().map(|h| h.bite)).into_pyarray(py),
    )?;
    d.set_item(
        "is_twin",
        Array1::from_iter(hands.iter().map(|h| h.is_twin)).into_pyarray(py),
    )?;
    Ok(d)
}

/// Hand search (steps 4–9) from given frames on an already voxelized search cloud.
#[pyfunction]
#[pyo3(signature = (search_points, sample_points, frames, sample_point_index, seed, params=None))]
fn hand_search<'py>(
    py: Python<'py>,
    search_points: &Bound<'py, PyAny>,
    sample_points: &Bound<'py, PyAny>,
    frames: &Bound<'py, PyAny>,
    sample_point_index: &Bound<'py, PyAny>,
    seed: u64,
    params: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params_from_dict(params)?;
    let sp = points_arg(search_points, "search_points")?;
    let pts = as_points(&sp);
    validate::points("search_points", pts, 0).map_err(to_py)?;
    let samples = vec3_arg(sample_points, "sample_points")?;
    let fr: PyReadonlyArray3<'_, f64> = array_arg!(
        frames,
        PyArray3<f64>,
        "frames",
        "a float64 array of shape (S, 3, 3)"
    );
    if fr.shape()[1] != 3 || fr.shape()[2] != 3 || fr.shape()[0] != samples.len() {
        return Err(arg_err(
            "frames",
            format!(
                "expected shape ({}, 3, 3), got {:?}",
                samples.len(),
                fr.shape()
            ),
        ));
    }
    let flat = fr.as_slice().expect("contiguity checked");
    if flat.iter().any(|v| !v.is_finite()) {
        return Err(arg_err("frames", "contains non-finite values"));
    }
    let idx: PyReadonlyArray1<'_, i64> = array_arg!(
        sample_point_index,
        PyArray1<i64>,
        "sample_point_index",
        "an int64 array of shape (S,)"
    );
    let idx: Vec<usize> = idx
        .as_slice()
        .expect("contiguity checked")
        .iter()
        .map(|&i| {
            usize::try_from(i).map_err(|_| arg_err("sample_point_index", "indices must be >= 0"))
        })
        .collect::<PyResult<_>>()?;
    let lf: Vec<LocalFrame> = (0..samples.len())
        .map(|s| {
            let col =
                |c: usize| Vector3::new(flat[s * 9 + c], flat[s * 9 + 3 + c], flat[s * 9 + 6 + c]);
            LocalFrame {
                sample: Vector3::from(samples[s]),
                normal: col(0),
                binormal: col(1),
                axis: col(2),
            }
        })
        .collect();
    let hands = py
        .detach(|| candidates::hand_search(&KdTree::from_f32(pts), &lf, &idx, seed, &p))
        .map_err(to_py)?;
    hands_to_dict(py, &hands)
}

/// The whole GPD-style sampler on a processed cloud; returns a dict of arrays.
#[pyfunction]
#[pyo3(signature = (points, normals, seed, params=None))]
fn sample_grasp_candidates<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    normals: &Bound<'py, PyAny>,
    seed: u64,
    params: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params_from_dict(params)?;
    let pa = points_arg(points, "points")?;
    let na = points_arg(normals, "normals")?;
    let (pts, nrm) = (as_points(&pa), as_points(&na));
    let c = py
        .detach(|| candidates::sample_grasp_candidates(pts, nrm, seed, &p))
        .map_err(to_py)?;
    let d = hands_to_dict(py, &c.hands)?;
    let sample_index: Vec<i64> = c.hands.iter().map(|h| c.samples[h.sample] as i64).collect();
    d.set_item("sample_index", Array1::from(sample_index).into_pyarray(py))?;
    d.set_item(
        "samples",
        Array1::from_iter(c.samples.iter().map(|&i| i as i64)).into_pyarray(py),
    )?;
    d.set_item("frames", frames_to_array(&c.frames).into_pyarray(py))?;
    Ok(d)
}

/// A three-state occupancy grid (0 unknown, 1 free, 2 occupied) of shape `(nx, ny, nz)`.
#[pyfunction]
#[pyo3(signature = (points, depth, camera_poses, intrinsics, lo, hi, voxel=0.003, max_depth=10.0))]
#[allow(clippy::too_many_arguments)]
fn occupancy_grid<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    depth: &Bound<'py, PyAny>,
    camera_poses: &Bound<'py, PyAny>,
    intrinsics: (usize, usize, f64, f64, f64, f64),
    lo: [f64; 3],
    hi: [f64; 3],
    voxel: f64,
    max_depth: f64,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let pa = points_arg(points, "points")?;
    let pts = as_points(&pa);
    let d: PyReadonlyArray3<'_, f32> = array_arg!(
        depth,
        PyArray3<f32>,
        "depth",
        "a float32 array of shape (V, H, W)"
    );
    let cams = cameras_arg(camera_poses)?;
    let intr = intrinsics_arg(intrinsics)?;
    let dflat = d.as_slice().expect("contiguity checked");
    let grid = py
        .detach(|| OccupancyGrid::from_views(pts, dflat, &intr, &cams, lo, hi, voxel, max_depth))
        .map_err(to_py)?;
    let [nx, ny, nz] = grid.dims;
    Ok(Array3::from_shape_vec((nx, ny, nz), grid.cells)
        .expect("sizes agree")
        .into_pyarray(py))
}

/// Grasp descriptors `(M, C, R, R)`: C = 12, or 15 with an occupancy grid (`grid`, `grid_lo`, `grid_voxel`).
#[pyfunction]
#[pyo3(signature = (points, normals, poses, volume_lo=Volume::STANDARD.lo, volume_hi=Volume::STANDARD.hi, resolution=60, ball_centers=None, ball_radius=None, grid=None, grid_lo=[0.0; 3], grid_voxel=0.003, unknown_lattice=30, as_uint8=false))]
#[allow(clippy::too_many_arguments)]
fn render_descriptors<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    normals: &Bound<'py, PyAny>,
    poses: &Bound<'py, PyAny>,
    volume_lo: [f64; 3],
    volume_hi: [f64; 3],
    resolution: usize,
    ball_centers: Option<&Bound<'py, PyAny>>,
    ball_radius: Option<f64>,
    grid: Option<&Bound<'py, PyAny>>,
    grid_lo: [f64; 3],
    grid_voxel: f64,
    unknown_lattice: usize,
    as_uint8: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let pa = points_arg(points, "points")?;
    let na = points_arg(normals, "normals")?;
    let (pts, nrm) = (as_points(&pa), as_points(&na));
    let ms = poses_arg(poses, "poses")?;
    let poses: Vec<Pose> = ms
        .iter()
        .map(|m| Pose::from_matrix("poses", m))
        .collect::<Result<_, _>>()
        .map_err(to_py)?;
    let centres = ball_centers
        .map(|c| vec3_arg(c, "ball_centers"))
        .transpose()?;
    let occupancy = match grid {
        None => None,
        Some(g) => {
            let a: PyReadonlyArray3<'_, u8> = array_arg!(
                g,
                PyArray3<u8>,
                "grid",
                "a uint8 array of shape (nx, ny, nz)"
            );
            let s = a.shape();
            if !(grid_voxel.is_finite() && grid_voxel > 0.0)
                || grid_lo.iter().any(|v| !v.is_finite())
            {
                return Err(arg_err(
                    "grid_voxel",
                    "grid_voxel must be > 0 and grid_lo finite",
                ));
            }
            Some(OccupancyGrid {
                lo: grid_lo,
                voxel: grid_voxel,
                dims: [s[0], s[1], s[2]],
                cells: a.as_slice().expect("contiguity checked").to_vec(),
            })
        }
    };
    let p = DescriptorParams {
        volume: Volume {
            lo: volume_lo,
            hi: volume_hi,
        },
        resolution,
        ball_radius,
        unknown_lattice,
    };
    let n = poses.len();
    let c = if occupancy.is_some() {
        descriptor::CHANNELS_WITH_UNKNOWN
    } else {
        descriptor::CHANNELS
    };
    let shape = (n, c, resolution, resolution);
    let (grid, centres) = (occupancy.as_ref(), centres.as_deref());
    if as_uint8 {
        let bytes = py
            .detach(|| descriptor::render_descriptors_as::<u8>(pts, nrm, &poses, centres, grid, &p))
            .map_err(to_py)?;
        Ok(Array4::from_shape_vec(shape, bytes)
            .expect("sizes agree")
            .into_pyarray(py)
            .into_any())
    } else {
        let images = py
            .detach(|| {
                descriptor::render_descriptors_as::<f32>(pts, nrm, &poses, centres, grid, &p)
            })
            .map_err(to_py)?;
        Ok(Array4::from_shape_vec(shape, images)
            .expect("sizes agree")
            .into_pyarray(py)
            .into_any())
    }
}

/// Number of threads of the Rust pool (set `RAYON_NUM_THREADS` before import to change it).
#[pyfunction]
fn num_threads() -> usize {
    rayon::current_num_threads()
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GeometryError", m.py().get_type::<GeometryError>())?;
    m.add_function(wrap_pyfunction!(look_at, m)?)?;
    m.add_function(wrap_pyfunction!(orbit_cameras, m)?)?;
    m.add_function(wrap_pyfunction!(render_depth, m)?)?;
    m.add_function(wrap_pyfunction!(crop_mask, m)?)?;
    m.add_function(wrap_pyfunction!(voxelize, m)?)?;
    m.add_function(wrap_pyfunction!(estimate_normals, m)?)?;
    m.add_function(wrap_pyfunction!(draw_samples, m)?)?;
    m.add_function(wrap_pyfunction!(filter_samples, m)?)?;
    m.add_function(wrap_pyfunction!(local_frames, m)?)?;
    m.add_function(wrap_pyfunction!(hand_search, m)?)?;
    m.add_function(wrap_pyfunction!(sample_grasp_candidates, m)?)?;
    m.add_function(wrap_pyfunction!(occupancy_grid, m)?)?;
    m.add_function(wrap_pyfunction!(render_descriptors, m)?)?;
    m.add_function(wrap_pyfunction!(num_threads, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
