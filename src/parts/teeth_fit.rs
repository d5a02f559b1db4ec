//! The teeth moved and scaled to the drawn teeth: a caricature's grin is
//! drawn with its own teeth, bigger and further forward than ICT's small,
//! set-back rows, and a turned head should show the drawn teeth, not a dark
//! mouth with the drawing baked on the lips' inner skin.
//!
//! Frames: positions in cm in the fitted camera's world frame; image points
//! in pixels, x right, y down; depths `p . towards_viewer` (cm, larger is
//! nearer the viewer).
//!
//! The fit, in the camera's frame (its image axes and viewing axis):
//! - the drawn teeth are the teeth-light pixels inside the drawn opening
//!   (light and nearly white: not the tongue or the lips), and their rows
//!   the bands of image rows they fill ([`DrawnTeeth::find`]): the drawn
//!   upper teeth line is the lower edge of the upper row, the lower teeth
//!   line the upper edge of the lower row (one line for clenched teeth);
//! - each row's front teeth (within [`FRONT_DEPTH_CM`] of its frontmost
//!   point: incisors to premolars, what a grin shows) are scaled by one
//!   factor, the drawn teeth's width over theirs (within [`SCALE_RANGE`]
//!   and no wider than the drawn opening: what the jaw and the lips
//!   allow), about their centre, and moved across the image to the drawn
//!   teeth's middle;
//! - each drawn row is moved along the image so its biting edge lies on
//!   its drawn teeth line, and stretched from it (up to [`MAX_STRETCH`],
//!   the lower row no more than the upper) to reach as far as the drawn
//!   row; a row not drawn only goes behind its lip, if it showed;
//! - each row is moved along the viewing axis until its front lies
//!   [`LIP_CLEARANCE_CM`] behind its own lip's rim, as far forward as the
//!   lips allow, but never behind where ICT has it (the gums would then
//!   stand in front), the lower row no further forward than the upper;
//! - the teeth behind the front follow less and less ([`TeethFit::share_at`]),
//!   so wider front teeth do not push the molars out through the cheeks;
//! - where a view around the fitted one would see a tooth through the skin,
//!   the arch is deepened at the sides or the teeth go back
//!   ([`TeethFit::keep_behind_the_skin`]).

use glam::{DVec2, DVec3};

use super::UPPER_TEETH;
use super::eye_texture::luminance;
use crate::fitting::Camera;
use crate::fitting::skin::srgb_to_lab;
use crate::geometry::polygon::{pixels_inside_polygon, scaled_about_centre};

/// The teeth a grin shows: those within this depth (cm) of the frontmost
/// tooth point.
pub const FRONT_DEPTH_CM: f64 = 1.5;
/// How far behind the inner lips' rim the teeth's front stays (cm).
pub const LIP_CLEARANCE_CM: f64 = 0.1;
/// The least and largest scale of the teeth in any direction.
pub const SCALE_RANGE: [f64; 2] = [0.6, 2.5];
/// Outside the drawn opening grown by this factor about its centre, the
/// fitted camera's ray meets the head's skin first.
pub const OPENING_MARGIN: f64 = 1.15;

/// The most a row is stretched along the image to reach its drawn row.
pub const MAX_STRETCH: f64 = 1.6;
/// A drawn opening shows teeth where at least this share of its pixels
/// is teeth-light.
pub const MIN_TEETH_SHARE: f64 = 0.08;
/// Teeth-light: at least this luminance (0-255), and above the midpoint of
/// the opening's median and its brightest tenth.
pub const MIN_TEETH_LIGHT: f64 = 140.0;
/// Teeth-light is nearly white: at most this CIE a* (red; a tongue and lips
/// lie above) and this chroma (a*, b*; yellowed teeth lie below).
pub const MAX_TEETH_RED: f64 = 15.0;
pub const MAX_TEETH_CHROMA: f64 = 32.0;
/// An image row of the opening belongs to a drawn row of teeth where it
/// holds at least this share of the fullest row's teeth-light pixels.
pub const ROW_SHARE: f64 = 0.25;
/// One band of drawn teeth is two clenched rows where the emptiest image
/// row in its middle half holds at most this share of the band's median
/// row (the dark line between the rows).
pub const CLENCH_DIP: f64 = 0.6;

