//! The evaluation of Sec. 5.2 (Table 1): our fit and the paper's baselines
//! (3DMM, 3DMM(-), the FaceWarehouse stand-in, each also followed by ARAP
//! onto the landmarks) on one image's landmarks, with the figures of each
//! result: landmark RMS (`E_error = sqrt(E_lan / 68)`, pixels), inverted
//! triangles, crossing triangle pairs away from the lips, `E_def` against the
//! deformation space, time. [`table_csv`] and [`table_markdown`] format a
//! run over many images; `caricature3d eval` adds the files, the pictures
//! and the chart (docs/evaluation.md).

use std::time::Instant;

use glam::{DVec2, DVec3};

use crate::baselines::arap::{ArapConstraints, ArapPrecomputation};
use crate::baselines::linear_model::{LinearFitSettings, LinearModel, fit_linear};
use crate::deformation::DeformationSpace;
use crate::deformation::extract_weights::extract_weights;
use crate::deformation::reconstruct::SolveError;
use crate::face_model::{FaceModel, FaceModelError};
use crate::fitting::{Camera, FitError, FitPrecomputation, FitSettings, fit, landmark_rms};
use crate::landmarks::Landmarks;
use crate::mesh::{count_crossing_triangle_pairs, count_inverted_triangles};

/// Identity modes of the linear baselines (as the paper's 3DMM).
pub const LINEAR_IDENTITY_MODES: usize = 100;

/// The methods of Table 1, in the table's order.
pub const METHODS: [&str; 7] = [
    "Ours",
    "3DMM",
    "3DMM(-)",
    "FWH",
    "3DMM+ARAP",
    "3DMM(-)+ARAP",
    "FWH+ARAP",
];

/// The linear baselines: (name, name with ARAP, `lambda_reg`, expression
/// weights boxed to [0, 1]).
const BASELINES: [(&str, &str, f64, bool); 3] = [
    ("3DMM", "3DMM+ARAP", 3000.0, false),
    ("3DMM(-)", "3DMM(-)+ARAP", 0.0, false),
    ("FWH", "FWH+ARAP", 3000.0, true),
];

