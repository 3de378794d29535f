//! Renders descriptors in a loop, for profiling (`perf record`, `valgrind --tool=callgrind`).
//! With arguments `POINTS.f32 NORMALS.f32 POSES.f64` (raw little-endian arrays of shape (N,3),
//! (N,3), (M,4,4), e.g. written by numpy's `tofile`) it uses that scene; otherwise a synthetic
//! half cylinder seen by 2000 hands.
use nalgebra::{Matrix3, Vector3};
use pydesc_core::descriptor::{render_descriptors, DescriptorParams, Pose};

fn read<T: Copy>(path: &str, from: fn([u8; 8]) -> T, size: usize) -> Vec<T> {
    let bytes = std::fs::read(path).expect("readable file");
    bytes
        .chunks_exact(size)
        .map(|c| {
            let mut b = [0u8; 8];
            b[..size].copy_from_slice(c);
            from(b)
        })
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (pts, nrm, poses) = if args.len() == 4 {
        let f32s = |p: &str| read(p, |b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]), 4);
        let pts: Vec<[f32; 3]> = f32s(&args[1])
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let nrm: Vec<[f32; 3]> = f32s(&args[2])
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let m = read(&args[3], f64::from_le_bytes, 8);
        let poses = m
            .chunks_exact(16)
            .map(|t| Pose {
                rotation: Matrix3::new(t[0], t[1], t[2], t[4], t[5], t[6], t[8], t[9], t[10]),
                origin: Vector3::new(t[3], t[7], t[11]),
            })
            .collect::<Vec<_>>();
        (pts, nrm, poses)
    } else {
        let mut pts = Vec::new();
        let mut nrm = Vec::new();
        for i in 0..100 {
            let a = i as f64 / 100.0 * std::f64::consts::PI;
            for j in 0..40 {
                pts.push([
                    (0.035 * a.cos()) as f32,
                    (0.035 * a.sin()) as f32,
                    j as f32 * 0.004,
                ]);
                nrm.push([a.cos() as f32, a.sin() as f32, 0.0]);
            }
        }
        let base = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0);
        let poses = (0..2000)
            .map(|i| {
                let (s, c) = (i as f64 * 0.01).sin_cos();
                Pose {
                    rotation: Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0) * base,
                    origin: Vector3::new(0.0, 0.0, 0.2 - 0.0005 * (i % 100) as f64),
                }
            })
            .collect();
        (pts, nrm, poses)
    };
    let t = std::time::Instant::now();
    let out =
        render_descriptors(&pts, &nrm, &poses, None, None, &DescriptorParams::default()).unwrap();
    let dt = t.elapsed().as_secs_f64();
    println!(
        "{} points, {} poses, {:.1} us per descriptor, {} values",
        pts.len(),
        poses.len(),
        dt * 1e6 / poses.len() as f64,
        out.len()
    );
}