/// The teeth drawn in a mouth opening (image pixels, y down).
#[derive(Clone, Debug, PartialEq)]
pub struct DrawnTeeth {
    /// The teeth-light pixels (centres).
    pub light_px: Vec<DVec2>,
    /// Their bounding box.
    pub lo_px: DVec2,
    pub hi_px: DVec2,
    /// The drawn upper teeth line (the upper row's biting edge) and the
    /// lower (the lower row's), image y; the same for clenched teeth, and
    /// for a row not drawn its other row's.
    pub upper_edge_px: f64,
    pub lower_edge_px: f64,
    /// How far the drawn rows reach from their lines: the upper row's top
    /// and the lower row's bottom (image y; a row not drawn, its line).
    pub upper_top_px: f64,
    pub lower_bottom_px: f64,
    /// Which rows the drawing shows (upper, lower).
    pub rows_drawn: [bool; 2],
    /// The opening's upper and lower rims at their middles (landmarks 62
    /// and 66, image y): a row not drawn stays behind its lip.
    pub rim_px: [f64; 2],
    /// The opening's width (image pixels, its corners 60 to 64).
    pub opening_width_px: f64,
}

impl DrawnTeeth {
    /// The teeth-light pixels inside `opening_px` (the inner lips'
    /// landmarks 60-67): luminance at least [`MIN_TEETH_LIGHT`] and above
    /// the midpoint between the opening's median and its brightest tenth,
    /// red and chroma within [`MAX_TEETH_RED`] and [`MAX_TEETH_CHROMA`].
    /// `None` where fewer than [`MIN_TEETH_SHARE`] of its pixels are: no
    /// teeth drawn.
    ///
    /// The rows: the runs of image rows holding [`ROW_SHARE`] of the
    /// fullest row's teeth-light pixels. Two or more: the top one is the
    /// upper row, the bottom one the lower. One: both rows clenched where
    /// the run's emptiest row in its middle half holds at most
    /// [`CLENCH_DIP`] of its median row (their line); else one row, the
    /// upper where the run lies nearer the opening's upper rim (the middle
    /// of the inner lips' upper rim, landmark 62, against the lower's, 66)
    /// than its lower, the lower otherwise.
    pub fn find(image: &image::RgbaImage, opening_px: &[DVec2]) -> Option<Self> {
        let pixels: Vec<(DVec2, f64, [f64; 3])> =
            pixels_inside_polygon(opening_px, [image.width(), image.height()])
                .into_iter()
                .map(|[x, y]| {
                    let [r, g, b, _] = image.get_pixel(x, y).0;
                    let rgb = [r, g, b].map(f64::from);
                    let q = DVec2::new(f64::from(x), f64::from(y));
                    (q, luminance(rgb), srgb_to_lab(rgb))
                })
                .collect();
        if pixels.len() < 8 || opening_px.len() != 8 {
            return None;
        }
        let mut sorted: Vec<f64> = pixels.iter().map(|p| p.1).collect();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        let bright = sorted[sorted.len() * 9 / 10];
        let threshold = MIN_TEETH_LIGHT.max(0.5 * (median + bright));
        let light_px: Vec<DVec2> = pixels
            .iter()
            .filter(|(_, l, lab)| {
                *l >= threshold
                    && lab[1] <= MAX_TEETH_RED
                    && lab[1].hypot(lab[2]) <= MAX_TEETH_CHROMA
            })
            .map(|p| p.0)
            .collect();
        if (light_px.len() as f64) < MIN_TEETH_SHARE * pixels.len() as f64 {
            return None;
        }
        let (lo_px, hi_px) = light_px.iter().fold(
            (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        // Teeth-light pixels per image row, from the box's top.
        let top = lo_px.y as i64;
        let mut per_row = vec![0usize; (hi_px.y - lo_px.y) as usize + 1];
        for p in &light_px {
            per_row[(p.y as i64 - top) as usize] += 1;
        }
        let fullest = per_row.iter().copied().max().unwrap_or(0);
        let filled: Vec<bool> = per_row
            .iter()
            .map(|&c| c as f64 >= ROW_SHARE * fullest as f64)
            .collect();
        let mut runs: Vec<[usize; 2]> = Vec::new();
        for (k, &f) in filled.iter().enumerate() {
            match runs.last_mut() {
                Some(run) if f && run[1] + 1 == k => run[1] = k,
                _ if f => runs.push([k, k]),
                _ => {}
            }
        }
        let y_of = |k: usize| (top + k as i64) as f64;
        let rim_px = [opening_px[2].y, opening_px[6].y];
        // (upper top, upper line, lower line, lower bottom), rows drawn
        let ((upper_top_px, upper_edge_px, lower_edge_px, lower_bottom_px), rows_drawn) =
            match runs.as_slice() {
                [] => return None,
                [run] => {
                    let (top, bottom) = (y_of(run[0]), y_of(run[1]));
                    let len = run[1] - run[0];
                    let (a, b) = (run[0] + len / 4, run[1] - len / 4);
                    let emptiest = (a..=b).min_by_key(|&k| per_row[k]).unwrap_or(a);
                    let mut counts = per_row[run[0]..=run[1]].to_vec();
                    counts.sort_unstable();
                    let median = counts[counts.len() / 2] as f64;
                    if len >= 4 && per_row[emptiest] as f64 <= CLENCH_DIP * median {
                        let line = y_of(emptiest);
                        ((top, line, line, bottom), [true, true])
                    } else if top - rim_px[0] <= rim_px[1] - bottom {
                        ((top, bottom, bottom, bottom), [true, false])
                    } else {
                        ((top, top, top, bottom), [false, true])
                    }
                }
                [first, .., last] => (
                    (y_of(first[0]), y_of(first[1]), y_of(last[0]), y_of(last[1])),
                    [true, true],
                ),
            };
        Some(Self {
            light_px,
            lo_px,
            hi_px,
            upper_edge_px,
            lower_edge_px,
            upper_top_px,
            lower_bottom_px,
            rows_drawn,
            rim_px,
            opening_width_px: (opening_px[4].x - opening_px[0].x).abs(),
        })
    }
}

/// The teeth's move (cm, the camera's world frame): the front teeth by
/// `p -> scale (p - centre) + centre + translation + row_shift`, the teeth
/// behind them less and less ([`Self::share_at`]), so that wider front
/// teeth do not push the molars out through the cheeks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TeethFit {
    /// One factor for every direction, so the rows keep their shapes.
    pub scale: f64,
    pub centre: DVec3,
    pub translation: DVec3,
    /// Each row's own move along the image (upper, lower).
    pub row_shift: [DVec3; 2],
    /// Each row's stretch along the image's up axis `up` (at least 1)
    /// away from its biting edge, at height `edge_height_cm` along it, so
    /// that it reaches as far as the drawn row.
    pub row_stretch: [f64; 2],
    pub up: DVec3,
    pub edge_height_cm: [f64; 2],
    /// The viewing axis (unit, towards the viewer) and the depth of each
    /// row's front along it before the move (cm; upper, lower).
    pub towards: DVec3,
    pub front_depth_cm: [f64; 2],
    /// The arch deepened behind the front: a moved point `q` goes back
    /// along `towards` by `bend_cm` times the square of its distance
    /// across the image (along `right`, from `middle_cm`) over
    /// `half_width_cm`, at most 1: the side teeth held inside the cheeks
    /// while the middle ones stay at the lips.
    pub bend_cm: f64,
    pub right: DVec3,
    pub middle_cm: f64,
    pub half_width_cm: f64,
}

impl TeethFit {
    /// Moves the teeth (shape: ICT's teeth range, the upper row's
    /// [`UPPER_TEETH`] vertices first; cm).
    pub fn apply(&self, teeth: &mut [DVec3]) {
        for (k, p) in teeth.iter_mut().enumerate() {
            let row = usize::from(k >= UPPER_TEETH.len());
            let moved = self.moved(*p, row);
            *p += (moved - *p) * self.share_at(*p, row);
        }
    }

