//! Each ICT expression in the deformation space, two ways:
//!
//! - its own fields: `log R_k,i` and `S'_k,i = S_k,i - I` of ICT's
//!   expression mesh k against the reference (Eq. 1-3, exactly as the space
//!   computes its basis models), so that it can be blended with the fit's
//!   weights as one more basis model at weight 1 (Eq. 5);
//! - optionally its weights `e_k`, those that best describe the mesh in the
//!   space's 98-model basis (Eq. 9-10 by `extract_weights`, from `w = 0`).
//!   Only 23 of ICT's expressions are basis models, so `e_k` of the others
//!   is a projection that loses much of them (docs/expressions.md, "The transfers").
//!
//! ICT's expression meshes are the neutral face with the expression, so no
//! neutral is subtracted: both are relative to the reference (`w = 0`).
//! [`expression_basis`] keeps the result in memory for the life of the
//! process (one entry per face model, basis and choice; not on disk).

use std::sync::{Arc, Mutex};

use glam::{DMat3, DVec3};

use super::ExpressionError;
use crate::deformation::deformation_gradient::deformation_gradients;
use crate::deformation::extract_weights::extract_weights;
use crate::deformation::space::{basis_shape_from, rigid_vertices};
use crate::deformation::{DeformationSpace, Weights};
use crate::face_model::FaceModel;
use crate::geometry::polar::polar_decomposition;
use crate::geometry::rotation::log_rotation;
use crate::lm::LmSettings;
use crate::mesh::{facing_vertex_pairs, near_lips};

/// One expression's deformation against the reference, per vertex.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpressionField {
    /// `log R_k,i` as rotation vectors (shape n, radians).
    pub log_rotations: Vec<DVec3>,
    /// `S'_k,i = S_k,i - I` (shape n, symmetric).
    pub stretches: Vec<DMat3>,
}

/// ICT's expressions as the transfers need them.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpressionBasis {
    /// ICT's expression names (the face model's `expression_names`).
    pub names: Vec<String>,
    /// Per expression, its own deformation fields.
    pub fields: Vec<ExpressionField>,
    /// `e_k` per expression (each of the space's basis length), when
    /// extracted.
    pub weights: Option<Vec<Weights>>,
    /// ICT's per-vertex offsets `expression_k - neutral` (shape 11248 each,
    /// cm, ICT's model frame, +y up), for the naive transfer.
    pub offsets: Vec<Vec<DVec3>>,
    /// ICT's neutral head (shape 11248, cm), the offsets' base.
    pub neutral: Vec<DVec3>,
    /// Vertex pairs of the space's reference across an air gap (the crease
    /// under the chin, the lids' margins, the lips: [`facing_vertex_pairs`]
    /// within [`FACING_RADIUS_CM`]), whose gaps the composed transfer keeps
    /// from closing further than ICT's own expression closes them.
    pub facing_pairs: Vec<(u32, u32)>,
}

/// [`facing_vertex_pairs`] of the space's reference, less those near the
/// lips (within a quarter of the mouth width of a lip landmark vertex, as
/// "away from the lips" is measured): the lips' own contact is the
/// expression's, and the mouth's parts fill it.
fn gap_pairs(space: &DeformationSpace) -> Vec<(u32, u32)> {
    let reference = space.reference();
    let l = space.landmark_sets().landmarks;
    let near = near_lips(&reference.positions, &l[48..68], [l[48], l[54]], 0.25);
    facing_vertex_pairs(
        &reference.positions,
        &reference.triangles,
        FACING_RADIUS_CM,
        FACING_MIN_COS,
    )
    .into_iter()
    .filter(|&(u, v)| !near[u as usize] && !near[v as usize])
    .collect()
}

/// How far apart (cm, on the reference) two sides of a gap may be to be
/// watched by the composed transfer.
pub const FACING_RADIUS_CM: f64 = 4.0;

/// How squarely two sides of a gap must face each other (cosine of the
/// angle between each one's normal and the line to the other: 60 degrees).
pub const FACING_MIN_COS: f64 = 0.25;

