//! Input files: 68-point landmark files and caricature images, and where the
//! bundled example is.

pub mod example;
pub mod image_file;
pub mod landmarks;
