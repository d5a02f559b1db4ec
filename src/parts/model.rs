//! The precomputation: how each reference part hangs on the reference head.

use std::collections::{HashMap, HashSet};

use glam::DVec3;

use super::eyeball_extent::EyeballExtent;
use super::{PartKind, PartsError, UPPER_TEETH};
use crate::face_model::{FaceModel, KEPT_VERTICES, PartGeometry};
use crate::mesh::uv_seams::SeamedUv;

/// ICT's jaw-opening expression: it tells the lower jaw's parts from the
/// upper jaw's.
pub const JAW_OPEN_MESH: &str = "jawOpen";
/// Head vertices within this distance (cm) of a tooth row's reference
/// centroid drive that row.
pub const JAW_DRIVER_RADIUS_CM: f64 = 5.0;

/// The jaw's opening is checked against the skin at every this-many-th of
/// the 1,516 lower-teeth vertices away from the mouth opening (ICT numbers
/// them along the teeth, about a millimetre apart): each check looks up
/// their nearest skin vertex, and checking all of them in the opening's
/// bisection made placing the parts ten times slower (2 -> 20-30 ms, for
/// every expression target too).
pub const JAW_SKIN_CHECK_STRIDE: usize = 8;

/// A soft part's vertex follows the residual motion of the rim vertices
/// within this distance (cm), fading to none at it.
pub const RIM_FALLOFF_CM: f64 = 1.5;
/// Rim vertices a soft vertex interpolates between.
const RIM_NEIGHBOURS: usize = 8;

/// How a part's vertex moves with the head.
#[derive(Clone, Debug)]
pub(crate) enum Motion {
    /// The eye opening's ring transform (eye side 0 left, 1 right).
    Eye { side: usize },
    /// The blend `(1 - w) upper + w lower` of the jaws' similarities, one
    /// `w` (shape `n_part`, [0, 1]) per vertex.
    Jaw { lower_weight: Vec<f64> },
}

/// One rim vertex's share of a soft vertex's residual motion.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RimWeight {
    pub head_vertex: u32,
    pub weight: f64,
}

/// A reference part and how it is placed.
#[derive(Clone, Debug)]
pub struct ReferencePart {
    pub kind: PartKind,
    /// Reference geometry (ICT numbering within the range).
    pub geometry: PartGeometry,
    /// Texture coordinates (u right, v up): ICT's, except on the eyeballs,
    /// which use [`eyeball_seamed_uv`](super::eye_texture::eyeball_seamed_uv).
    pub uv: SeamedUv,
    pub(crate) motion: Motion,
    /// Soft parts: per vertex, the rim vertices whose residual motion it
    /// follows (weights sum to the falloff, 0 far from the rim).
    pub(crate) rim_weights: Option<Vec<Vec<RimWeight>>>,
    /// `(local vertex, head vertex)`: part vertices stitched to the head in
    /// ICT (by the bridge polygons, which the exports drop); placed exactly
    /// on their head vertex so the seam stays closed.
    pub(crate) attached: Vec<(u32, u32)>,
    /// Mouth socket, gums and tongue: the vertices kept under the skin of
    /// the cheeks and chin ([`super::skin_clearance`]); empty elsewhere.
    pub(crate) skin_checked: Vec<u32>,
}

/// How an eyeball is kept behind the lids: its reference shape and the lid
/// vertices around it, each with the clearance from the eyeball it must
/// keep (in the eyeball's reference frame, along the ray from its centre).
#[derive(Clone, Debug)]
pub struct EyeClearance {
    /// Median distance of the sclera's vertices from the centre
    /// ([`EyeballExtent::centre`]) (cm).
    pub radius_cm: f64,
    /// `(head vertex, clearance to keep, cm)`: the lid vertices in front
    /// of the eyeball's centre within [`LID_BAND_CM`] of its surface, each
    /// to keep its clearance on the reference, at most [`LID_GAP_CM`].
    pub lids: Vec<(u32, f64)>,
    /// The reference eyeball's reach by the angle from its gaze (the
    /// cornea's bulge in front of the sphere).
    pub extent: EyeballExtent,
}

/// Lid vertices this far (cm) outside the eyeball's surface are checked.
pub const LID_BAND_CM: f64 = 0.6;
/// The gap (cm, reference frame) kept between lid and eyeball, or less where
/// ICT's own lids are closer.
pub const LID_GAP_CM: f64 = 0.05;

