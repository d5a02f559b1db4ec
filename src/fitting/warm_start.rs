//! The start of a warm-started fit (Algorithm 1 from given weights): its
//! setup, apart from the fit, so that the editor's solver can make it while
//! it waits for the next drag.

use glam::DVec3;

use super::FitError;
use crate::deformation::{DeformationSpace, Weights};

/// Where a warm-started fit begins: the weights, their blended deformation
/// gradients (Eq. 5; shape n) and the face they describe (Eq. 7-8, anchored
/// at the reference's anchor; shape n, cm). Preparing it is the warm
/// start's whole setup (a blend and a reconstruction), so the editor's
/// solver makes it while it waits for the next drag ([`super::fit_from`]).
#[derive(Clone, Debug)]
pub struct FitStart {
    pub(super) weights: Weights,
    pub(super) gradients: Vec<glam::DMat3>,
    pub(super) positions: Vec<DVec3>,
}

impl FitStart {
    /// The start at `weights` in `space`.
    pub fn warm(space: &DeformationSpace, weights: &Weights) -> Result<Self, FitError> {
        space.check_weights(weights)?;
        let gradients = space.blend(weights)?.gradients();
        let positions = crate::deformation::reconstruct::reconstruct_from_gradients(
            space.precomputation(),
            &space.reference().positions,
            space.edge_weights(),
            &gradients,
            space.reference().positions[space.anchor()],
        );
        Ok(Self {
            weights: weights.clone(),
            gradients,
            positions,
        })
    }

    /// The weights it starts from.
    pub fn weights(&self) -> &Weights {
        &self.weights
    }
}
