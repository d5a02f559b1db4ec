//! caricature3d: a 2D caricature to a 3D caricature head, after "Alive
//! Caricature from 2D to 3D" (Wu, Zhang, Lai, Zheng, Cai, CVPR 2018).
//!
//! Pipeline: [`face_model`] (ICT-FaceKit import) -> [`deformation`] (the
//! deformation space of Sec. 3) -> fitting (Sec. 4) -> export. The math
//! modules never depend on the UI.

pub mod app;
pub mod baselines;
pub mod deformation;
pub mod detect;
pub mod export;
pub mod expressions;
pub mod face_model;
pub mod fitting;
pub mod io;
pub mod lm;
pub mod mesh;
pub mod parts;
pub mod pipeline;
pub mod render;
pub mod util;
