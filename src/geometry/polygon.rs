//! Plane polygons (image pixels, y down; pixel (i, j)'s centre at (i, j),
//! the one pixel origin of `landmarks`): point inside, the pixels inside,
//! scaling about the centre.

use glam::DVec2;

/// Whether `q` lies inside `polygon` (even-odd rule).
pub fn inside_polygon(polygon: &[DVec2], q: DVec2) -> bool {
    let mut inside = false;
    for i in 0..polygon.len() {
        let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
        if (a.y > q.y) != (b.y > q.y) && q.x < a.x + (q.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    inside
}

/// `polygon` scaled by `factor` about the mean of its corners.
pub fn scaled_about_centre(polygon: &[DVec2], factor: f64) -> Vec<DVec2> {
    let centre = polygon.iter().copied().sum::<DVec2>() / polygon.len().max(1) as f64;
    polygon
        .iter()
        .map(|p| centre + (*p - centre) * factor)
        .collect()
}

/// The pixels `[i, j]` of a `width x height` image whose centres `(i, j)`
/// lie inside `polygon`, row by row; none for a polygon of fewer than three
/// corners or with a corner not finite.
pub fn pixels_inside_polygon(polygon: &[DVec2], [width, height]: [u32; 2]) -> Vec<[u32; 2]> {
    let mut pixels = Vec::new();
    if polygon.len() < 3 || width == 0 || height == 0 {
        return pixels;
    }
    let (lo, hi) = polygon.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    if !(lo.is_finite() && hi.is_finite()) {
        return pixels;
    }
    let x0 = lo.x.floor().max(0.0) as u32;
    let y0 = lo.y.floor().max(0.0) as u32;
    let x1 = (hi.x.ceil().max(0.0) as u32).min(width - 1);
    let y1 = (hi.y.ceil().max(0.0) as u32).min(height - 1);
    for y in y0..=y1 {
        for x in x0..=x1 {
            if inside_polygon(polygon, DVec2::new(f64::from(x), f64::from(y))) {
                pixels.push([x, y]);
            }
        }
    }
    pixels
}
