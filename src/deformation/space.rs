//! The deformation space `F = {f_l}` (Sec. 3.2, Eq. 3 and 4) built from the
//! ICT models, and reconstruction of a face from weights.

use faer::{Mat, MatRef};
use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use super::blend::{Blend, Weights, blend, sym_to6};
use super::compact_basis::CompactBasis;
use super::cotangent_weights::{EdgeWeights, cotangent_weights};
use super::deformation_gradient::{deformation_gradients, edge_second_moments};
use super::reconstruct::{ReconstructionPrecomputation, SolveError, reconstruct_from_gradients};
use super::shared_array::SharedMatrix;
use crate::face_model::{FaceModel, FaceModelError, LandmarkSets, NEUTRAL_MESH};
use crate::geometry::polar::polar_decomposition;
use crate::geometry::rotation::log_rotation;
use crate::landmarks::template::LandmarkTemplate;
use crate::mesh::{TriMesh, similarity_transform};

/// Which ICT meshes become basis models (the example set of Sec. 3.2, 5.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BasisSpec {
    /// The first `identity_modes` of ICT's identity PCA modes (identity000...).
    pub identity_modes: usize,
    /// Each identity model is `neutral + amplitude * (identityXXX - neutral)`,
    /// i.e. the mode at `amplitude` standard deviations.
    pub identity_amplitude: f64,
    /// How many expressions to take, chosen greedily for large differences
    /// from the reference and from each other (farthest-point order).
    pub expression_count: usize,
}

impl Default for BasisSpec {
    /// 75 identities and 23 expressions as in the paper; the identities at
    /// the amplitude of docs/method.md's example set (a choice, not a
    /// measured optimum).
    fn default() -> Self {
        Self {
            identity_modes: 75,
            identity_amplitude: 2.0,
            expression_count: 23,
        }
    }
}

/// Errors of building or using the deformation space.
#[derive(Debug, thiserror::Error)]
pub enum SpaceError {
    #[error(transparent)]
    FaceModel(#[from] FaceModelError),
    #[error(transparent)]
    Solve(#[from] SolveError),
    #[error("the face model has {available} {kind} meshes, {wanted} were asked for")]
    NotEnoughModels {
        kind: &'static str,
        available: usize,
        wanted: usize,
    },
    #[error("weights have {found} entries, the space has {expected} basis models")]
    WeightCount { expected: usize, found: usize },
    #[error("no basis model named {0:?} (see `caricature3d model info`)")]
    UnknownBasis(String),
}

/// The deformation space: reference, cotangent weights, and per basis model
/// the fields `log R_l,i` and `S'_l,i` (Eq. 4).
pub struct DeformationSpace {
    reference: TriMesh,
    landmark_sets: LandmarkSets,
    spec: BasisSpec,
    /// Basis model names (ICT file stems; identities carry their amplitude in
    /// the spec, not in the name).
    basis_names: Vec<String>,
    edge_weights: EdgeWeights,
    /// `A_i = sum_j c_ij e_ij e_ij^T` (shape n, cm^2).
    edge_moments: Vec<DMat3>,
    /// `(3n x m)`: column l holds `log R_l,i` as rotation vectors (radians);
    /// where the cache file's memory map holds it, there.
    log_rotations: SharedMatrix,
    /// `(6n x m)`: column l holds `S'_l,i = S_l,i - I` as (xx, yy, zz, xy, xz, yz).
    stretches: SharedMatrix,
    /// Width of the reference face area (cm).
    face_width: f64,
    /// Anchored vertex for reconstruction (the rearmost head vertex).
    anchor: usize,
    precomputation: ReconstructionPrecomputation,
    /// Gauss-Newton Hessian of `E_def` in `w` at `w = 0` (2m x 2m), the fixed
    /// model Hessian of the fast w-step.
    weight_hessian: Mat<f64>,
    /// The basis in the fast w-step's layout.
    compact: CompactBasis,
    /// The reference's mean 68-point template (built once, shared by the
    /// fit, detection and the editor).
    landmark_template: LandmarkTemplate,
}

/// The basis fields of a space as built or stored: `log R` (3n x m) and
/// `S'` (6n x m), and what a cache file also stores, the w-step's Hessian at
/// `w = 0` (2m x 2m) and its compact basis (`None`: derived).
pub struct StoredBasis {
    pub log_rotations: SharedMatrix,
    pub stretches: SharedMatrix,
    pub weight_hessian: Option<Mat<f64>>,
    pub compact: Option<CompactBasis>,
    /// Eq. 8's factored matrix, as a cache keeps it (`None`: factored).
    pub factor: Option<super::cholesky_factor::CholeskyFactor>,
}

/// What `build` reports while it works: (done, total, current model name).
pub type Progress<'a> = &'a mut dyn FnMut(usize, usize, &str);

impl DeformationSpace {
    /// The reference mesh (ICT numbering, cm).
    pub fn reference(&self) -> &TriMesh {
        &self.reference
    }
    /// The 68 landmark vertices and the jaw lines.
    pub fn landmark_sets(&self) -> &LandmarkSets {
        &self.landmark_sets
    }
    /// Which basis models the space holds.
    pub fn spec(&self) -> &BasisSpec {
        &self.spec
    }
    /// Basis model names (ICT file stems), shape m.
    pub fn basis_names(&self) -> &[String] {
        &self.basis_names
    }
    /// Cotangent weights `c_ij` of the reference.
    pub fn edge_weights(&self) -> &EdgeWeights {
        &self.edge_weights
    }
    /// `A_i = sum_j c_ij e_ij e_ij^T` (shape n, cm^2).
    pub fn edge_moments(&self) -> &[DMat3] {
        &self.edge_moments
    }
    /// `(3n x m)`: column l holds `log R_l,i` as rotation vectors (radians).
    pub fn log_rotations(&self) -> MatRef<'_, f64> {
        self.log_rotations.view()
    }
    /// `(6n x m)`: column l holds `S_l,i - I` as (xx, yy, zz, xy, xz, yz).
    pub fn stretches(&self) -> MatRef<'_, f64> {
        self.stretches.view()
    }
    /// The factored Laplacian of Eq. 8.
    pub fn precomputation(&self) -> &ReconstructionPrecomputation {
        &self.precomputation
    }
    /// The w-step's fixed model Hessian: Gauss-Newton at `w = 0` (2m x 2m).
    pub fn weight_hessian(&self) -> &Mat<f64> {
        &self.weight_hessian
    }
    /// The basis in the fast w-step's layout.
    pub fn compact(&self) -> &CompactBasis {
        &self.compact
    }
    /// The reference's mean 68-point template.
    pub fn landmark_template(&self) -> &LandmarkTemplate {
        &self.landmark_template
    }
    /// Width of the reference face area (cm).
    pub fn face_width(&self) -> f64 {
        self.face_width
    }
    /// Anchored vertex for reconstruction (the rearmost head vertex).
    pub fn anchor(&self) -> usize {
        self.anchor
    }
    pub fn basis_len(&self) -> usize {
        self.basis_names.len()
    }
    pub fn vertex_count(&self) -> usize {
        self.reference.vertex_count()
    }