/// Everything about the reference head and parts that placing reuses.
#[derive(Clone, Debug)]
pub struct PartsModel {
    /// The reference head (shape 11248, cm).
    pub head_reference: Vec<DVec3>,
    pub parts: Vec<ReferencePart>,
    /// The head's boundary loops around the eye openings ([left, right],
    /// head vertex indices, in loop order).
    pub eye_rims: [Vec<u32>; 2],
    /// The head's boundary loop of the mouth (the inner lips).
    pub mouth_rim: Vec<u32>,
    /// The lips' inner skin: head vertices within
    /// [`LIP_TUCK_RADIUS_CM`](super::lip_tuck::LIP_TUCK_RADIUS_CM) of
    /// `mouth_rim` on the reference.
    pub inner_lips: Vec<u32>,
    /// Per eye ([left, right]): what keeps its eyeball behind the lids.
    pub eye_clearance: [EyeClearance; 2],
    /// Head vertices that carry the upper teeth (near them, still in jawOpen).
    pub upper_jaw: Vec<u32>,
    /// Head vertices that carry the lower teeth (near them, moving with the
    /// jaw in jawOpen).
    pub lower_jaw: Vec<u32>,
    /// The jaw's hinge (reference, cm): the point on the left-right axis
    /// about which ICT's jawOpen turns the lower teeth (their least-squares
    /// rotation in the y-z plane).
    pub jaw_pivot: DVec3,
    /// The head vertices of the lower inner lip's landmarks (65-67).
    pub lower_lip: Vec<u32>,
    /// How far ICT's jawOpen turns the lower inner lip about the hinge per
    /// radian it turns the lower teeth.
    pub lip_turn_per_jaw_turn: f64,
    /// The lower teeth's reference positions (cm; ICT 19247..21450): what
    /// the jaw turns, and what its turn is checked against the skin on.
    pub lower_teeth: Vec<DVec3>,
    /// Every [`JAW_SKIN_CHECK_STRIDE`]th of the lower teeth (indices into
    /// `lower_teeth`) away from the mouth opening: the jaw opens no further
    /// than keeps them under the skin.
    pub lower_teeth_checked: Vec<u32>,
    /// The reference head's triangles (for its vertex normals).
    pub head_triangles: Vec<[u32; 3]>,
    /// Head vertices away from the mouth opening: the skin the mouth's
    /// parts stay under.
    pub mouth_skin: Vec<u32>,
}

/// Boundary loops of `triangles` (vertex indices in loop order).
pub fn boundary_loops(triangles: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let mut directed: HashSet<(u32, u32)> = HashSet::with_capacity(triangles.len() * 3);
    for t in triangles {
        for k in 0..3 {
            directed.insert((t[k], t[(k + 1) % 3]));
        }
    }
    let mut next: HashMap<u32, u32> = HashMap::new();
    for &(a, b) in &directed {
        if !directed.contains(&(b, a)) {
            next.insert(a, b);
        }
    }
    let mut starts: Vec<u32> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut seen = HashSet::new();
    let mut loops = Vec::new();
    for s in starts {
        if seen.contains(&s) {
            continue;
        }
        let mut lp = vec![s];
        seen.insert(s);
        let mut c = next[&s];
        while c != s && seen.insert(c) {
            lp.push(c);
            match next.get(&c) {
                Some(&n) => c = n,
                None => break,
            }
        }
        loops.push(lp);
    }
    loops
}

/// The centre of the rotation about the x axis that best carries each pair's
/// first point to its second (`pairs` shape k, cm): the 2D Procrustes
/// rotation of their (y, z) about the centroids, and the point it leaves in
/// place, `(I - R) p = c' - R c` (x: the centroid's). Where the motion is no
/// rotation (less than 1e-6 rad), the centroid.
pub fn hinge_pivot(pairs: &[(DVec3, DVec3)]) -> DVec3 {
    let n = pairs.len().max(1) as f64;
    let c0 = pairs.iter().map(|p| p.0).sum::<DVec3>() / n;
    let c1 = pairs.iter().map(|p| p.1).sum::<DVec3>() / n;
    let centred: Vec<(DVec3, DVec3)> = pairs.iter().map(|(a, b)| (*a - c0, *b - c1)).collect();
    let angle = turn_about(DVec3::ZERO, &centred);
    if angle.abs() < 1e-6 {
        return c0;
    }
    let (sin, cos) = angle.sin_cos();
    // t = c1 - R c0 in (y, z); solve (I - R) p = t.
    let t = (
        c1.y - (cos * c0.y - sin * c0.z),
        c1.z - (sin * c0.y + cos * c0.z),
    );
    let (a, b, c, d) = (1.0 - cos, sin, -sin, 1.0 - cos);
    let det = a * d - b * c;
    DVec3::new(c0.x, (d * t.0 - b * t.1) / det, (a * t.1 - c * t.0) / det)
}