#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(transparent)]
    Fit(#[from] FitError),
    #[error(transparent)]
    FaceModel(#[from] FaceModelError),
    #[error("ARAP: {0}")]
    Arap(#[from] SolveError),
}

/// One method's result on one image.
#[derive(Clone, Debug)]
pub struct EvalRow {
    pub image: String,
    /// One of [`METHODS`].
    pub method: &'static str,
    /// Landmark RMS over all 68 points (pixels).
    pub rms_px: f64,
    /// Triangles whose normal turned against the reference's.
    pub inverted: usize,
    /// Pairs of crossing triangles away from the lips.
    pub crossing: usize,
    /// `E_def` (Eq. 9, normalised by the face width squared) of the mesh
    /// against the deformation space: how well the space's best weights
    /// explain it.
    pub e_def: f64,
    pub time_ms: f64,
}

/// A mesh the evaluation made (shape n, cm, ICT numbering), for pictures.
pub struct EvalMesh {
    pub method: &'static str,
    pub positions: Vec<DVec3>,
}

/// Everything the evaluation reuses across images: the space, its fit
/// precomputation, the linear model and the lip triangles.
pub struct Evaluation<'a> {
    space: &'a DeformationSpace,
    pre: &'a FitPrecomputation,
    linear: LinearModel,
    lips: Vec<bool>,
}

impl<'a> Evaluation<'a> {
    /// Loads the linear model ([`LINEAR_IDENTITY_MODES`] identities and all
    /// of ICT's expressions) from `model`.
    pub fn new(
        model: &FaceModel,
        space: &'a DeformationSpace,
        pre: &'a FitPrecomputation,
    ) -> Result<Self, EvalError> {
        Ok(Self {
            space,
            pre,
            linear: LinearModel::load(model, LINEAR_IDENTITY_MODES)?,
            lips: lip_triangles(space),
        })
    }

    /// Every method of [`METHODS`] on one image (`landmarks` in image pixels,
    /// y down, inside `image_size`): the rows in [`METHODS`]'s order for
    /// Ours, then per baseline the plain fit and its ARAP; and the meshes of
    /// Ours and the three plain baselines.
    pub fn evaluate_image(
        &self,
        image: &str,
        landmarks: &Landmarks,
        image_size: [u32; 2],
    ) -> Result<(Vec<EvalRow>, Vec<EvalMesh>), EvalError> {
        let space = self.space;
        let mut rows = Vec::new();
        let mut meshes = Vec::new();
        let t = Instant::now();
        let ours = fit(
            space,
            self.pre,
            landmarks,
            image_size,
            &FitSettings::default(),
            None,
            &|| false,
        )?;
        rows.push(self.row(image, "Ours", &ours.positions, ours.rms_px.all, t));
        meshes.push(EvalMesh {
            method: "Ours",
            positions: ours.positions,
        });
        for (name, arap_name, lambda_reg, expression_box) in BASELINES {
            let t = Instant::now();
            let settings = LinearFitSettings {
                lambda_reg,
                expression_box,
                iterations: 6,
                camera_landmarks: FitSettings::default().camera_landmarks,
            };
            let base = fit_linear(
                &self.linear,
                self.pre,
                &space.landmark_sets().landmarks,
                landmarks,
                image_size,
                &settings,
            )?;
            rows.push(self.row(image, name, &base.positions, base.rms_px.all, t));
            let t = Instant::now();
            let (moved, rms) = arap_onto_landmarks(
                &base.positions,
                &space.reference().triangles,
                &base.landmark_vertices,
                &base.camera,
                landmarks,
            )?;
            rows.push(self.row(image, arap_name, &moved, rms, t));
            meshes.push(EvalMesh {
                method: name,
                positions: base.positions,
            });
        }
        Ok((rows, meshes))
    }

    /// The row of one result; `started` is when its method began (the
    /// quality figures are not timed).
    fn row(
        &self,
        image: &str,
        method: &'static str,
        positions: &[DVec3],
        rms_px: f64,
        started: Instant,
    ) -> EvalRow {
        let time_ms = started.elapsed().as_secs_f64() * 1e3;
        let (inverted, crossing, e_def) = self.quality(positions);
        EvalRow {
            image: image.to_string(),
            method,
            rms_px,
            inverted,
            crossing,
            e_def,
            time_ms,
        }
    }

    /// (inverted triangles, crossing pairs away from the lips, E_def / W^2).
    fn quality(&self, positions: &[DVec3]) -> (usize, usize, f64) {
        let space = self.space;
        let triangles = &space.reference().triangles;
        let inverted = count_inverted_triangles(&space.reference().positions, positions, triangles);
        let crossing = count_crossing_triangle_pairs(positions, triangles, &|t| self.lips[t]);
        let lm = crate::lm::LmSettings {
            max_iterations: 30,
            energy_tolerance: 1e-4,
            ..Default::default()
        };
        let width = space.face_width();
        let (_, report) = extract_weights(space, positions, space.weight_hessian(), &lm);
        let e_def = report.final_energy / (width * width);
        (inverted, crossing, e_def)
    }
}

/// Triangles of the lips (within 0.75 mouth widths of the mouth's centre on
/// the reference), where closed lips already touch and cross on ICT's mesh.
/// Shape: one flag per reference triangle.
pub fn lip_triangles(space: &DeformationSpace) -> Vec<bool> {
    let r = &space.reference().positions;
    let lm = space.landmark_sets().landmarks;
    let centre = (48..68).map(|k| r[lm[k] as usize]).sum::<DVec3>() / 20.0;
    let width = r[lm[48] as usize].distance(r[lm[54] as usize]);
    space
        .reference()
        .triangles
        .iter()
        .map(|t| {
            ((r[t[0] as usize] + r[t[1] as usize] + r[t[2] as usize]) / 3.0).distance(centre)
                < 0.75 * width
        })
        .collect()
}

/// ARAP (`baselines::arap`, 10 iterations; Fig. 7) from `positions` (shape
/// n, cm) onto the landmarks (image pixels) seen through `camera`, the 68
/// `vertices` pulled to them: the moved mesh and its landmark RMS over all
/// 68 (pixels).
pub fn arap_onto_landmarks(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    vertices: &[u32; 68],
    camera: &Camera,
    landmarks: &Landmarks,
) -> Result<(Vec<DVec3>, f64), EvalError> {
    let targets: Vec<(u32, DVec2)> = vertices
        .iter()
        .zip(&landmarks.points)
        .map(|(&v, p)| (v, DVec2::new(p[0], -p[1])))
        .collect();
    let c = ArapConstraints {
        handles: &[],
        landmarks: &targets,
        camera: Some(camera),
        handle_weight: 0.0,
        landmark_weight: 1e4,
    };
    let pre = ArapPrecomputation::new(positions, triangles, &c)?;
    let moved = pre.solve(positions, 10);
    let projected: Vec<[f64; 2]> = vertices
        .iter()
        .map(|&v| camera.project(moved[v as usize]))
        .collect();
    let rms = landmark_rms(&projected, &landmarks.points)?.all;
    Ok((moved, rms))
}

/// The mean of `value` over the rows of `method` (0 rows: 0).
pub fn method_mean(rows: &[EvalRow], method: &str, value: impl Fn(&EvalRow) -> f64) -> f64 {
    let sel: Vec<&EvalRow> = rows.iter().filter(|r| r.method == method).collect();
    sel.iter().map(|r| value(r)).sum::<f64>() / sel.len().max(1) as f64
}

/// Every row as CSV, with a header line.
pub fn table_csv(rows: &[EvalRow]) -> String {
    let mut csv = String::from(
        "image,method,rms_px,inverted_triangles,crossing_pairs_away_from_lips,e_def,time_ms\n",
    );
    for r in rows {
        csv.push_str(&format!(
            "{},{},{:.5},{},{},{:.5},{:.1}\n",
            r.image, r.method, r.rms_px, r.inverted, r.crossing, r.e_def, r.time_ms
        ));
    }
    csv
}

/// The means per method (Table 1's layout) and the per-image RMS /
/// inverted triangles, as Markdown; `images` in the order to list them.
pub fn table_markdown(rows: &[EvalRow], images: &[String]) -> String {
    let mut md = String::from(
        "## Mean landmark RMS (E_error = sqrt(E_lan / 68), pixels) and mesh quality\n\n| method | mean RMS (px) | mean inverted triangles | mean crossing pairs away from the lips | mean E_def | mean time (ms) |\n| --- | --- | --- | --- | --- | --- |\n",
    );
    for m in METHODS {
        md.push_str(&format!(
            "| {m} | {:.4} | {:.1} | {:.1} | {:.4} | {:.0} |\n",
            method_mean(rows, m, |r| r.rms_px),
            method_mean(rows, m, |r| r.inverted as f64),
            method_mean(rows, m, |r| r.crossing as f64),
            method_mean(rows, m, |r| r.e_def),
            method_mean(rows, m, |r| r.time_ms),
        ));
    }
    md.push_str("\n## Per image (RMS px / inverted triangles)\n\n| image |");
    for m in METHODS {
        md.push_str(&format!(" {m} |"));
    }
    md.push_str("\n| --- |");
    for _ in METHODS {
        md.push_str(" --- |");
    }
    md.push('\n');
    for stem in images {
        md.push_str(&format!("| {stem} |"));
        for m in METHODS {
            if let Some(r) = rows.iter().find(|r| &r.image == stem && r.method == m) {
                md.push_str(&format!(" {:.4} / {} |", r.rms_px, r.inverted));
            }
        }
        md.push('\n');
    }
    md
}