    /// Builds the space from the face model: reads the reference and every
    /// basis mesh, aligns each rigidly to the reference, and computes
    /// `T_l,i` (Eq. 1), `T = R S` (polar), `log R` (Eq. 2), `S - I` (Eq. 3).
    pub fn build(
        model: &FaceModel,
        spec: &BasisSpec,
        progress: Progress,
    ) -> Result<Self, SpaceError> {
        let reference = model.reference.clone();
        let n = reference.vertex_count();
        let ew = cotangent_weights(&reference.positions, &reference.triangles);
        let rigid = rigid_vertices(model, n);
        let total = spec.identity_modes + model.expression_names.len() + 1;
        let mut done = 0usize;
        progress(done, total, NEUTRAL_MESH);

        if model.identity_names.len() < spec.identity_modes {
            return Err(SpaceError::NotEnoughModels {
                kind: "identity",
                available: model.identity_names.len(),
                wanted: spec.identity_modes,
            });
        }
        if model.expression_names.len() < spec.expression_count {
            return Err(SpaceError::NotEnoughModels {
                kind: "expression",
                available: model.expression_names.len(),
                wanted: spec.expression_count,
            });
        }
        let mut names = Vec::new();
        let mut shapes: Vec<Vec<DVec3>> = Vec::new();
        for name in model.identity_names.iter().take(spec.identity_modes) {
            shapes.push(basis_shape_with(model, spec, name, &rigid)?);
            names.push(name.clone());
            done += 1;
            progress(done, total, name);
        }
        let mut expressions = Vec::new();
        for name in &model.expression_names {
            expressions.push((name.clone(), basis_shape_with(model, spec, name, &rigid)?));
            done += 1;
            progress(done, total, name);
        }
        for idx in select_farthest(&reference.positions, &expressions, spec.expression_count) {
            names.push(expressions[idx].0.clone());
            shapes.push(std::mem::take(&mut expressions[idx].1));
        }
        let m = names.len();
        let mut log_rotations = Mat::<f64>::zeros(3 * n, m);
        let mut stretches = Mat::<f64>::zeros(6 * n, m);
        for (l, shape) in shapes.iter().enumerate() {
            let t = deformation_gradients(&reference.positions, shape, &reference.triangles, &ew);
            for (i, ti) in t.iter().enumerate() {
                let polar = polar_decomposition(*ti);
                let w = log_rotation(polar.rotation);
                for k in 0..3 {
                    log_rotations[(3 * i + k, l)] = w[k];
                }
                let s = sym_to6(polar.stretch - DMat3::IDENTITY);
                for k in 0..6 {
                    stretches[(6 * i + k, l)] = s[k];
                }
            }
        }
        progress(total, total, "done");
        Self::assemble(
            reference,
            model.landmark_sets.clone(),
            spec.clone(),
            names,
            StoredBasis {
                log_rotations: SharedMatrix::from_mat(&log_rotations),
                stretches: SharedMatrix::from_mat(&stretches),
                weight_hessian: None,
                compact: None,
                factor: None,
            },
        )
    }

