//! caricature3d: a 2D caricature to a 3D caricature head, after "Alive
//! Caricature from 2D to 3D" (Wu, Zhang, Lai, Zheng, Cai, CVPR 2018).
//!
//! Pipeline: [`face_model`] (ICT-FaceKit import) -> [`deformation`] (the
//! deformation space of Sec. 3) -> fitting (Sec. 4) -> export. The math
//! modules never depend on the UI.
//!
//! Cargo features: the core (everything but [`render`] and [`app`]) builds
//! with `--no-default-features` and pulls no GUI, windowing, dialog, plotting
//! or progress-bar crate. `render` adds the headless wgpu renderer, `editor`
//! (default) the eframe editor; the binary's `charts` and `progress` add
//! `eval`'s bar chart and progress bars.

#[cfg(feature = "editor")]
pub mod app;
pub mod baselines;
pub mod deformation;
pub mod detect;
pub mod eval;
pub mod export;
pub mod expressions;
pub mod face_model;
pub mod fitting;
pub mod geometry;
pub mod io;
pub mod landmarks;
pub mod lm;
pub mod mesh;
pub mod parts;
pub mod pipeline;
#[cfg(feature = "render")]
pub mod render;
pub mod segmentation;
pub mod util;
