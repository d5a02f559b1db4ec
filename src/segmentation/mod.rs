//! The drawn head found in the drawing: the person told from the ground,
//! and within it the hair, the skin and the clothes.
//!
//! - [`segment_drawn_head`] (drawn_head.rs): seeds from the landmarks,
//!   GrabCut, the split by the skin's colour.
//! - [`grab_cut`] (grab_cut.rs): Rother, Kolmogorov and Blake's iterated
//!   graph cuts.
//! - colour_model.rs: the colour mixtures GrabCut fits to each side.
//! - max_flow.rs: Boykov and Kolmogorov's minimum cut.
//! - [`Mask`] (mask.rs): a binary image mask.
//! - [`write_debug_masks`] (debug_masks.rs): the masks as PNG files.

pub mod colour_model;
pub mod debug_masks;
pub mod drawn_head;
pub mod grab_cut;
pub mod mask;
pub mod max_flow;

pub use debug_masks::write_debug_masks;
pub use drawn_head::{DrawnHead, SegmentationError, segment_drawn_head};
pub use grab_cut::{GrabCutSettings, Seed, grab_cut};
pub use mask::Mask;