    /// Derives everything that is cheap to recompute (weights, moments, the
    /// factorisation) from the stored parts; the w-step's Hessian and the
    /// compact basis when they are not given (a cache file stores both).
    pub fn assemble(
        reference: TriMesh,
        landmark_sets: LandmarkSets,
        spec: BasisSpec,
        basis_names: Vec<String>,
        basis: StoredBasis,
    ) -> Result<Self, SpaceError> {
        let StoredBasis {
            log_rotations,
            stretches,
            weight_hessian,
            compact,
            factor,
        } = basis;
        let n = reference.vertex_count();
        let face_width = crate::mesh::x_extent(
            &reference.positions,
            0..crate::face_model::FACE_AREA_VERTICES.min(n),
        );
        let anchor = (crate::face_model::FACE_AREA_VERTICES.min(n)..n)
            .min_by(|&a, &b| {
                reference.positions[a]
                    .z
                    .total_cmp(&reference.positions[b].z)
            })
            .unwrap_or(0);
        // The f32 layout on a second thread while the Poisson system is
        // factored: they were most of the decode time of a cache load.
        let (rest, compact) = crate::util::join(
            "space-compact-basis",
            || {
                let edge_weights = cotangent_weights(&reference.positions, &reference.triangles);
                let edge_moments = edge_second_moments(&reference.positions, &edge_weights);
                let precomputation = match factor {
                    Some(f) => {
                        ReconstructionPrecomputation::with_factor(n, &edge_weights, anchor, f)?
                    }
                    None => ReconstructionPrecomputation::new(n, &edge_weights, anchor)?,
                };
                let weight_hessian = match weight_hessian {
                    Some(h) => h,
                    None => super::weight_hessian::hessian_at_zero(
                        log_rotations.view(),
                        stretches.view(),
                        &edge_moments,
                    ),
                };
                Ok::<_, SpaceError>((edge_weights, edge_moments, precomputation, weight_hessian))
            },
            || compact.unwrap_or_else(|| CompactBasis::new(log_rotations.view(), stretches.view())),
        );
        let (edge_weights, edge_moments, precomputation, weight_hessian) = rest?;
        let landmark_template =
            LandmarkTemplate::from_reference(&reference.positions, &landmark_sets.landmarks);
        Ok(Self {
            reference,
            landmark_sets,
            spec,
            basis_names,
            edge_weights,
            edge_moments,
            log_rotations,
            stretches,
            face_width,
            anchor,
            precomputation,
            weight_hessian,
            compact,
            landmark_template,
        })
    }

    /// Eq. 5 for all vertices.
    pub fn blend(&self, w: &Weights) -> Result<Blend, SpaceError> {
        self.check_weights(w)?;
        Ok(blend(self.log_rotations(), self.stretches(), w))
    }

    pub fn check_weights(&self, w: &Weights) -> Result<(), SpaceError> {
        let m = self.basis_len();
        if w.rotation.len() != m || w.scale.len() != m {
            return Err(SpaceError::WeightCount {
                expected: m,
                found: w.rotation.len().max(w.scale.len()),
            });
        }
        Ok(())
    }

