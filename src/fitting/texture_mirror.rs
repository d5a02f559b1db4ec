//! The texture bake's mirror and the sources of its skin fill: each
//! texel of the cylindrical unwrap with its mirror texel (`u -> 1 - u`,
//! the same row: the reference is left-right symmetric about the unwrap's
//! axis) where that side is seen better, and which texels carry the seen
//! skin into what neither side sees.

/// How much of a texel must be seen skin for it to be a source of the
/// unseen skin's fill.
const SOURCE_SEEN: f64 = 0.5;

/// A band of texels after the mirror: per texel the seen colour (sRGB,
/// 0-255), how much of it is seen (0-1) and its weight as a source of the
/// skin's fill (1 or 0).
pub(super) struct MirroredBand {
    pub(super) colour: Vec<[f64; 3]>,
    pub(super) seen: Vec<f64>,
    pub(super) source: Vec<f64>,
}

/// How much better its mirror must be seen than a texel before it shows
/// there: it starts to at this margin in weight and shows in full at twice
/// it. Where both sides are seen about as well (a frontal drawing's
/// cheeks) each keeps its own colour: blending them showed each side's
/// folds and wrinkles as ghosts on the other.
const MIRROR_MARGIN: f64 = 0.25;

/// The mirror shows only where it is itself seen well: from this cosine
/// between its normal and the viewing axis, in full from the second. A
/// mirror texel seen at a grazing angle holds the drawing's strokes
/// stretched across it (by 1 / cosine), and ran them down the other
/// side's jaw.
const MIRROR_FACING: [f64; 2] = [0.5, 0.7];

/// One band of the bake, per texel: the image's colour (sRGB, 0-255), its
/// weight (-1 where no triangle covers the texel), whether that colour is
/// skin, and the cosine between the surface's normal and the viewing axis.
pub(super) struct BakedBand {
    pub(super) colour: Vec<[f64; 3]>,
    pub(super) weight: Vec<f64>,
    pub(super) skin: Vec<bool>,
    pub(super) facing: Vec<f64>,
}

/// One band's rows (`size` texels each) with each texel's mirror (column
/// `size - 1 - x`, the same row) blended in where it is seen better than
/// the texel itself ([`MIRROR_MARGIN`]) and seen face on itself
/// ([`MIRROR_FACING`]; `b`, from 0 to 1, the product of the two ramps):
/// weight `w + (1 - w) w_m b`, colour `(w c + (1 - w) w_m b c_m) / that`.
/// A texel is a source of the skin's fill where at least [`SOURCE_SEEN`]
/// of it is seen skin.
pub(super) fn mirror_band(size: usize, band: &BakedBand) -> MirroredBand {
    let BakedBand {
        colour,
        weight,
        skin,
        facing,
    } = band;
    let n = colour.len();
    let mut band = MirroredBand {
        colour: Vec::with_capacity(n),
        seen: Vec::with_capacity(n),
        source: Vec::with_capacity(n),
    };
    for row in 0..n / size {
        let at = |x: usize| row * size + x;
        for x in 0..size {
            let (k, m) = (at(x), at(size - 1 - x));
            let (w, w_m) = (weight[k].max(0.0), weight[m].max(0.0));
            let better = ((w_m - w - MIRROR_MARGIN) / MIRROR_MARGIN).clamp(0.0, 1.0);
            let well_seen = ((facing[m] - MIRROR_FACING[0])
                / (MIRROR_FACING[1] - MIRROR_FACING[0]))
                .clamp(0.0, 1.0);
            let from_mirror = (1.0 - w) * w_m * better * well_seen;
            let total = w + from_mirror;
            let c = if from_mirror == 0.0 {
                colour[k]
            } else {
                std::array::from_fn(|i| (colour[k][i] * w + colour[m][i] * from_mirror) / total)
            };
            let skin_part = if w > 0.0 && skin[k] { w } else { 0.0 }
                + if from_mirror > 0.0 && skin[m] {
                    from_mirror
                } else {
                    0.0
                };
            band.colour.push(c);
            band.seen.push(total);
            band.source
                .push(if skin_part >= SOURCE_SEEN { 1.0 } else { 0.0 });
        }
    }
    band
}

/// The mean colour of the fill's sources, in texel order.
pub(super) fn mean_of_sources(bands: &[MirroredBand]) -> Option<[f64; 3]> {
    let (mut sum, mut count) = ([0.0f64; 3], 0.0f64);
    for b in bands {
        for (c, s) in b.colour.iter().zip(&b.source) {
            if *s >= 1.0 {
                for (acc, v) in sum.iter_mut().zip(c) {
                    *acc += v;
                }
                count += 1.0;
            }
        }
    }
    (count > 0.0).then(|| sum.map(|v| v / count))
}
