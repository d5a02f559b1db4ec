//! The solver thread's work: a fit (preview or final) and the mesh it
//! shows, the last fit with another k, an export, and the objects the
//! viewport draws for a fit.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::DVec3;

use super::expression_job;
use super::messages::{
    ExaggerationRequest, ExportRequest, SolveKind, SolveRequest, SolvedMesh, ViewObject,
    WorkerEvent,
};
use super::worker_loop::{Kept, Shared, State, WarmStart, prepare_warm_start};
use crate::deformation::DeformationSpace;
use crate::expressions::{ExpressionNames, Transfer};
use crate::fitting::{FitPhase, FitResult, StopCheck, StopToken, fit_from};
use crate::parts::PartsModel;
use crate::pipeline::{FACE_OBJECT, bake_head_textures, fit_for_export, head_objects};
use crate::render::RenderMesh;

/// The last fit's mesh with another k.
pub(super) fn exaggerate(state: &State, request: ExaggerationRequest) -> WorkerEvent {
    let ExaggerationRequest { id, exaggeration } = request;
    let Some(kept) = &state.last else {
        return WorkerEvent::SolveFailed {
            id,
            message: "nothing is fitted yet".into(),
        };
    };
    match view_objects(&state.space, state.parts.as_deref(), kept, exaggeration) {
        Ok((objects, markers_in_world)) => WorkerEvent::Solved(Box::new(SolvedMesh {
            id,
            fit_id: kept.request.id,
            fit: kept.fit.clone(),
            kind: kept.request.kind,
            objects,
            markers_in_world,
            exaggeration,
            solve_ms: 0.0,
            bake_ms: 0.0,
            stopped: kept.fit.stopped(),
            changed_at: Instant::now(),
        })),
        Err(message) => WorkerEvent::SolveFailed { id, message },
    }
}

/// Writes the final fit of `export`'s landmarks and settings, as
/// `caricature3d fit` does; fits them first unless the last final fit was
/// for them.
pub(super) fn export_final(state: &mut State, export: &ExportRequest) -> Result<(), String> {
    let size = [export.image.width(), export.image.height()];
    let fit = match &state.last_final {
        Some(kept)
            if kept
                .request
                .same_fit(&export.landmarks, size, &export.settings) =>
        {
            kept.fit.clone()
        }
        _ => Arc::new(
            fit_for_export(
                &state.space,
                &state.pre,
                &export.landmarks,
                size,
                &export.settings,
                &|| false,
            )
            .map_err(|e| e.to_string())?,
        ),
    };
    crate::pipeline::write_result_with_expressions(
        &export.path,
        &state.space,
        state.parts.as_deref(),
        &fit,
        &export.image,
        export.exaggeration,
        state
            .expressions
            .as_deref()
            .map(|basis| crate::pipeline::ExpressionOptions {
                basis,
                transfer: Transfer::default(),
                names: ExpressionNames::default(),
                animation: export.animation.as_deref().filter(|_| {
                    !matches!(
                        crate::export::Format::from_path(&export.path),
                        Ok(crate::export::Format::Obj)
                    )
                }),
            }),
    )
    .map_err(|e| e.to_string())
}

/// The worker's stop check: newer landmarks stop a fit after its first
/// P'-step ([`StopToken`]); the test hook's panic fires at the first check.
struct SolveStop<'a> {
    token: StopToken<'a>,
    panic_next_fit: &'a AtomicBool,
}

impl StopCheck for SolveStop<'_> {
    fn should_stop(&self, phase: FitPhase) -> bool {
        if self.panic_next_fit.swap(false, Ordering::SeqCst) {
            panic!("a panic injected into the fit by the test hook");
        }
        self.token.should_stop(phase)
    }
}