/// The least-squares turn (radians) about the x-parallel axis through
/// `pivot` that carries each pair's first point towards its second (`pairs`
/// shape k, cm; 2D Procrustes of their (y, z) about the pivot's). A
/// positive turn is `y' = y cos - z sin`: it takes the front (+z) down, as
/// a jaw opens.
pub fn turn_about(pivot: DVec3, pairs: &[(DVec3, DVec3)]) -> f64 {
    let (mut dot, mut cross) = (0.0, 0.0);
    for (a, b) in pairs {
        let (u, v) = (*a - pivot, *b - pivot);
        dot += u.y * v.y + u.z * v.z;
        cross += u.y * v.z - u.z * v.y;
    }
    cross.atan2(dot)
}

fn centroid(points: impl Iterator<Item = DVec3>) -> DVec3 {
    let (mut sum, mut n) = (DVec3::ZERO, 0usize);
    for p in points {
        sum += p;
        n += 1;
    }
    sum / n.max(1) as f64
}

impl PartsModel {
    /// Reads the reference parts and ICT's jawOpen from `model` and works out
    /// the rims, the jaw drivers and the per-vertex weights.
    pub fn new(model: &FaceModel) -> Result<Self, PartsError> {
        let ranges: Vec<_> = PartKind::ALL.iter().map(|k| k.ict_vertices()).collect();
        let geometries = model.reference_parts(&ranges)?;
        let jaw_open = model.load_all_positions(JAW_OPEN_MESH)?;
        let neutral_all = {
            // The neutral positions of every ICT vertex: head + parts.
            let mut all = model.reference.positions.clone();
            let end = ranges.iter().map(|r| r.end).max().unwrap_or(0) as usize;
            all.resize(end.max(all.len()), DVec3::ZERO);
            for g in &geometries {
                let s = g.first_vertex as usize;
                all[s..s + g.positions.len()].copy_from_slice(&g.positions);
            }
            all
        };
        if jaw_open.len() < neutral_all.len() {
            return Err(PartsError::HeadSize {
                expected: neutral_all.len(),
                found: jaw_open.len(),
            });
        }
        let head = model.reference.positions.clone();
        let landmarks = model.landmark_sets.landmarks;
        let lm_centre =
            |r: std::ops::Range<usize>| centroid(r.map(|k| head[landmarks[k] as usize]));
        let loops = boundary_loops(&model.reference.triangles);
        let nearest_loop = |c: DVec3| -> Vec<u32> {
            loops
                .iter()
                .min_by(|a, b| {
                    let da = centroid(a.iter().map(|&v| head[v as usize])).distance(c);
                    let db = centroid(b.iter().map(|&v| head[v as usize])).distance(c);
                    da.total_cmp(&db)
                })
                .cloned()
                .unwrap_or_default()
        };
        let eye_rims = [
            nearest_loop(lm_centre(super::EYE_LANDMARKS[0].clone())),
            nearest_loop(lm_centre(super::EYE_LANDMARKS[1].clone())),
        ];
        let mouth_rim = nearest_loop(lm_centre(super::INNER_LIP_LANDMARKS));
        for (rim, name) in [
            (&eye_rims[0], "eye_left"),
            (&eye_rims[1], "eye_right"),
            (&mouth_rim, "mouth_socket"),
        ] {
            if rim.len() < 8 {
                return Err(PartsError::TooFewDrivers {
                    part: name,
                    found: rim.len(),
                    needed: 8,
                });
            }
        }
        // The jaw weight of every ICT vertex: its jawOpen displacement along
        // the lower teeth's mean displacement, relative to it.
        let lower_teeth = UPPER_TEETH.end..PartKind::Teeth.ict_vertices().end;
        let jaw_motion = centroid(
            lower_teeth
                .clone()
                .map(|v| jaw_open[v as usize] - neutral_all[v as usize]),
        );
        let jaw_weight = |v: usize| -> f64 {
            let d = jaw_open[v] - neutral_all[v];
            (d.dot(jaw_motion) / jaw_motion.length_squared().max(1e-12)).clamp(0.0, 1.0)
        };
        let upper_centre = centroid(UPPER_TEETH.map(|v| neutral_all[v as usize]));
        let lower_centre = centroid(lower_teeth.clone().map(|v| neutral_all[v as usize]));
        let upper_jaw: Vec<u32> = (0..KEPT_VERTICES as u32)
            .filter(|&v| {
                head[v as usize].distance(upper_centre) < JAW_DRIVER_RADIUS_CM
                    && jaw_weight(v as usize) < 0.1
            })
            .collect();
        let lower_jaw: Vec<u32> = (0..KEPT_VERTICES as u32)
            .filter(|&v| {
                head[v as usize].distance(lower_centre) < JAW_DRIVER_RADIUS_CM
                    && jaw_weight(v as usize) > 0.6
            })
            .collect();
        for (set, name) in [
            (&upper_jaw, "the upper teeth"),
            (&lower_jaw, "the lower teeth"),
        ] {
            if set.len() < 20 {
                return Err(PartsError::TooFewDrivers {
                    part: if name.contains("upper") {
                        "upper teeth"
                    } else {
                        "lower teeth"
                    },
                    found: set.len(),
                    needed: 20,
                });
            }
        }
        let eye_clearance = [PartKind::EyeLeft, PartKind::EyeRight].map(|kind| {
            let g = &geometries[PartKind::ALL.iter().position(|k| *k == kind).unwrap_or(0)];
            let sclera = &g.positions[..super::SCLERA_LEFT.len().min(g.positions.len())];
            let extent = EyeballExtent::new(&g.positions, &g.triangles);
            let centre = extent.centre;
            let mut radii: Vec<f64> = sclera.iter().map(|p| p.distance(centre)).collect();
            radii.sort_by(f64::total_cmp);
            let radius_cm = radii.get(radii.len() / 2).copied().unwrap_or(1.0);
            let lids = (0..KEPT_VERTICES as u32)
                .filter_map(|v| {
                    let u = head[v as usize] - centre;
                    let clear = extent.clearance_cm(u);
                    (u.z > 0.0 && clear < LID_BAND_CM).then_some((v, clear.min(LID_GAP_CM)))
                })
                .collect();
            EyeClearance {
                radius_cm,
                lids,
                extent,
            }
        });
        let mouth_skin = super::skin_clearance::away_from_opening(&head, &head, &mouth_rim);
        let mut parts = Vec::new();
        for (kind, geometry) in PartKind::ALL.iter().copied().zip(geometries) {
            let first = geometry.first_vertex as usize;
            let motion = match kind.eye_side() {
                Some(side) => Motion::Eye { side },
                None => Motion::Jaw {
                    lower_weight: (0..geometry.positions.len())
                        .map(|k| {
                            let v = first + k;
                            if kind == PartKind::Teeth {
                                if (v as u32) < UPPER_TEETH.end {
                                    0.0
                                } else {
                                    1.0
                                }
                            } else {
                                jaw_weight(v)
                            }
                        })
                        .collect(),
                },
            };
            let rim: Option<&[u32]> = match kind {
                PartKind::EyeSocketLeft => Some(&eye_rims[0]),
                PartKind::EyeSocketRight => Some(&eye_rims[1]),
                PartKind::MouthSocket | PartKind::GumsTongue => Some(&mouth_rim),
                _ => None,
            };
            let rim_weights = rim.map(|rim| {
                geometry
                    .positions
                    .iter()
                    .map(|p| rim_weights_of(*p, rim, &head))
                    .collect()
            });
            let mut attached = Vec::new();
            if rim.is_some() {
                let range = kind.ict_vertices();
                for poly in &geometry.bridges {
                    for k in 0..poly.len() {
                        let (v, a, b) = (
                            poly[k],
                            poly[(k + 1) % poly.len()],
                            poly[(k + poly.len() - 1) % poly.len()],
                        );
                        if !range.contains(&v) {
                            continue;
                        }
                        let head_neighbour =
                            [a, b].into_iter().find(|&h| (h as usize) < KEPT_VERTICES);
                        if let Some(h) = head_neighbour {
                            let local = v - range.start;
                            if !attached.iter().any(|&(l, _)| l == local) {
                                attached.push((local, h));
                            }
                        }
                    }
                }
            }
            let uv = if kind.is_eyeball() {
                super::eye_texture::eyeball_seamed_uv(
                    &geometry.positions,
                    super::SCLERA_LEFT.len(),
                    &geometry.triangles,
                )
            } else {
                SeamedUv::per_vertex(geometry.uv.clone(), &geometry.triangles)
            };
            let skin_checked = match kind {
                PartKind::MouthSocket | PartKind::GumsTongue => {
                    super::skin_clearance::away_from_opening(&geometry.positions, &head, &mouth_rim)
                }
                _ => Vec::new(),
            };
            parts.push(ReferencePart {
                kind,
                uv,
                geometry,
                motion,
                rim_weights,
                attached,
                skin_checked,
            });
        }
        // Each lower tooth's neutral and jawOpen position.
        let teeth_open: Vec<(DVec3, DVec3)> = lower_teeth
            .clone()
            .map(|v| (neutral_all[v as usize], jaw_open[v as usize]))
            .collect();
        let jaw_pivot = hinge_pivot(&teeth_open);
        let lower_lip: Vec<u32> = (65..68).map(|k| landmarks[k]).collect();
        let lips_open: Vec<(DVec3, DVec3)> = lower_lip
            .iter()
            .map(|&v| (neutral_all[v as usize], jaw_open[v as usize]))
            .collect();
        let teeth_turn = turn_about(jaw_pivot, &teeth_open);
        let lip_turn = turn_about(jaw_pivot, &lips_open);
        let lip_turn_per_jaw_turn = if teeth_turn > 1e-6 && lip_turn > 1e-6 {
            lip_turn / teeth_turn
        } else {
            1.0
        };
        let lower_teeth_reference: Vec<DVec3> = teeth_open.iter().map(|p| p.0).collect();
        let inner_lips: Vec<u32> = (0..KEPT_VERTICES as u32)
            .filter(|&v| {
                mouth_rim.iter().any(|&r| {
                    head[r as usize].distance(head[v as usize])
                        < super::lip_tuck::LIP_TUCK_RADIUS_CM
                })
            })
            .collect();
        let lower_teeth_checked: Vec<u32> =
            super::skin_clearance::away_from_opening(&lower_teeth_reference, &head, &mouth_rim)
                .into_iter()
                .step_by(JAW_SKIN_CHECK_STRIDE)
                .collect();
        Ok(Self {
            head_reference: head,
            parts,
            eye_rims,
            mouth_rim,
            inner_lips,
            eye_clearance,
            upper_jaw,
            lower_jaw,
            jaw_pivot,
            lower_lip,
            lip_turn_per_jaw_turn,
            lower_teeth_checked,
            lower_teeth: lower_teeth_reference,
            head_triangles: model.reference.triangles.clone(),
            mouth_skin,
        })
    }