    /// Reconstructs the face for weights `w` (Eq. 7, 8), anchored so that the
    /// anchor vertex stays where it is on the reference.
    pub fn reconstruct(&self, w: &Weights) -> Result<Vec<DVec3>, SpaceError> {
        let t = self.blend(w)?.gradients();
        Ok(reconstruct_from_gradients(
            &self.precomputation,
            &self.reference.positions,
            &self.edge_weights,
            &t,
            self.reference.positions[self.anchor],
        ))
    }

    /// Index of basis model `name`.
    pub fn basis_index(&self, name: &str) -> Result<usize, SpaceError> {
        self.basis_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| SpaceError::UnknownBasis(name.to_string()))
    }
}

/// The example model `name` as the space sees it: an identity mode at the
/// spec's amplitude, or an expression, rigidly aligned to the reference.
pub fn basis_shape(
    model: &FaceModel,
    spec: &BasisSpec,
    name: &str,
) -> Result<Vec<DVec3>, SpaceError> {
    let rigid = rigid_vertices(model, model.reference.vertex_count());
    basis_shape_with(model, spec, name, &rigid)
}

fn basis_shape_with(
    model: &FaceModel,
    spec: &BasisSpec,
    name: &str,
    rigid: &[usize],
) -> Result<Vec<DVec3>, SpaceError> {
    let raw = model.load_positions(name)?;
    Ok(basis_shape_from(model, spec, name, &raw, rigid))
}

/// [`basis_shape`] of the shape `name` whose positions `raw` are already
/// loaded ([`FaceModel::load_positions`]), aligned on `rigid`
/// ([`rigid_vertices`]): for callers that need the raw positions too, so
/// the file is read and parsed once.
pub fn basis_shape_from(
    model: &FaceModel,
    spec: &BasisSpec,
    name: &str,
    raw: &[DVec3],
    rigid: &[usize],
) -> Vec<DVec3> {
    let reference = &model.reference.positions;
    if name.starts_with("identity") {
        let shape: Vec<DVec3> = reference
            .iter()
            .zip(raw)
            .map(|(p, q)| *p + (*q - *p) * spec.identity_amplitude)
            .collect();
        align_rigidly(&shape, reference, rigid)
    } else {
        align_rigidly(raw, reference, rigid)
    }
}

/// ICT's rigid vertices (`idx_to_rigid_verts`) inside the kept region, or all
/// vertices when the list is missing.
pub fn rigid_vertices(model: &FaceModel, n: usize) -> Vec<usize> {
    let list = model
        .source
        .read_model_file("vertex_indices.json")
        .ok()
        .and_then(|j| serde_json::from_str::<serde_json::Value>(&j).ok())
        .and_then(|v| {
            v.get("idx_to_rigid_verts")?.as_array().map(|a| {
                a.iter()
                    .filter_map(|x| x.as_u64())
                    .map(|x| x as usize)
                    .filter(|&x| x < n)
                    .collect::<Vec<_>>()
            })
        })
        .unwrap_or_default();
    if list.len() >= 3 {
        list
    } else {
        (0..n).collect()
    }
}

/// Rigid (rotation + translation) alignment of `shape` to `reference`,
/// fitted on the vertices `on` and applied to all.
fn align_rigidly(shape: &[DVec3], reference: &[DVec3], on: &[usize]) -> Vec<DVec3> {
    let a: Vec<DVec3> = on.iter().map(|&i| shape[i]).collect();
    let b: Vec<DVec3> = on.iter().map(|&i| reference[i]).collect();
    let (_, r, t) = similarity_transform(&a, &b, false);
    shape.iter().map(|p| r * *p + t).collect()
}

/// Greedy farthest-point selection of `count` shapes: first the one farthest
/// (RMS vertex distance) from the reference, then each time the one whose
/// distance to the reference and all chosen shapes is largest.
fn select_farthest(
    reference: &[DVec3],
    shapes: &[(String, Vec<DVec3>)],
    count: usize,
) -> Vec<usize> {
    let dist = |a: &[DVec3], b: &[DVec3]| crate::mesh::rms_distance(a, b);
    let mut nearest: Vec<f64> = shapes.iter().map(|(_, s)| dist(s, reference)).collect();
    let mut chosen = Vec::new();
    while chosen.len() < count.min(shapes.len()) {
        let (best, _) = nearest
            .iter()
            .enumerate()
            .filter(|(i, _)| !chosen.contains(i))
            .max_by(|a, b| a.1.total_cmp(b.1))
            .expect("a shape is left");
        chosen.push(best);
        for (i, (_, s)) in shapes.iter().enumerate() {
            nearest[i] = nearest[i].min(dist(s, &shapes[best].1));
        }
    }
    chosen
}