/// Fits one request; every solve started yields a mesh that meets its
/// landmarks, even while they change at every frame.
pub(super) fn solve(state: &mut State, request: SolveRequest, shared: &Shared<'_>) -> WorkerEvent {
    let start = Instant::now();
    let id = request.id;
    let newer = || shared.newest_id.load(Ordering::SeqCst) > id;
    let should_stop = SolveStop {
        token: StopToken::after_first_p_step(&newer),
        panic_next_fit: shared.panic_next_fit,
    };
    let result = match request.kind {
        SolveKind::Preview => {
            // Prepared while the worker waited, or now if it had no time.
            prepare_warm_start(state, shared);
            let start = match &state.warm_start {
                Some(WarmStart::Ready(s)) => Some(s),
                _ => None,
            };
            fit_from(
                &state.space,
                &state.pre,
                &request.landmarks,
                request.image_size,
                &request.settings,
                start,
                &should_stop,
            )
        }
        SolveKind::Final => fit_for_export(
            &state.space,
            &state.pre,
            &request.landmarks,
            request.image_size,
            &request.settings,
            &should_stop,
        ),
    };
    let solve_ms = start.elapsed().as_secs_f64() * 1e3;
    let fit = match result {
        Ok(fit) => Arc::new(fit),
        Err(e) => {
            return WorkerEvent::SolveFailed {
                id,
                message: e.to_string(),
            };
        }
    };
    // A fit that ran no w-step (a drag's one-iteration preview) ends at the
    // weights it started from: the prepared start is still the next one's,
    // so the worker does not blend and reconstruct it again (15 ms) while
    // the next change waits.
    let start_holds = matches!(
        &state.warm_start,
        Some(WarmStart::Ready(s)) if s.weights().same_bits(&fit.weights)
    );
    if !start_holds {
        state.warm_start = Some(WarmStart::Owed(fit.weights.clone()));
    }
    // Cut short by newer landmarks (a fit that finished its last iteration
    // as they came is whole).
    let stopped = fit.stopped();
    let bake_start = Instant::now();
    let textures = match (&request.image, request.kind, stopped) {
        (Some(image), SolveKind::Final, false) => {
            match bake_head_textures(&state.space, state.parts.as_deref(), &fit, image) {
                Ok(t) => Some(t),
                Err(e) => {
                    return WorkerEvent::SolveFailed {
                        id,
                        message: e.to_string(),
                    };
                }
            }
        }
        _ => None,
    };
    let bake_ms = bake_start.elapsed().as_secs_f64() * 1e3;
    let kept = Kept {
        fit: fit.clone(),
        request: SolveRequest {
            // A final fit cut short is kept as a preview.
            kind: if stopped {
                SolveKind::Preview
            } else {
                request.kind
            },
            ..request.clone()
        },
        textures,
    };
    let outcome = view_objects(
        &state.space,
        state.parts.as_deref(),
        &kept,
        request.exaggeration,
    );
    if kept.request.kind == SolveKind::Final {
        state.last_final = Some(kept.clone());
    }
    state.last = Some(kept);
    state.targets_owed = None;
    if outcome.is_ok() {
        expression_job::owe_targets(state, id, request.exaggeration);
    }
    match outcome {
        Ok((objects, markers_in_world)) => WorkerEvent::Solved(Box::new(SolvedMesh {
            id,
            fit_id: id,
            fit,
            kind: request.kind,
            objects,
            markers_in_world,
            exaggeration: request.exaggeration,
            solve_ms,
            bake_ms,
            stopped,
            changed_at: request.changed_at,
        })),
        Err(message) => WorkerEvent::SolveFailed { id, message },
    }
}

/// The objects the viewport shows for `kept` at exaggeration `k`: for a
/// final fit with textures, exactly the export's objects
/// ([`crate::pipeline::head_objects`]); otherwise the preview face.
fn view_objects(
    space: &DeformationSpace,
    parts: Option<&PartsModel>,
    kept: &Kept,
    k: f64,
) -> Result<(Vec<ViewObject>, Vec<[f32; 3]>), String> {
    let Some(textures) = &kept.textures else {
        let (mesh, markers) = viewport_mesh(space, &kept.fit, k)?;
        let object = ViewObject {
            name: FACE_OBJECT.to_string(),
            mesh,
            triangles: Arc::new(space.reference().triangles.clone()),
            texture: None,
            seams: None,
        };
        return Ok((vec![object], markers));
    };
    let head = head_objects(space, parts, &kept.fit, textures, k).map_err(|e| e.to_string())?;
    let markers = markers_in_world(&kept.fit, &head[0].positions);
    let objects = head
        .into_iter()
        .map(|o| ViewObject {
            mesh: RenderMesh::from_positions(&o.positions, &o.triangles, Some(render_uv(&o.uv))),
            name: o.name,
            triangles: o.triangles,
            texture: Some(o.texture),
            seams: o.seams,
        })
        .collect();
    Ok((objects, markers))
}

/// Export texture coordinates (v up) as the renderer takes them (v down).
fn render_uv(uv: &[[f32; 2]]) -> Vec<[f32; 2]> {
    uv.iter().map(|[u, v]| [*u, 1.0 - *v]).collect()
}

fn markers_in_world(fit: &FitResult, positions: &[DVec3]) -> Vec<[f32; 3]> {
    fit.landmark_vertices
        .iter()
        .map(|&v| positions[v as usize].as_vec3().to_array())
        .collect()
}

/// The preview face for `fit` with exaggeration `k`: the export's positions
/// ([`crate::pipeline::head_positions`]), normals, and the export's texture
/// coordinates (the fixed unwrap of the reference), so that the last baked
/// texture stays on the face while it moves.
pub fn viewport_mesh(
    space: &DeformationSpace,
    fit: &FitResult,
    k: f64,
) -> Result<(RenderMesh, Vec<[f32; 3]>), String> {
    let positions = crate::pipeline::head_positions(space, fit, k).map_err(|e| e.to_string())?;
    let uv = render_uv(&crate::fitting::texture::cylindrical_uv(
        &space.reference().positions,
    ));
    let mesh = RenderMesh::from_positions(&positions, &space.reference().triangles, Some(uv));
    let markers = markers_in_world(fit, &positions);
    Ok((mesh, markers))
}
