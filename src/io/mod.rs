//! Input files: 68-point landmark files and caricature images.

pub mod image_file;
pub mod landmarks;