    pub fn part(&self, kind: PartKind) -> Option<&ReferencePart> {
        self.parts.iter().find(|p| p.kind == kind)
    }
}

/// Shepard weights `1 / (d^2 + 0.01)` over the nearest rim vertices, scaled
/// to sum to the falloff `(1 - d_min / RIM_FALLOFF_CM)^2` (0 beyond it).
fn rim_weights_of(p: DVec3, rim: &[u32], head: &[DVec3]) -> Vec<RimWeight> {
    let mut near: Vec<(f64, u32)> = rim
        .iter()
        .map(|&v| (head[v as usize].distance(p), v))
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    near.truncate(RIM_NEIGHBOURS);
    let d_min = near.first().map_or(f64::INFINITY, |n| n.0);
    let falloff = (1.0 - d_min / RIM_FALLOFF_CM).max(0.0).powi(2);
    if falloff <= 0.0 {
        return Vec::new();
    }
    let raw: Vec<f64> = near.iter().map(|(d, _)| 1.0 / (d * d + 0.01)).collect();
    let total: f64 = raw.iter().sum();
    near.iter()
        .zip(raw)
        .map(|(&(_, v), w)| RimWeight {
            head_vertex: v,
            weight: falloff * w / total,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points turned about a known x-parallel axis (and moved along it,
    /// which the pivot ignores) give back a point of that axis.
    #[test]
    fn the_hinge_pivot_is_the_centre_of_the_turn() {
        let pivot = DVec3::new(0.0, -0.5, 1.8);
        let turn = glam::DMat3::from_rotation_x(0.3);
        let pairs: Vec<(DVec3, DVec3)> = (0..40)
            .map(|k| {
                let k = k as f64;
                let p = DVec3::new(k.sin() * 2.0, -3.0 + (k * 0.7).cos(), 6.0 + (k * 1.3).sin());
                (p, turn * (p - pivot) + pivot)
            })
            .collect();
        assert!((turn_about(pivot, &pairs) - 0.3).abs() < 1e-12);
        let found = hinge_pivot(&pairs);
        assert!(
            (found.y - pivot.y).abs() < 1e-9 && (found.z - pivot.z).abs() < 1e-9,
            "{found}"
        );
        // No turn: the centroid.
        let still: Vec<(DVec3, DVec3)> = pairs.iter().map(|&(p, _)| (p, p)).collect();
        let centroid = still.iter().map(|p| p.0).sum::<DVec3>() / still.len() as f64;
        assert!(hinge_pivot(&still).distance(centroid) < 1e-12);
    }
}
