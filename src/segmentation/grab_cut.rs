//! GrabCut (Rother, Kolmogorov and Blake, SIGGRAPH 2004): the person told
//! from the background by iterated graph cuts. Each round fits a colour
//! mixture to each side ([`ColourMixture`]), then cuts the image grid
//! ([`FlowGraph`]) with the energy E = sum_p D(label_p, z_p) +
//! sum_(p,q) V(p, q): D the negative log likelihood of the pixel's colour
//! under its side's mixture, V = gamma / dist(p, q) exp(-beta |z_p -
//! z_q|^2) between 8-neighbours with different labels (beta: one over
//! twice the image's mean squared neighbour difference). Seeds fix what is
//! known; the cut decides the rest.
//!
//! Pixels are row-major, `(x, y)` from the top-left (x right, y down);
//! colours RGB, 0-255 per channel.

use super::colour_model::{ColourMixture, initial_clusters};
use super::max_flow::FlowGraph;

/// What is known of a pixel before the cut.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Seed {
    Background,
    ProbablyBackground,
    ProbablyPerson,
    Person,
}

/// GrabCut's parameters (the paper's: K = 5, gamma = 50).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GrabCutSettings {
    pub components: usize,
    pub rounds: usize,
    pub gamma: f64,
}

impl Default for GrabCutSettings {
    fn default() -> Self {
        Self {
            components: 5,
            rounds: 4,
            gamma: 50.0,
        }
    }
}

/// The person's pixels of a `width x height` image (`rgb`, row-major)
/// seeded by `seeds` (one per pixel): a seed of [`Seed::Person`] or
/// [`Seed::Background`] keeps its label; the rest follow the cut. Without
/// seeds on both sides the probable labels are kept as they are.
pub fn grab_cut(
    rgb: &[[f64; 3]],
    width: usize,
    height: usize,
    seeds: &[Seed],
    settings: &GrabCutSettings,
) -> Vec<bool> {
    let n = width * height;
    let mut person: Vec<bool> = seeds
        .iter()
        .map(|s| matches!(s, Seed::Person | Seed::ProbablyPerson))
        .collect();
    if n == 0 || rgb.len() != n || seeds.len() != n {
        return person;
    }
    let neighbours = neighbour_weights(rgb, width, height, settings.gamma);
    // A seed is held by more than all its neighbours could pay to move it.
    let hold = 1.0 + 8.0 * settings.gamma;
    let k = settings.components.max(1);
    let mut models: Option<(ColourMixture, ColourMixture)> = None;
    for _ in 0..settings.rounds.max(1) {
        let Some((person_model, ground_model)) = fit_models(rgb, &person, k, models.as_ref())
        else {
            break;
        };
        let mut graph = FlowGraph::new(n);
        for p in 0..n {
            // The source is the person: a pixel left joined to it pays its
            // sink capacity (the cost of calling it person).
            let (to_source, to_sink) = match seeds[p] {
                Seed::Person => (hold, 0.0),
                Seed::Background => (0.0, hold),
                _ => (
                    -ground_model.log_density(rgb[p]),
                    -person_model.log_density(rgb[p]),
                ),
            };
            graph.add_terminal(p, to_source, to_sink);
        }
        for &(p, q, w) in &neighbours {
            graph.add_edge(p as usize, q as usize, w, w);
        }
        let cut = graph.min_cut();
        let changed = (0..n).filter(|&p| cut.source_side[p] != person[p]).count();
        person = cut.source_side;
        models = Some((person_model, ground_model));
        if changed * 1000 < n {
            break;
        }
    }
    person
}

