//! Renders descriptors for a synthetic cylinder cloud in a loop, for profiling with `perf`.
use nalgebra::{Matrix3, Vector3};
use pydesc_core::descriptor::{render_descriptors, DescriptorParams, Pose};

fn main() {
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
    let pose = Pose {
        rotation: Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0),
        origin: Vector3::new(0.0, 0.0, 0.2),
    };
    let poses: Vec<Pose> = (0..2000)
        .map(|i| {
            let a = i as f64 * 0.01;
            let (s, c) = a.sin_cos();
            Pose {
                rotation: Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0) * pose.rotation,
                origin: pose.origin + Vector3::new(0.0, 0.0, -0.0005 * (i % 100) as f64),
            }
        })
        .collect();
    let t = std::time::Instant::now();
    let out =
        render_descriptors(&pts, &nrm, &poses, None, None, &DescriptorParams::default()).unwrap();
    let dt = t.elapsed().as_secs_f64();
    println!(
        "{} points, {:.1} us per descriptor, checksum {}",
        pts.len(),
        dt * 1e6 / poses.len() as f64,
        out.iter().sum::<f32>()
    );
}
