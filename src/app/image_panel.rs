//! The caricature with its 68 landmarks: zoom at the cursor (wheel), pan
//! (middle drag, or drag with space held), fit to the panel, the contours
//! joining the points, hover names, dragging points, box and ctrl-click
//! selection, and dragging a face box for the template.
//!
//! Coordinates: landmarks follow `io::landmarks`' pixel origin (the top-left
//! pixel's centre at (0, 0)); `screen = image corner + zoom * (image + 1/2)`
//! ([`screen_from_image_at`]), the image corner being panel origin + pan.

use std::collections::BTreeSet;

use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};

use crate::landmarks::{
    CORNER_OFFSET_PX, LANDMARK_CONTOURS, LANDMARK_COUNT, Landmarks, landmark_name,
};

/// Where the image point `p` (landmark coordinates) is drawn when the image's
/// top-left corner is at `corner` and one pixel is `zoom` screen points wide:
/// pixel (i, j) fills `corner + zoom * [i, i + 1] x [j, j + 1]`, so its centre
/// (i, j) lands in the middle of that square.
pub fn screen_from_image_at(corner: Pos2, zoom: f32, p: [f64; 2]) -> Pos2 {
    corner
        + Vec2::new(
            (p[0] + CORNER_OFFSET_PX) as f32,
            (p[1] + CORNER_OFFSET_PX) as f32,
        ) * zoom
}

/// How close (screen pixels) the pointer must be to pick a landmark.
pub const PICK_RADIUS_PX: f32 = 9.0;

/// What the user did in the panel this frame.
#[derive(Clone, Debug, PartialEq)]
pub enum PanelAction {
    /// A drag of the points in `indices` begins.
    BeginDrag {
        indices: BTreeSet<usize>,
    },
    /// The dragged points move by this much (image pixels).
    DragBy {
        delta_in_image: [f64; 2],
    },
    EndDrag,
    /// Replace the selection (or add to it).
    Select {
        indices: BTreeSet<usize>,
        additive: bool,
    },
    /// Ctrl-click on a point.
    ToggleSelected(usize),
    ClearSelection,
    /// A face box was dragged: `[x0, y0, x1, y1]` in image pixels.
    FaceBox([f64; 4]),
}

#[derive(Clone, Copy, Debug)]
enum Drag {
    Points {
        last_in_image: [f64; 2],
    },
    /// Follows the pointer from where the button went down.
    Pan {
        last_in_screen: Pos2,
    },
    Select {
        start_in_screen: Pos2,
        additive: bool,
    },
    FaceBox {
        start_in_image: [f64; 2],
    },
}

pub struct ImagePanel {
    texture: Option<egui::TextureHandle>,
    image_size: [u32; 2],
    /// Screen points per image pixel.
    zoom: f32,
    /// Where the image's top-left corner is, from the panel's top-left.
    pan_in_screen: Vec2,
    fit_pending: bool,
    drag: Option<Drag>,
    /// The landmark under the pointer.
    pub hovered: Option<usize>,
    /// Dragging on empty image draws a face box (else it selects).
    pub face_box_mode: bool,
    /// Landmarks the fit held back to keep the head clean (the reach
    /// limit), with where the head's landmark vertex lands instead (image
    /// pixels, y down): drawn as a line from the point to a ring.
    pub held_back_in_image: Vec<(usize, [f64; 2])>,
    last_rect: Rect,
}

impl Default for ImagePanel {
    fn default() -> Self {
        Self {
            texture: None,
            image_size: [1, 1],
            zoom: 1.0,
            pan_in_screen: Vec2::ZERO,
            fit_pending: true,
            drag: None,
            hovered: None,
            face_box_mode: false,
            held_back_in_image: Vec::new(),
            last_rect: Rect::NOTHING,
        }
    }
}

impl ImagePanel {
    /// Shows a new image (fitted to the panel on the next frame).
    pub fn set_image(&mut self, ctx: &egui::Context, image: &image::RgbaImage) {
        let size = [image.width() as usize, image.height() as usize];
        let colour = egui::ColorImage::from_rgba_unmultiplied(size, image.as_raw());
        self.texture = Some(ctx.load_texture("caricature", colour, egui::TextureOptions::LINEAR));
        self.image_size = [image.width(), image.height()];
        self.fit_pending = true;
        self.drag = None;
    }

    pub fn fit_to_panel(&mut self) {
        self.fit_pending = true;
    }

    pub fn zoom(&self) -> f32 {
        self.zoom
    }

    /// The panel's rectangle on the last frame.
    pub fn rect(&self) -> Rect {
        self.last_rect
    }

    pub fn screen_from_image(&self, p: [f64; 2]) -> Pos2 {
        screen_from_image_at(self.last_rect.min + self.pan_in_screen, self.zoom, p)
    }

