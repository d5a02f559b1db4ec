//! Placing the parts on a head shape.

use glam::DVec3;

use super::model::Motion;
use super::skin_clearance::{SkinGrid, keep_under_skin};
use super::transform::{Affine, fit_ring_affine, fit_similarity};
use super::{PartKind, PartsError, PartsModel};
use crate::face_model::KEPT_VERTICES;

/// A part placed on a head: positions (shape `n_part`, cm, the head's
/// frame) in ICT's vertex order within [`PartKind::ict_vertices`].
#[derive(Clone, Debug, PartialEq)]
pub struct PlacedPart {
    pub kind: PartKind,
    pub positions: Vec<DVec3>,
}

/// The transforms that carry the reference parts to a head.
struct Carriers {
    eyes: [Affine; 2],
    upper_jaw: Affine,
    lower_jaw: Affine,
}

/// The eye's transform pushed back along the eyeball's axis (reference +z)
/// until every lid vertex keeps its clearance from the eyeball, in the
/// eyeball's reference frame: with `u = A^-1 (lid - b) - centre`, the least
/// `t` with `clearance(u + t z) >= keep` ([`EyeballExtent`], the cornea
/// included; by bisection), the largest over the lids, at most half the
/// eyeball's radius.
///
/// [`EyeballExtent`]: super::eyeball_extent::EyeballExtent
fn behind_the_lids(
    eye: Affine,
    clearance: &super::model::EyeClearance,
    head_in_world: &[DVec3],
) -> Affine {
    if eye.linear.determinant().abs() < 1e-12 {
        return eye;
    }
    let inverse = eye.linear.inverse();
    let extent = &clearance.extent;
    let most = 0.5 * clearance.radius_cm;
    let mut push = 0.0f64;
    for &(v, keep) in &clearance.lids {
        let u = inverse * (head_in_world[v as usize] - eye.translation) - extent.centre;
        let clear_at = |t: f64| extent.clearance_cm(u + DVec3::Z * t);
        if clear_at(push) >= keep {
            continue;
        }
        if clear_at(most) < keep {
            push = most;
            break;
        }
        let (mut lo, mut hi) = (push, most);
        for _ in 0..24 {
            let mid = 0.5 * (lo + hi);
            if clear_at(mid) >= keep {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        push = hi;
    }
    Affine {
        linear: eye.linear,
        translation: eye.translation - eye.linear * (DVec3::Z * push),
    }
}

/// Places every part of `model` on the head `head_in_world` (shape 11248,
/// cm, ICT numbering; any head shape: fitted, exaggerated, an expression).
///
/// - Eyeballs: the eye opening's rim (the head's boundary loop there) from
///   reference to head by [`fit_ring_affine`]: a similarity plus the
///   opening's stretch in its own plane, so the eyeball fills a wider or
///   taller opening as ICT's fills its own, and keeps its depth behind the
///   lids in proportion.
/// - Teeth: the upper row by the least-squares similarity of the head
///   vertices around it that stay still in ICT's jawOpen, the lower row by
///   that of those that move with the jaw.
/// - Gums and tongue, mouth socket: each vertex blends the two jaws'
///   transforms by its jawOpen weight (linear blend skinning), then follows
///   the residual motion of the nearby inner-lip rim vertices.
/// - Eye sockets: the eye's transform plus the residual motion of the rim.
/// - The mouth socket, gums and tongue are then kept under the skin of the
///   cheeks and chin ([`super::skin_clearance`]).
///
/// Part vertices that ICT stitches to the head are put on their head vertex.
pub fn place_parts(
    model: &PartsModel,
    head_in_world: &[DVec3],
) -> Result<Vec<PlacedPart>, PartsError> {
    if head_in_world.len() != KEPT_VERTICES || model.head_reference.len() != KEPT_VERTICES {
        return Err(PartsError::HeadSize {
            expected: KEPT_VERTICES,
            found: head_in_world.len(),
        });
    }
    if head_in_world.iter().any(|p| !p.is_finite()) {
        return Err(PartsError::NonFinite);
    }
    let reference = &model.head_reference;
    let pick = |set: &[u32], from: &[DVec3]| -> Vec<DVec3> {
        set.iter().map(|&v| from[v as usize]).collect()
    };
    let carriers = Carriers {
        eyes: [0, 1].map(|side| {
            let ring = fit_ring_affine(
                &pick(&model.eye_rims[side], reference),
                &pick(&model.eye_rims[side], head_in_world),
            );
            behind_the_lids(ring, &model.eye_clearance[side], head_in_world)
        }),
        upper_jaw: fit_similarity(
            &pick(&model.upper_jaw, reference),
            &pick(&model.upper_jaw, head_in_world),
        ),
        lower_jaw: fit_similarity(
            &pick(&model.lower_jaw, reference),
            &pick(&model.lower_jaw, head_in_world),
        ),
    };
    let head_normals = crate::mesh::vertex_normals(head_in_world, &model.head_triangles);
    let skin = SkinGrid::new(head_in_world, &head_normals, &model.mouth_skin);
    let mut placed = Vec::with_capacity(model.parts.len());
    for part in &model.parts {
        let g = &part.geometry;
        let mut positions: Vec<DVec3> = (0..g.positions.len())
            .map(|k| {
                let carrier = match &part.motion {
                    Motion::Eye { side } => carriers.eyes[*side],
                    Motion::Jaw { lower_weight } => carriers
                        .upper_jaw
                        .blend(&carriers.lower_jaw, lower_weight[k]),
                };
                let mut p = carrier.apply(g.positions[k]);
                if let Some(weights) = &part.rim_weights {
                    for w in &weights[k] {
                        let h = w.head_vertex as usize;
                        p += (head_in_world[h] - carrier.apply(reference[h])) * w.weight;
                    }
                }
                p
            })
            .collect();
        keep_under_skin(&mut positions, &part.skin_checked, &skin);
        for &(local, h) in &part.attached {
            positions[local as usize] = head_in_world[h as usize];
        }
        placed.push(PlacedPart {
            kind: part.kind,
            positions,
        });
    }
    Ok(placed)
}