    fn moved(&self, p: DVec3, row: usize) -> DVec3 {
        let q =
            (p - self.centre) * self.scale + self.centre + self.translation + self.row_shift[row];
        let q = q + self.up
            * ((q.dot(self.up) - self.edge_height_cm[row]) * (self.row_stretch[row] - 1.0));
        q - self.towards * (self.bend_cm * self.sideways(q))
    }

    /// How far to the side `q` (moved, before the bend) lies: the square
    /// of its distance across the image from the front teeth's middle over
    /// their half width, at most 1.
    fn sideways(&self, q: DVec3) -> f64 {
        let across = (q.dot(self.right) - self.middle_cm) / self.half_width_cm.max(1e-9);
        (across * across).min(1.0)
    }

    /// How much of the front teeth's move a point of tooth row `row` (0
    /// upper, 1 lower) gets: 1 within [`FRONT_DEPTH_CM`] of its row's front,
    /// 0 beyond twice that, linear between (the same for both rows, so
    /// they keep one size).
    pub fn share_at(&self, p: DVec3, row: usize) -> f64 {
        let behind = self.front_depth_cm[row] - p.dot(self.towards);
        (2.0 - behind / FRONT_DEPTH_CM).clamp(0.0, 1.0)
    }

    /// The teeth (`teeth`, placed on the fitted head; shape: ICT's teeth
    /// range, cm) fitted to `drawn` as the fitted `camera` sees them, each
    /// row's front at most at the depth of its lip's rim (`rim_depths_cm`:
    /// the middles of the inner lips' upper and lower rims) less
    /// [`LIP_CLEARANCE_CM`], the lower row no further forward than the
    /// upper. `None` for no teeth.
    pub fn fit(
        teeth: &[DVec3],
        camera: &Camera,
        drawn: &DrawnTeeth,
        rim_depths_cm: [f64; 2],
    ) -> Option<Self> {
        if teeth.len() <= UPPER_TEETH.len() || camera.scale <= 0.0 {
            return None;
        }
        let towards = camera.towards_viewer();
        let depth = |p: &DVec3| p.dot(towards);
        let (upper, lower) = teeth.split_at(UPPER_TEETH.len());
        let front_of = |row: &[DVec3]| row.iter().map(depth).fold(f64::NEG_INFINITY, f64::max);
        let fronts = [front_of(upper), front_of(lower)];
        // A row's front teeth: within FRONT_DEPTH_CM of its own front (the
        // lower row may stand far behind the upper on an open mouth).
        let is_front = |p: &DVec3, row: usize| depth(p) >= fronts[row] - FRONT_DEPTH_CM;
        let px = |p: &DVec3| DVec2::from(camera.project(*p));
        let shown: Vec<DVec3> = [upper, lower]
            .into_iter()
            .enumerate()
            .flat_map(|(row, points)| points.iter().copied().filter(move |p| is_front(p, row)))
            .collect();
        let (lo, hi) = shown
            .iter()
            .map(|p| px(p).x)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            });
        let width = hi - lo;
        if width.is_nan() || width <= 0.0 {
            return None;
        }
        let [least, most] = SCALE_RANGE;
        let most = most.min(drawn.opening_width_px / width).max(least);
        let scale = ((drawn.hi_px.x - drawn.lo_px.x + 1.0) / width).clamp(least, most);
        let r = camera.rotation;
        let (right, up) = (r.row(0), r.row(1));
        // Image y is down: a shift of `d` pixels down is `-d / s` along up.
        let to_world = |d_px: DVec2| (right * d_px.x - up * d_px.y) / camera.scale;
        let centre = shown.iter().copied().sum::<DVec3>() / shown.len() as f64;
        let mut fit = Self {
            scale,
            centre,
            translation: DVec3::ZERO,
            row_shift: [DVec3::ZERO; 2],
            row_stretch: [1.0; 2],
            up,
            edge_height_cm: [0.0; 2],
            towards,
            front_depth_cm: fronts,
            bend_cm: 0.0,
            right,
            middle_cm: 0.0,
            half_width_cm: 0.5 * scale * width / camera.scale,
        };
        // Across: the scaled front teeth's middle on the drawn teeth's.
        let (moved_lo, moved_hi) = shown
            .iter()
            .map(|p| px(&fit.moved(*p, 0)).x)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            });
        let drawn_middle = 0.5 * (drawn.lo_px.x + drawn.hi_px.x);
        fit.translation += to_world(DVec2::new(drawn_middle - 0.5 * (moved_lo + moved_hi), 0.0));
        fit.middle_cm = (centre + fit.translation).dot(right);
        // Along: each drawn row's biting edge (the upper row's lowest front
        // point in the image, the lower row's highest) on its drawn line;
        // a row not drawn only moved behind its lip's rim, if it shows.
        let edges = [drawn.upper_edge_px, drawn.lower_edge_px];
        for (row, (points, edge)) in [upper, lower].into_iter().zip(edges).enumerate() {
            let ys = points
                .iter()
                .filter(|p| is_front(p, row))
                .map(|p| px(&fit.moved(*p, row)).y);
            let biting = if row == 0 {
                ys.fold(f64::NEG_INFINITY, f64::max)
            } else {
                ys.fold(f64::INFINITY, f64::min)
            };
            if !biting.is_finite() {
                continue;
            }
            // A row not drawn: behind its lip, and beyond the other row's
            // line (it would bite into the other row).
            let shift_px = match (drawn.rows_drawn[row], row) {
                (true, _) => edge - biting,
                (false, 0) => (drawn.rim_px[0].min(drawn.lower_edge_px) - biting).min(0.0),
                (false, _) => (drawn.rim_px[1].max(drawn.upper_edge_px) - biting).max(0.0),
            };
            fit.row_shift[row] = to_world(DVec2::new(0.0, shift_px));
        }
        // Each row stretched from its edge to reach the drawn row's far
        // side (heights along `up`, cm: image y down is `-(y + t) / s`).
        let height_of = |y_px: f64| (-y_px - camera.translation_up.y) / camera.scale;
        let reach = [drawn.upper_top_px, drawn.lower_bottom_px];
        for (row, points) in [upper, lower].into_iter().enumerate() {
            let edge = height_of(edges[row]);
            fit.edge_height_cm[row] = edge;
            let heights = points
                .iter()
                .filter(|p| is_front(p, row))
                .map(|p| fit.moved(*p, row).dot(up));
            let far = if row == 0 {
                heights.fold(f64::NEG_INFINITY, f64::max)
            } else {
                heights.fold(f64::INFINITY, f64::min)
            };
            let (have, want) = ((far - edge).abs(), (height_of(reach[row]) - edge).abs());
            if drawn.rows_drawn[row] && have > 1e-6 && far.is_finite() {
                fit.row_stretch[row] = (want / have).clamp(1.0, MAX_STRETCH);
            }
        }
        // The lower row no larger than the upper.
        fit.row_stretch[1] = fit.row_stretch[1].min(fit.row_stretch[0]);
        // Then each row along the viewing axis to its lip's rim, never
        // behind where ICT has it (the gums hold it there), the lower row
        // no further forward than the upper (it would bite through it).
        let mut forward = [0.0; 2];
        for (row, points) in [upper, lower].into_iter().enumerate() {
            let moved_front = points
                .iter()
                .map(|p| depth(&fit.moved(*p, row)))
                .fold(f64::NEG_INFINITY, f64::max);
            let target = (rim_depths_cm[row] - LIP_CLEARANCE_CM).max(fronts[row]);
            if moved_front.is_finite() && target.is_finite() {
                forward[row] = target - moved_front;
            }
        }
        forward[1] = forward[1].min(forward[0]);
        for (shift, forward) in fit.row_shift.iter_mut().zip(forward) {
            *shift += towards * forward;
        }
        Some(fit)
    }

    /// Moves the teeth back along the fit's viewing axis until none of them
    /// shows through the skin to `camera` (the fitted one, or it turned):
    /// every tooth point (of `teeth`, before the move) that it sees outside
    /// the opening `opening_px` (the inner lips' rim as it projects them,
    /// image pixels) lies at least [`LIP_CLEARANCE_CM`] behind the head's
    /// surface there (`head_rays`: the camera's rays against the head alone;
    /// within [`OPENING_MARGIN`] of the opening it may see the mouth's
    /// inside). A point to the side (at least half of [`Self::sideways`])
    /// deepens the arch ([`Self::bend_cm`]) so the middle teeth stay at the
    /// lips; one near the middle moves its row back (the lower row at least
    /// as far as the upper). The front teeth move in full, so their worst
    /// point does; the rest less.
    pub fn keep_behind_the_skin(
        &mut self,
        teeth: &[DVec3],
        camera: &Camera,
        head_rays: &super::CameraRays,
        opening_px: &[DVec2],
    ) {
        // The head's own opening may reach a little past the drawn one:
        // there the camera sees the mouth's inside, not skin.
        let around_opening = scaled_about_centre(opening_px, OPENING_MARGIN);
        // Depths along this camera's axis; a move back along the fit's axis
        // takes `along` of it off them.
        let view = camera.towards_viewer();
        let along = self.towards.dot(view);
        if along <= 0.1 {
            return;
        }
        // (how far back, how far to the side) of each point through the skin
        let mut through = Vec::new();
        for (k, p) in teeth.iter().enumerate() {
            let row = usize::from(k >= UPPER_TEETH.len());
            let share = self.share_at(*p, row);
            if share <= 0.0 {
                continue;
            }
            let moved = self.moved(*p, row);
            let q = *p + (moved - *p) * share;
            let q_px = DVec2::from(camera.project(q));
            if crate::geometry::polygon::inside_polygon(&around_opening, q_px) {
                continue;
            }
            if let Some(hit) = head_rays.first_hit(q_px.to_array()) {
                // Only what the fit's move brought through: where ICT's
                // place already shows, moving the teeth cannot help.
                let over =
                    (q.dot(view) - (hit.depth_cm - LIP_CLEARANCE_CM)).min((q - *p).dot(view));
                if over > 0.0 {
                    let unbent = moved + self.towards * (self.bend_cm * self.sideways(moved));
                    through.push((row, over / (share * along), self.sideways(unbent)));
                }
            }
        }
        let bend = through
            .iter()
            .filter(|(_, _, side)| *side >= 0.5)
            .map(|(_, back, side)| back / side)
            .fold(0.0, f64::max);
        // Each row back by its own worst point (a lower row's roots under
        // the chin need not take the upper row from its lip), the lower at
        // least as far as the upper (it would bite through it).
        let mut back = [0.0f64; 2];
        for (row, need, side) in &through {
            back[*row] = back[*row].max(need - bend * side);
        }
        back[1] = back[1].max(back[0]);
        self.bend_cm += bend;
        for (shift, back) in self.row_shift.iter_mut().zip(back) {
            *shift -= self.towards * back;
        }
    }
}