impl ExpressionBasis {
    /// The fields (and with `project`, `e_k`) of every expression of
    /// `model` in `space`, spread over the available cores.
    pub fn extract(
        space: &DeformationSpace,
        model: &FaceModel,
        project: bool,
    ) -> Result<Self, ExpressionError> {
        let names = model.expression_names.clone();
        if names.is_empty() {
            return Err(ExpressionError::NoExpressions);
        }
        let n = space.vertex_count();
        let neutral = &model.reference.positions;
        let lm = LmSettings::default();
        let threads = std::thread::available_parallelism()
            .map(|t| t.get())
            .unwrap_or(1)
            .clamp(1, names.len());
        let rigid = rigid_vertices(model, model.reference.vertex_count());
        type One = (Option<Weights>, ExpressionField, Vec<DVec3>);
        let one = |name: &String| -> Result<One, ExpressionError> {
            // Read and parsed once: aligned for the fields, raw for the offsets.
            let raw = model.load_positions(name)?;
            let aligned = basis_shape_from(model, space.spec(), name, &raw, &rigid);
            if aligned.len() != n || neutral.len() != n {
                return Err(ExpressionError::HeadSize {
                    expected: n,
                    found: aligned.len(),
                });
            }
            let w = if project {
                Some(extract_weights(space, &aligned, space.weight_hessian(), &lm).0)
            } else {
                None
            };
            let t = deformation_gradients(
                &space.reference().positions,
                &aligned,
                &space.reference().triangles,
                space.edge_weights(),
            );
            let (log_rotations, stretches) = t
                .iter()
                .map(|ti| {
                    let polar = polar_decomposition(*ti);
                    (
                        log_rotation(polar.rotation),
                        polar.stretch - DMat3::IDENTITY,
                    )
                })
                .unzip();
            let offsets = raw.iter().zip(neutral).map(|(e, p)| *e - *p).collect();
            Ok((
                w,
                ExpressionField {
                    log_rotations,
                    stretches,
                },
                offsets,
            ))
        };
        let chunk = names.len().div_ceil(threads);
        // One part per core on named threads (or all on this thread inside
        // `util::on_one_thread`, as batch's workers run), in order.
        let results: Vec<Result<One, ExpressionError>> =
            crate::util::map_parts(names.chunks(chunk).collect(), |part| {
                part.iter().map(one).collect::<Vec<_>>()
            })
            .into_iter()
            .flatten()
            .collect();
        let mut weights = Vec::with_capacity(names.len());
        let mut fields = Vec::with_capacity(names.len());
        let mut offsets = Vec::with_capacity(names.len());
        for r in results {
            let (w, f, o) = r?;
            weights.extend(w);
            fields.push(f);
            offsets.push(o);
        }
        Ok(Self {
            names,
            fields,
            weights: project.then_some(weights),
            offsets,
            neutral: neutral.clone(),
            facing_pairs: gap_pairs(space),
        })
    }
}

/// [`ExpressionBasis::extract`], cached in memory per process, keyed by the
/// face model's fingerprint, the basis spec, the basis names and `project`.
pub fn expression_basis(
    space: &DeformationSpace,
    model: &FaceModel,
    project: bool,
) -> Result<Arc<ExpressionBasis>, ExpressionError> {
    static CACHE: Mutex<Vec<(u64, Arc<ExpressionBasis>)>> = Mutex::new(Vec::new());
    let mut h = crate::util::Fnv64::new();
    h.write(&crate::deformation::cache::cache_key(model, space.spec())?.to_le_bytes());
    for name in space.basis_names() {
        h.write(name.as_bytes());
        h.write(&[0]);
    }
    h.write(&[project as u8]);
    let key = h.finish();
    if let Some((_, b)) = CACHE
        .lock()
        .ok()
        .and_then(|c| c.iter().find(|(k, _)| *k == key).cloned())
    {
        return Ok(b);
    }
    let basis = Arc::new(ExpressionBasis::extract(space, model, project)?);
    if let Ok(mut c) = CACHE.lock() {
        c.push((key, basis.clone()));
    }
    Ok(basis)
}
