//! Geometry core of pydesc: everything between triangle meshes and grasp descriptor images.
//!
//! The algorithms are specified exactly in `docs/ALGORITHMS.md`; a slow NumPy reference
//! (`pydesc/reference.py`) implements the same contract and differential tests hold the two together.
//! Units are SI (metres). World z is up and the table top is z = 0. Points cross the API as
//! `[f32; 3]`; internal geometry is computed in `f64` so that both implementations bin points identically.
//!
//! This crate has no Python dependency: `rust/py` holds the thin PyO3 bindings.

pub mod buffer;
pub mod camera;
pub mod candidates;
pub mod cloud;
pub mod descriptor;
pub mod eigen;
pub mod error;
pub mod frames;
pub mod kdtree;
pub mod normals;
pub mod occupancy;
pub mod pose;
pub mod raycast;
pub mod rng;
pub mod validate;

pub use error::{GeomError, Result};
