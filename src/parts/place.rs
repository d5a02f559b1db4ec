//! Placing the parts on a head shape.

use glam::DVec3;

use super::model::{Motion, turn_about};
use super::skin_clearance::{MIN_DEPTH_CM, SkinGrid, keep_under_skin};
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
    /// The skin that moves with the jaw: what the mouth socket blends.
    lower_jaw: Affine,
    /// The lower teeth, and what the gums and tongue blend: the upper row's
    /// transform turned about the hinge ([`as_jaw`]).
    lower_teeth: Affine,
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

/// The lower teeth's transform as a jaw: the upper row's transform `U`
/// after a scale `s <= 1` about the lower teeth's centroid `c` and a turn
/// by `theta >= 0` about the jaw's hinge (ICT's jawOpen pivot `p`, the
/// reference's x axis through it): `x -> U(R_x(theta) (s (x - c) + c - p) + p)`.
/// The rows keep one arch, the lower never wider than the upper, and only
/// open, as far as the lips do and the skin lets them.
///
/// `theta` is the turn about the hinge that carries the lower inner lip's
/// landmark vertices from the reference to the head (seen in the upper
/// row's frame), over ICT's own ratio of lip turn to teeth turn in jawOpen
/// (`lip_turn_per_jaw_turn`); a negative (closing) turn becomes 0, ICT's
/// occlusion; a turn that brings more of the lower teeth away from the
/// opening within [`MIN_DEPTH_CM`] of `skin` than at 0 is bisected down
/// until it does not. `s` is the scale of `lower` (the similarity of the
/// skin that moves with the jaw) relative to `upper`'s, at most 1.
///
/// Each row following its own skin similarity gave the rows different
/// sizes (1.07 and 0.78 of ICT's on dev 44), turned them 6-23 degrees
/// against each other and closed them into each other: 200 crossing
/// triangle pairs between them in ICT's occlusion, up to 1,508 on dev 3 and
/// 244 on dev 44's open mouth, whose lower incisors stood above the upper
/// ones. The skin's similarity is no measure of the jaw's turn either: on
/// the bundled example, lips parted by 30 px, it turned the jaw 8.6 degrees
/// shut; the lips' turn unlimited put the teeth through the chin
/// (docs/parts.md).
fn as_jaw(
    upper: Affine,
    lower: Affine,
    model: &PartsModel,
    head_in_world: &[DVec3],
    skin: &SkinGrid,
) -> Affine {
    if upper.linear.determinant().abs() < 1e-12 || model.lower_teeth.is_empty() {
        return lower;
    }
    let to_upper = upper.linear.inverse();
    let size = (to_upper * lower.linear)
        .determinant()
        .abs()
        .cbrt()
        .clamp(1e-3, 1.0);
    let lips: Vec<(DVec3, DVec3)> = model
        .lower_lip
        .iter()
        .map(|&v| {
            let v = v as usize;
            (
                model.head_reference[v],
                to_upper * (head_in_world[v] - upper.translation),
            )
        })
        .collect();
    let pivot = model.jaw_pivot;
    let centre = model.lower_teeth.iter().copied().sum::<DVec3>() / model.lower_teeth.len() as f64;
    let turned = |theta: f64| {
        let hinge = glam::DMat3::from_rotation_x(theta);
        Affine {
            linear: upper.linear * hinge * size,
            translation: upper.linear * (hinge * (centre * (1.0 - size) - pivot) + pivot)
                + upper.translation,
        }
    };
    // How many of the checked teeth lie within `MIN_DEPTH_CM` of the skin
    // or through it, counted up to one past `most`.
    let near_skin = |jaw: &Affine, most: usize| {
        let mut near = 0;
        for &k in &model.lower_teeth_checked {
            let h = skin.height(jaw.apply(model.lower_teeth[k as usize]));
            if h.is_some_and(|h| h > -MIN_DEPTH_CM) {
                near += 1;
                if near > most {
                    break;
                }
            }
        }
        near
    };
    let wanted = (turn_about(pivot, &lips) / model.lip_turn_per_jaw_turn).max(0.0);
    if wanted == 0.0 {
        return turned(0.0);
    }
    let at_rest = near_skin(&turned(0.0), usize::MAX);
    let under_skin = |theta: f64| near_skin(&turned(theta), at_rest) <= at_rest;
    if under_skin(wanted) {
        return turned(wanted);
    }
    // Ten halvings: the turn to within 1/1024 of the lips'.
    let (mut lo, mut hi) = (0.0, wanted);
    for _ in 0..10 {
        let mid = 0.5 * (lo + hi);
        if under_skin(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    turned(lo)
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
///   `as_jaw`: the upper row's transform turned about the jaw's hinge as
///   far as the lips have parted and the skin lets the teeth go.
/// - Gums and tongue: each vertex blends the two rows' transforms by its
///   jawOpen weight (linear blend skinning), then follows the residual
///   motion of the nearby inner-lip rim vertices. The mouth socket the
///   same, with the skin's similarity in place of the lower row's.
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
    let head_normals = crate::mesh::vertex_normals(head_in_world, &model.head_triangles);
    let skin = SkinGrid::new(head_in_world, &head_normals, &model.mouth_skin);
    let upper_jaw = fit_similarity(
        &pick(&model.upper_jaw, reference),
        &pick(&model.upper_jaw, head_in_world),
    );
    let lower_jaw = fit_similarity(
        &pick(&model.lower_jaw, reference),
        &pick(&model.lower_jaw, head_in_world),
    );
    let carriers = Carriers {
        eyes: [0, 1].map(|side| {
            let ring = fit_ring_affine(
                &pick(&model.eye_rims[side], reference),
                &pick(&model.eye_rims[side], head_in_world),
            );
            behind_the_lids(ring, &model.eye_clearance[side], head_in_world)
        }),
        upper_jaw,
        lower_jaw,
        lower_teeth: as_jaw(upper_jaw, lower_jaw, model, head_in_world, &skin),
    };
    let mut placed = Vec::with_capacity(model.parts.len());
    for part in &model.parts {
        let g = &part.geometry;
        let mut positions: Vec<DVec3> = (0..g.positions.len())
            .map(|k| {
                let carrier = match &part.motion {
                    Motion::Eye { side } => carriers.eyes[*side],
                    Motion::Jaw { lower_weight } => {
                        let lower = if part.kind == PartKind::MouthSocket {
                            &carriers.lower_jaw
                        } else {
                            &carriers.lower_teeth
                        };
                        carriers.upper_jaw.blend(lower, lower_weight[k])
                    }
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
