//! Two-view sensing in a loop, for profiling (`perf record`): ray casting a mesh (with and without
//! the ground plane) at the paper's views, then normals on a cloud.
//! Arguments: `VERTS.f32 TRIS.u32 [POINTS.f32 MASKS.u8] [REPS]` (raw little-endian arrays of shape
//! (V,3), (F,3), (N,3), (N,), e.g. written by numpy's `tofile`). Without a cloud, the normals run on
//! the rendered points.
use pydesc_core::camera::{orbit_cameras, Intrinsics};
use pydesc_core::normals::estimate_normals;
use pydesc_core::raycast::{GroundPlane, Scene};
use std::time::Instant;

fn read_f32x3(path: &str) -> Vec<[f32; 3]> {
    let bytes = std::fs::read(path).expect("readable file");
    bytes
        .chunks_exact(12)
        .map(|c| {
            let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
            [f(0), f(4), f(8)]
        })
        .collect()
}

fn read_u32x3(path: &str) -> Vec<[u32; 3]> {
    let bytes = std::fs::read(path).expect("readable file");
    bytes
        .chunks_exact(12)
        .map(|c| {
            let f = |i: usize| u32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
            [f(0), f(4), f(8)]
        })
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    assert!(
        args.len() >= 3,
        "usage: VERTS.f32 TRIS.u32 [POINTS.f32 MASKS.u8] [REPS]"
    );
    let verts = read_f32x3(&args[1]);
    let tris = read_u32x3(&args[2]);
    let reps: usize = args.last().and_then(|a| a.parse().ok()).unwrap_or(50);
    let id = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    let cams = orbit_cameras([0.0; 3], 0.5, 45.0, &[0.0, 180.0]).unwrap();
    let eyes: Vec<[f64; 3]> = cams.iter().map(|c| c.origin.into()).collect();
    let scene = Scene::new(&[(&verts, &tris, id)]).unwrap();
    let plane = Scene::new(&[(&verts, &tris, id)])
        .unwrap()
        .with_ground_plane(GroundPlane {
            z_m: 0.0,
            half_extent_m: 0.5,
        })
        .unwrap();
    for (name, s) in [("mesh", &scene), ("mesh + plane", &plane)] {
        let t = Instant::now();
        let mut n = 0;
        for _ in 0..reps {
            n = s
                .render(&Intrinsics::PAPER, &cams, 10.0, 0.0, 0)
                .unwrap()
                .points
                .len();
        }
        let dt = t.elapsed().as_secs_f64() / reps as f64;
        println!("render {name}: {:.2} ms, {n} points", dt * 1e3);
    }
    let (points, masks) = if args.len() >= 5 {
        let p = read_f32x3(&args[3]);
        let m = std::fs::read(&args[4]).expect("readable file");
        (p, m)
    } else {
        let v = scene
            .render(&Intrinsics::PAPER, &cams, 10.0, 0.0, 0)
            .unwrap();
        let m = v.view_index.iter().map(|&i| 1u8 << i).collect();
        (v.points, m)
    };
    let t = Instant::now();
    for _ in 0..reps {
        estimate_normals(&points, &masks, &eyes, 30).unwrap();
    }
    let dt = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "normals: {:.2} ms for {} points ({:.2} us per point)",
        dt * 1e3,
        points.len(),
        dt * 1e6 / points.len() as f64
    );
}
