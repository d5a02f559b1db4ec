//! Morph targets: per target, the position deltas of the head and of every
//! part it moves.
//!
//! ICT's `eyeLook*` expressions move only the lids; here they also turn the
//! eyeballs about their centres ([`eye_look_rotation`] about
//! [`eyeball_centre`], the lids then kept off the turned eyeball by
//! [`keep_lids_off_eyeball`]), so the eyes look:
//! the eyeball's delta for such a target is that rotation alone (the
//! eyeball stays in its socket instead of following the lids' ring), made
//! in the eyeball's reference frame (where ICT's eyeball is a sphere): the
//! angles are those of the reference eyeball, and an eyeball stretched to
//! a drawn eye keeps its shape while its iris slides over it. A
//! morph target interpolates positions linearly, so at weight 0.5 the
//! eyeball is 1-2 % smaller across the turn (cos of half the angle).

use glam::{DMat3, DQuat, DVec3};

use super::lid_eyeball::{TurnedEyeball, keep_lids_off_eyeball};
use super::{
    ExpressionBasis, ExpressionError, ExpressionNames, FittedFrame, Transfer, target_recipes,
};
use crate::deformation::DeformationSpace;
use crate::fitting::FitResult;
use crate::parts::{PartKind, PartsModel, eyeball_centre, place_parts};

/// How far an `eyeLookIn*` / `eyeLookOut*` target at weight 1 turns its
/// eyeball (degrees about the head's up axis): about the eyes' comfortable
/// horizontal range.
pub const EYE_LOOK_HORIZONTAL_DEG: f64 = 30.0;
/// How far an `eyeLookUp*` / `eyeLookDown*` target at weight 1 turns its
/// eyeball (degrees about the head's left axis).
pub const EYE_LOOK_VERTICAL_DEG: f64 = 25.0;

/// The eyeball turn of ICT expression `ict_name` (`eyeLook{Up,Down,In,Out}_{L,R}`):
/// the eye side (0 left, 1 right) and the rotation in the head's frame
/// (+x the subject's left, +y up, +z out of the face, right-handed), or
/// `None` for any other expression. Up turns the gaze (+z) towards +y, out
/// turns it away from the nose (left eye towards +x, right towards -x).
pub fn eye_look_rotation(ict_name: &str) -> Option<(usize, DQuat)> {
    let (base, side) = if let Some(b) = ict_name.strip_suffix("_L") {
        (b, 0)
    } else if let Some(b) = ict_name.strip_suffix("_R") {
        (b, 1)
    } else {
        return None;
    };
    let h = EYE_LOOK_HORIZONTAL_DEG.to_radians();
    let v = EYE_LOOK_VERTICAL_DEG.to_radians();
    // A positive turn about +y takes the gaze towards +x; about +x, towards -y.
    let towards_left = |a: f64| DQuat::from_rotation_y(a);
    let rotation = match base {
        "eyeLookUp" => DQuat::from_rotation_x(-v),
        "eyeLookDown" => DQuat::from_rotation_x(v),
        "eyeLookOut" => towards_left(if side == 0 { h } else { -h }),
        "eyeLookIn" => towards_left(if side == 0 { -h } else { h }),
        _ => return None,
    };
    Some((side, rotation))
}

/// A part moves with a target when some vertex moves more than this (cm,
/// 0.2 mm): the reconstruction of Eq. 8 is global, so every expression
/// moves the whole head a little (up to 0.1-0.2 mm at the mouth and nose for
/// a blink or a brow on dev caricature 1).
pub const MOVED_CM: f64 = 2e-2;

/// One ICT expression's deltas: the head's and, per part, the part's.
type IctDeltas = (Vec<DVec3>, Vec<Vec<DVec3>>);

/// The targets that move one part.
#[derive(Clone, Debug, PartialEq)]
pub struct PartTargets {
    pub kind: PartKind,
    /// Indices into [`ExpressionTargets::names`] of the targets that move it.
    pub targets: Vec<usize>,
    /// Per moving target, the deltas (shape: the part's vertices, cm, +y up):
    /// placed on the expression head minus placed on the neutral head.
    pub deltas: Vec<Vec<DVec3>>,
}