    pub fn image_from_screen(&self, p: Pos2) -> [f64; 2] {
        let v = (p - self.last_rect.min - self.pan_in_screen) / self.zoom;
        [
            f64::from(v.x) - CORNER_OFFSET_PX,
            f64::from(v.y) - CORNER_OFFSET_PX,
        ]
    }

    fn fit(&mut self, rect: Rect) {
        let [w, h] = self.image_size.map(|v| v.max(1) as f32);
        let margin = 8.0;
        let avail = (rect.size() - Vec2::splat(2.0 * margin)).max(Vec2::splat(1.0));
        self.zoom = (avail.x / w).min(avail.y / h).max(1e-3);
        self.pan_in_screen = (rect.size() - Vec2::new(w, h) * self.zoom) * 0.5;
    }

    fn nearest(&self, landmarks: &Landmarks, pos: Pos2) -> Option<usize> {
        landmarks
            .points
            .iter()
            .enumerate()
            .map(|(k, p)| (k, self.screen_from_image(*p).distance(pos)))
            .filter(|(_, d)| *d <= PICK_RADIUS_PX)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, _)| k)
    }

    /// Draws the panel into `ui` (all the space it is given) and returns the
    /// user's actions.
    pub fn image_panel_ui(
        &mut self,
        ui: &mut egui::Ui,
        landmarks: &Landmarks,
        selection: &BTreeSet<usize>,
    ) -> Vec<PanelAction> {
        let mut actions = Vec::new();
        let empty = Landmarks { points: Vec::new() };
        let landmarks = if landmarks.points.len() == LANDMARK_COUNT {
            landmarks
        } else {
            &empty
        };
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, Sense::click_and_drag());
        self.last_rect = rect;
        if self.fit_pending && rect.width() > 1.0 && rect.height() > 1.0 {
            self.fit(rect);
            self.fit_pending = false;
        }
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, Color32::from_gray(32));
        let Some(texture) = &self.texture else {
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "Open an image (File menu, or drop it here)",
                egui::FontId::proportional(16.0),
                Color32::GRAY,
            );
            return actions;
        };

        let (pointer, space_down, ctrl, shift, scroll, middle_down) = ui.input(|i| {
            (
                i.pointer.hover_pos(),
                i.key_down(egui::Key::Space),
                i.modifiers.command || i.modifiers.ctrl,
                i.modifiers.shift,
                i.smooth_scroll_delta().y,
                i.pointer.middle_down(),
            )
        });

        // Zoom at the cursor.
        if let Some(pos) = pointer.filter(|p| rect.contains(*p))
            && scroll != 0.0
        {
            let anchor = self.image_from_screen(pos);
            self.zoom = (self.zoom * (scroll * 0.002).exp()).clamp(0.02, 64.0);
            let moved = self.screen_from_image(anchor);
            self.pan_in_screen += pos - moved;
        }

        // Drags.
        if response.drag_started() {
            let origin = ui
                .input(|i| i.pointer.press_origin())
                .or(pointer)
                .unwrap_or(rect.center());
            let origin_in_image = self.image_from_screen(origin);
            self.drag = Some(if middle_down || space_down {
                Drag::Pan {
                    last_in_screen: origin,
                }
            } else if let Some(k) = self.nearest(landmarks, origin).filter(|_| !ctrl) {
                let indices = if selection.contains(&k) {
                    selection.clone()
                } else {
                    actions.push(PanelAction::Select {
                        indices: BTreeSet::from([k]),
                        additive: false,
                    });
                    BTreeSet::from([k])
                };
                actions.push(PanelAction::BeginDrag { indices });
                Drag::Points {
                    last_in_image: origin_in_image,
                }
            } else if self.face_box_mode {
                Drag::FaceBox {
                    start_in_image: origin_in_image,
                }
            } else {
                Drag::Select {
                    start_in_screen: origin,
                    additive: ctrl || shift,
                }
            });
        }
        let current = response.interact_pointer_pos().or(pointer);
        if response.dragged() {
            match self.drag {
                Some(Drag::Points { last_in_image }) => {
                    if let Some(pos) = current {
                        let now = self.image_from_screen(pos);
                        let delta = [now[0] - last_in_image[0], now[1] - last_in_image[1]];
                        if delta != [0.0, 0.0] {
                            actions.push(PanelAction::DragBy {
                                delta_in_image: delta,
                            });
                            self.drag = Some(Drag::Points { last_in_image: now });
                        }
                    }
                }
                Some(Drag::Pan { last_in_screen }) => {
                    if let Some(pos) = current {
                        self.pan_in_screen += pos - last_in_screen;
                        self.drag = Some(Drag::Pan {
                            last_in_screen: pos,
                        });
                    }
                }
                _ => {}
            }
        }
        let mut box_in_screen = None;
        match self.drag {
            Some(Drag::Select {
                start_in_screen, ..
            }) => {
                box_in_screen = current.map(|p| Rect::from_two_pos(start_in_screen, p));
            }
            Some(Drag::FaceBox { start_in_image }) => {
                box_in_screen =
                    current.map(|p| Rect::from_two_pos(self.screen_from_image(start_in_image), p));
            }
            _ => {}
        }
        if response.drag_stopped() {
            match self.drag.take() {
                Some(Drag::Points { .. }) => actions.push(PanelAction::EndDrag),
                Some(Drag::Select { additive, .. }) => {
                    if let Some(b) = box_in_screen {
                        let indices: BTreeSet<usize> = (0..landmarks.points.len())
                            .filter(|&k| b.contains(self.screen_from_image(landmarks.points[k])))
                            .collect();
                        actions.push(PanelAction::Select { indices, additive });
                    }
                }
                Some(Drag::FaceBox { start_in_image }) => {
                    if let Some(pos) = current {
                        let end = self.image_from_screen(pos);
                        let b = [
                            start_in_image[0].min(end[0]),
                            start_in_image[1].min(end[1]),
                            start_in_image[0].max(end[0]),
                            start_in_image[1].max(end[1]),
                        ];
                        if b[2] - b[0] > 4.0 && b[3] - b[1] > 4.0 {
                            actions.push(PanelAction::FaceBox(b));
                        }
                    }
                }
                Some(Drag::Pan { .. }) | None => {}
            }
        }
        if response.clicked() {
            let clicked = current.and_then(|p| self.nearest(landmarks, p));
            match (clicked, ctrl) {
                (Some(k), true) => actions.push(PanelAction::ToggleSelected(k)),
                (Some(k), false) => actions.push(PanelAction::Select {
                    indices: BTreeSet::from([k]),
                    additive: false,
                }),
                (None, false) => actions.push(PanelAction::ClearSelection),
                (None, true) => {}
            }
        }
        if response.double_clicked()
            && self
                .nearest(landmarks, current.unwrap_or_default())
                .is_none()
        {
            self.fit_pending = true;
        }
        self.hovered = match self.drag {
            Some(Drag::Points { .. }) => self.hovered,
            _ => pointer
                .filter(|p| rect.contains(*p))
                .and_then(|p| self.nearest(landmarks, p)),
        };

        // Paint: the image, the contours, the points, the hover label.
        let [w, h] = self.image_size;
        let image_rect = Rect::from_min_max(
            self.screen_from_image([-CORNER_OFFSET_PX, -CORNER_OFFSET_PX]),
            self.screen_from_image([
                f64::from(w) - CORNER_OFFSET_PX,
                f64::from(h) - CORNER_OFFSET_PX,
            ]),
        );
        painter.image(
            texture.id(),
            image_rect,
            Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
            Color32::WHITE,
        );
        let line = Stroke::new(1.5, Color32::from_rgb(90, 200, 255));
        for (first, last, closed) in LANDMARK_CONTOURS
            .into_iter()
            .filter(|_| !landmarks.points.is_empty())
        {
            let mut points: Vec<Pos2> = (first..=last)
                .map(|k| self.screen_from_image(landmarks.points[k]))
                .collect();
            if closed {
                points.push(points[0]);
            }
            painter.add(egui::Shape::line(points, line));
        }
        for (k, p) in landmarks.points.iter().enumerate() {
            let centre = self.screen_from_image(*p);
            let selected = selection.contains(&k);
            let fill = if selected {
                Color32::from_rgb(255, 210, 40)
            } else {
                Color32::from_rgb(255, 70, 60)
            };
            let radius = if Some(k) == self.hovered { 5.5 } else { 3.5 };
            painter.circle(centre, radius, fill, Stroke::new(1.0, Color32::BLACK));
        }
        // Over the points: where the head reaches each held-back point.
        let held = Stroke::new(2.0, Color32::from_rgb(255, 150, 30));
        for &(k, reached) in self
            .held_back_in_image
            .iter()
            .filter(|(k, _)| *k < landmarks.points.len())
        {
            let (from, to) = (
                self.screen_from_image(landmarks.points[k]),
                self.screen_from_image(reached),
            );
            painter.line_segment([from, to], held);
            painter.circle_stroke(to, 4.5, held);
        }
        if let Some(b) = box_in_screen {
            let colour = if matches!(self.drag, Some(Drag::FaceBox { .. })) {
                Color32::from_rgb(120, 255, 120)
            } else {
                Color32::from_rgb(255, 255, 255)
            };
            painter.rect_stroke(b, 0.0, Stroke::new(1.0, colour), egui::StrokeKind::Inside);
        }
        if let Some(k) = self.hovered {
            let at = self.screen_from_image(landmarks.points[k]) + Vec2::new(10.0, -10.0);
            let text = format!("{k}: {}", landmark_name(k));
            let galley =
                painter.layout_no_wrap(text, egui::FontId::proportional(13.0), Color32::WHITE);
            let bg = Rect::from_min_size(at, galley.size()).expand(3.0);
            painter.rect_filled(bg, 3.0, Color32::from_black_alpha(200));
            painter.galley(at, galley, Color32::WHITE);
        }
        actions
    }
}
