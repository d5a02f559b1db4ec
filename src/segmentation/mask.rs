//! A binary image mask (row-major, `(x, y)` from the top-left pixel).

/// Which pixels of a `width x height` image belong.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    pub width: usize,
    pub height: usize,
    /// Row-major, `width * height`.
    pub bits: Vec<bool>,
}

impl Mask {
    pub fn empty(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            bits: vec![false; width * height],
        }
    }

    pub fn get(&self, x: usize, y: usize) -> bool {
        x < self.width && y < self.height && self.bits[y * self.width + x]
    }

    pub fn count(&self) -> usize {
        self.bits.iter().filter(|b| **b).count()
    }

    /// Intersection over union with `other` (same size; 1 for two empty
    /// masks).
    pub fn iou(&self, other: &Mask) -> f64 {
        let (mut both, mut either) = (0usize, 0usize);
        for (a, b) in self.bits.iter().zip(&other.bits) {
            both += usize::from(*a && *b);
            either += usize::from(*a || *b);
        }
        if either == 0 {
            1.0
        } else {
            both as f64 / either as f64
        }
    }

    /// The 8-connected part of the mask holding pixel `(x, y)` (empty where
    /// that pixel is not in it).
    pub fn component_at(&self, x: usize, y: usize) -> Mask {
        let mut out = Mask::empty(self.width, self.height);
        if !self.get(x, y) {
            return out;
        }
        let mut stack = vec![(x, y)];
        out.bits[y * self.width + x] = true;
        while let Some((x, y)) = stack.pop() {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (u, v) = (x as i64 + dx, y as i64 + dy);
                    if u < 0 || v < 0 || u >= self.width as i64 || v >= self.height as i64 {
                        continue;
                    }
                    let k = v as usize * self.width + u as usize;
                    if self.bits[k] && !out.bits[k] {
                        out.bits[k] = true;
                        stack.push((u as usize, v as usize));
                    }
                }
            }
        }
        out
    }

    /// The mask with its holes filled: every pixel outside it that the
    /// image's border cannot reach through pixels outside it (4-connected).
    pub fn with_holes_filled(&self) -> Mask {
        let (w, h) = (self.width, self.height);
        let mut outside = vec![false; w * h];
        let mut stack: Vec<usize> = Vec::new();
        for x in 0..w {
            stack.push(x);
            stack.push((h.saturating_sub(1)) * w + x);
        }
        for y in 0..h {
            stack.push(y * w);
            stack.push(y * w + w.saturating_sub(1));
        }
        while let Some(k) = stack.pop() {
            if k >= w * h || self.bits[k] || outside[k] {
                continue;
            }
            outside[k] = true;
            let (x, y) = (k % w, k / w);
            if x > 0 {
                stack.push(k - 1);
            }
            if x + 1 < w {
                stack.push(k + 1);
            }
            if y > 0 {
                stack.push(k - w);
            }
            if y + 1 < h {
                stack.push(k + w);
            }
        }
        Mask {
            width: w,
            height: h,
            bits: outside.iter().map(|o| !o).collect(),
        }
    }

    /// The mask resampled to `width x height` (each pixel's centre looked
    /// up in this mask by its nearest pixel).
    pub fn resized(&self, width: usize, height: usize) -> Mask {
        let mut out = Mask::empty(width, height);
        if self.width == 0 || self.height == 0 {
            return out;
        }
        for y in 0..height {
            let sy = (((y as f64 + 0.5) * self.height as f64 / height as f64) as usize)
                .min(self.height - 1);
            for x in 0..width {
                let sx = (((x as f64 + 0.5) * self.width as f64 / width as f64) as usize)
                    .min(self.width - 1);
                out.bits[y * width + x] = self.bits[sy * self.width + sx];
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holes_fill_and_components_split() {
        // A ring with a hole, and a separate dot.
        let mut m = Mask::empty(7, 7);
        for y in 1..6 {
            for x in 1..4 {
                m.bits[y * 7 + x] = !(x == 2 && y == 3);
            }
        }
        m.bits[3 * 7 + 6] = true;
        let filled = m.with_holes_filled();
        assert!(filled.get(2, 3) && !filled.get(5, 3));
        let ring = m.component_at(1, 1);
        assert_eq!(ring.count(), 14);
        assert!(!ring.get(6, 3));
        assert!((ring.iou(&m) - 14.0 / 15.0).abs() < 1e-12);
        let big = m.resized(14, 14);
        assert_eq!(big.count(), 4 * m.count());
    }
}