/// The morph targets of one exported head.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpressionTargets {
    /// Target names (ARKit's or ICT's).
    pub names: Vec<String>,
    /// Per target, the head's deltas (shape 11248, cm, +y up): the head with
    /// the expression at weight 1 minus the exported head.
    pub head: Vec<Vec<DVec3>>,
    /// In the parts model's order; parts no target moves are absent.
    pub parts: Vec<PartTargets>,
}

impl ExpressionTargets {
    /// The targets of part `kind`, if any moves it.
    pub fn part(&self, kind: PartKind) -> Option<&PartTargets> {
        self.parts.iter().find(|p| p.kind == kind)
    }

    /// The head with target `name` at weight `t` (shape 11248, cm).
    pub fn head_at(&self, head: &[DVec3], name: &str, t: f64) -> Option<Vec<DVec3>> {
        let k = self.names.iter().position(|n| n == name)?;
        Some(
            head.iter()
                .zip(&self.head[k])
                .map(|(p, d)| *p + t * *d)
                .collect(),
        )
    }
}

/// The linear part `A` of the affine map taking the eyeball `reference` to
/// `placed` (same vertices; placing is affine, so this is exact up to
/// rounding): the least-squares `A` on the offsets from each centre.
fn placement_linear(reference: &[DVec3], placed: &[DVec3]) -> DMat3 {
    let mean = |p: &[DVec3]| p.iter().copied().sum::<DVec3>() / p.len().max(1) as f64;
    let (c_r, c_p) = (mean(reference), mean(placed));
    let outer = |a: DVec3, b: DVec3| DMat3::from_cols(a * b.x, a * b.y, a * b.z);
    let (mut m, mut s) = (DMat3::ZERO, DMat3::ZERO);
    for (p, q) in reference.iter().zip(placed) {
        let (u, v) = (*p - c_r, *q - c_p);
        m += outer(v, u);
        s += outer(u, u);
    }
    if s.determinant().abs() < 1e-12 {
        return DMat3::IDENTITY;
    }
    m * s.inverse()
}

/// The targets of `head` (the exported head of `result` at `exaggeration`),
/// one per name of `naming`, each the sum of its ICT expressions' deltas;
/// with `parts`, each part placed ([`place_parts`]) on every expression head.
#[allow(clippy::too_many_arguments)]
pub fn expression_targets(
    space: &DeformationSpace,
    parts: Option<&PartsModel>,
    result: &FitResult,
    head: &[DVec3],
    exaggeration: f64,
    basis: &ExpressionBasis,
    transfer: Transfer,
    naming: ExpressionNames,
) -> Result<ExpressionTargets, ExpressionError> {
    let targets = expression_targets_until(
        space,
        parts,
        result,
        head,
        exaggeration,
        basis,
        transfer,
        naming,
        &|| false,
    )?;
    Ok(targets.expect("never stopped"))
}