/// The two sides' mixtures for the labelling `person`: each pixel to its
/// side's likeliest component under `previous` (the first round: k-means),
/// the mixtures fitted, each pixel assigned again and fitted once more.
/// `None` where a side is empty.
fn fit_models(
    rgb: &[[f64; 3]],
    person: &[bool],
    k: usize,
    previous: Option<&(ColourMixture, ColourMixture)>,
) -> Option<(ColourMixture, ColourMixture)> {
    let samples = |want: bool| -> Vec<[f64; 3]> {
        rgb.iter()
            .zip(person)
            .filter(|(_, p)| **p == want)
            .map(|(z, _)| *z)
            .collect()
    };
    let fit = |samples: &[[f64; 3]], previous: Option<&ColourMixture>| {
        let first: Vec<usize> = match previous {
            Some(m) => samples.iter().map(|z| m.likeliest(*z)).collect(),
            None => initial_clusters(samples, k),
        };
        let model = ColourMixture::fit(samples, &first, k)?;
        let again: Vec<usize> = samples.iter().map(|z| model.likeliest(*z)).collect();
        ColourMixture::fit(samples, &again, k)
    };
    let person_model = fit(&samples(true), previous.map(|m| &m.0))?;
    let ground_model = fit(&samples(false), previous.map(|m| &m.1))?;
    Some((person_model, ground_model))
}

/// The 8-neighbour pairs `(p, q, V)` with GrabCut's contrast-sensitive
/// weight.
fn neighbour_weights(
    rgb: &[[f64; 3]],
    width: usize,
    height: usize,
    gamma: f64,
) -> Vec<(u32, u32, f64)> {
    let offsets: [(i64, i64, f64); 4] = [
        (1, 0, 1.0),
        (0, 1, 1.0),
        (1, 1, std::f64::consts::SQRT_2),
        (-1, 1, std::f64::consts::SQRT_2),
    ];
    let squared = |a: [f64; 3], b: [f64; 3]| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>();
    let mut pairs: Vec<(u32, u32, f64, f64)> = Vec::with_capacity(4 * width * height);
    for y in 0..height as i64 {
        for x in 0..width as i64 {
            for &(dx, dy, dist) in &offsets {
                let (u, v) = (x + dx, y + dy);
                if u < 0 || v < 0 || u >= width as i64 || v >= height as i64 {
                    continue;
                }
                let p = (y * width as i64 + x) as usize;
                let q = (v * width as i64 + u) as usize;
                pairs.push((p as u32, q as u32, squared(rgb[p], rgb[q]), dist));
            }
        }
    }
    let mean = pairs.iter().map(|t| t.2).sum::<f64>() / pairs.len().max(1) as f64;
    let beta = if mean > 0.0 { 0.5 / mean } else { 0.0 };
    pairs
        .into_iter()
        .map(|(p, q, d, dist)| (p, q, gamma / dist * (-beta * d).exp()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disc of one colour on a ground of another, both noisy, seeded only
    /// by a small square inside the disc and the image's border: the cut
    /// finds the disc.
    #[test]
    fn a_disc_on_a_noisy_ground_is_cut_out_from_a_few_seeds() {
        let (w, h) = (60usize, 50usize);
        let mut seed = 7u64;
        let mut noise = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) % 31) as f64 - 15.0
        };
        let inside = |x: usize, y: usize| {
            let (dx, dy) = (x as f64 - 30.0, y as f64 - 25.0);
            dx * dx + dy * dy < 15.0 * 15.0
        };
        let mut rgb = Vec::new();
        let mut seeds = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let base = if inside(x, y) {
                    [200.0, 150.0, 120.0]
                } else {
                    [60.0, 90.0, 140.0]
                };
                rgb.push(base.map(|c: f64| (c + noise()).clamp(0.0, 255.0)));
                seeds.push(if x.abs_diff(30) < 4 && y.abs_diff(25) < 4 {
                    Seed::Person
                } else if x < 2 || y < 2 || x >= w - 2 || y >= h - 2 {
                    Seed::Background
                } else if x.abs_diff(30) < 22 && y.abs_diff(25) < 22 {
                    Seed::ProbablyPerson
                } else {
                    Seed::ProbablyBackground
                });
            }
        }
        let person = grab_cut(&rgb, w, h, &seeds, &GrabCutSettings::default());
        let wrong = (0..w * h)
            .filter(|&p| person[p] != inside(p % w, p / w))
            .count();
        assert!(wrong < 20, "{wrong} pixels on the wrong side");
    }
}
