//! What comes back from the background threads, once per frame: the
//! solver's events ([`super::solver_worker::WorkerEvent`]: loading, the
//! space ready, meshes, expressions, exports) and the automatic landmarks
//! ([`super::detection`]).

use super::EditorApp;
use super::detection::DetectionJob;
use super::solver_worker::WorkerEvent;

impl EditorApp {
    pub(super) fn handle_worker_events(&mut self) {
        for event in self.worker.poll() {
            match event {
                WorkerEvent::Loading(what) => self.notices.set_loading(Some(what)),
                WorkerEvent::LoadFailed(e) => {
                    self.notices.set_loading(None);
                    self.notices
                        .error(format!("the face model could not be loaded: {e}"));
                }
                WorkerEvent::Ready(info) => {
                    self.notices.set_loading(None);
                    if let Some(viewport) = &mut self.viewport {
                        viewport.set_topology(&info.space.reference().triangles);
                        if self.solve.last_mesh().is_none()
                            && let Err(e) = viewport.set_mesh(&info.reference_mesh, &[])
                        {
                            self.notices.error(e);
                        }
                    }
                    self.space_info = Some(info);
                    self.place_template();
                }
                WorkerEvent::Solved(mesh) => {
                    if let Some(viewport) = &mut self.viewport
                        && let Err(e) = self.expressions.show_on(viewport, &mesh)
                    {
                        self.notices.error(e);
                    }
                    self.solve.received(mesh);
                }
                WorkerEvent::Expressions(solved) => self.expressions.set_targets(&solved),
                WorkerEvent::ExpressionsFailed { message, .. } => self
                    .notices
                    .error(format!("the expressions could not be computed: {message}")),
                WorkerEvent::SolveFailed { message, .. } => {
                    self.notices.error(format!("the fit failed: {message}"))
                }
                WorkerEvent::Exported { path, result } => match result {
                    Ok(()) => self.notices.notice(format!("exported {}", path.display())),
                    Err(e) => self.notices.error(format!("export failed: {e}")),
                },
            }
        }
    }

    /// Detects landmarks on the current image in the background;
    /// `automatic`: started on its own for an image opened without
    /// landmarks (its result replaces only an untouched template).
    pub(super) fn start_detection(&mut self, automatic: bool) {
        let (Some(image), Some(path), Some(editor)) = (
            self.document.image().cloned(),
            self.document.image_path().map(|p| p.to_path_buf()),
            self.document.editor(),
        ) else {
            return;
        };
        let ctx = self.ctx.clone();
        self.detection = DetectionJob::start(
            self.detector.clone(),
            image,
            path,
            automatic,
            editor.revision(),
            move || ctx.request_repaint(),
        );
        if self.detection.is_none() {
            self.notices.error("cannot start the landmark detection");
        }
    }

    pub(super) fn handle_detection(&mut self) {
        let Some(result) = self.detection.as_ref().and_then(DetectionJob::poll) else {
            return;
        };
        let Some(job) = self.detection.take() else {
            return;
        };
        if self.document.image_path() != Some(job.image_path.as_path()) {
            return;
        }
        let Some(editor) = self.document.editor_mut() else {
            return;
        };
        match result {
            Ok(landmarks) => {
                if job.automatic {
                    // Only over an untouched template.
                    if editor.revision() == job.revision {
                        editor.replace(landmarks);
                        self.notices.notice("landmarks detected");
                    }
                } else {
                    editor.set_all("detect landmarks", landmarks.clone());
                    editor.set_automatic(landmarks);
                    self.notices.notice("landmarks detected");
                }
            }
            Err(e) if job.automatic => self.notices.notice(format!(
                "no automatic landmarks ({e}): the template is placed"
            )),
            Err(e) => self
                .notices
                .error(format!("landmark detection failed: {e}")),
        }
    }
}