/// [`expression_targets`], polling `should_stop` before each ICT
/// expression (about 20 ms apart): None once it says stop (the editor's
/// solver thread, when a newer request comes).
#[allow(clippy::too_many_arguments)]
pub fn expression_targets_until(
    space: &DeformationSpace,
    parts: Option<&PartsModel>,
    result: &FitResult,
    head: &[DVec3],
    exaggeration: f64,
    basis: &ExpressionBasis,
    transfer: Transfer,
    naming: ExpressionNames,
    should_stop: &dyn Fn() -> bool,
) -> Result<Option<ExpressionTargets>, ExpressionError> {
    let frame = FittedFrame::new(space, result, head, exaggeration)?;
    let neutral_parts = match parts {
        Some(p) => place_parts(p, head)?,
        None => Vec::new(),
    };
    let recipes = target_recipes(&basis.names, naming);
    // Deltas per ICT expression that some target uses.
    let mut per_ict: Vec<Option<IctDeltas>> = vec![None; basis.names.len()];
    for r in &recipes {
        for &k in &r.ict {
            if per_ict[k].is_some() {
                continue;
            }
            if should_stop() {
                return Ok(None);
            }
            // An eyeLook target turns its eyeball in place: in the
            // eyeball's reference frame, where it is a sphere looking along
            // +z, `A R A^-1` with `A` the placement's linear part, so a
            // stretched eyeball keeps its shape and the iris slides over
            // it. Its placement on the expression head (which follows the
            // lids) is dropped, and the lids are kept off it.
            let look = eye_look_rotation(&basis.names[k]).and_then(|(side, turn)| {
                let kind = if side == 0 {
                    PartKind::EyeLeft
                } else {
                    PartKind::EyeRight
                };
                let model = parts?;
                let reference = model.part(kind)?;
                let j = neutral_parts.iter().position(|p| p.kind == kind)?;
                let neutral = &neutral_parts[j].positions;
                let a = placement_linear(&reference.geometry.positions, neutral);
                let centre = eyeball_centre(neutral, &reference.geometry.triangles);
                Some((j, side, centre, a, DMat3::from_quat(turn), model))
            });
            let mut e = frame.expression_head(space, basis, k, transfer)?;
            if let Some((_, side, centre, a, turn, model)) = look {
                keep_lids_off_eyeball(
                    head,
                    &mut e,
                    &TurnedEyeball {
                        centre,
                        placement: a,
                        turn,
                        clearance: &model.eye_clearance[side],
                    },
                );
            }
            let d_head: Vec<DVec3> = e.iter().zip(head).map(|(a, b)| *a - *b).collect();
            let d_parts: Vec<Vec<DVec3>> = match parts {
                Some(p) => place_parts(p, &e)?
                    .iter()
                    .zip(&neutral_parts)
                    .map(|(on_e, on_0)| {
                        on_e.positions
                            .iter()
                            .zip(&on_0.positions)
                            .map(|(a, b)| *a - *b)
                            .collect()
                    })
                    .collect(),
                None => Vec::new(),
            };
            let mut d_parts = d_parts;
            if let Some((j, _, centre, a, turn, _)) = look {
                let neutral = &neutral_parts[j].positions;
                let turn: DMat3 = if a.determinant().abs() > 1e-12 {
                    a * turn * a.inverse()
                } else {
                    frame.rotation * turn * frame.rotation.transpose()
                };
                for (d, p) in d_parts[j].iter_mut().zip(neutral) {
                    *d = centre + turn * (*p - centre) - *p;
                }
            }
            per_ict[k] = Some((d_head, d_parts));
        }
    }
    let sum = |lists: Vec<&Vec<DVec3>>| -> Vec<DVec3> {
        let mut out = lists[0].clone();
        for l in &lists[1..] {
            for (o, d) in out.iter_mut().zip(l.iter()) {
                *o += *d;
            }
        }
        out
    };
    let mut names = Vec::new();
    let mut head_deltas = Vec::new();
    let mut part_targets: Vec<PartTargets> = neutral_parts
        .iter()
        .map(|p| PartTargets {
            kind: p.kind,
            targets: Vec::new(),
            deltas: Vec::new(),
        })
        .collect();
    for r in &recipes {
        let ict: Vec<&IctDeltas> = r.ict.iter().filter_map(|&k| per_ict[k].as_ref()).collect();
        let index = names.len();
        names.push(r.name.clone());
        head_deltas.push(sum(ict.iter().map(|(h, _)| h).collect()));
        for (j, pt) in part_targets.iter_mut().enumerate() {
            let d = sum(ict.iter().map(|(_, p)| &p[j]).collect());
            if d.iter().any(|v| v.length() > MOVED_CM) {
                pt.targets.push(index);
                pt.deltas.push(d);
            }
        }
    }
    part_targets.retain(|p| !p.targets.is_empty());
    Ok(Some(ExpressionTargets {
        names,
        head: head_deltas,
        parts: part_targets,
    }))
}
