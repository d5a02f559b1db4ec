//! dlib's serialised `shape_predictor` (the .dat file): its variable-length
//! integers, floats as mantissa and exponent, matrices as columns, read
//! with every count checked against the bytes left.

use super::{Level, MODEL_FILE_NAME, Split, Tree};

use crate::landmarks::LANDMARK_COUNT;

/// A cursor over dlib's serialised bytes.
pub(super) struct Reader<'a> {
    pub(super) bytes: &'a [u8],
    pub(super) pos: usize,
}

impl Reader<'_> {
    fn byte(&mut self) -> Result<u8, String> {
        let b = *self
            .bytes
            .get(self.pos)
            .ok_or_else(|| "the file ends early (truncated?)".to_string())?;
        self.pos += 1;
        Ok(b)
    }

    /// A magnitude of `size` little-endian bytes.
    fn magnitude(&mut self, size: usize) -> Result<u64, String> {
        if size == 0 || size > 8 {
            return Err(format!("bad integer control byte (size {size})"));
        }
        let end = self.pos + size;
        let bytes = self
            .bytes
            .get(self.pos..end)
            .ok_or_else(|| "the file ends early (truncated?)".to_string())?;
        let v = bytes
            .iter()
            .rev()
            .fold(0u64, |acc, &b| (acc << 8) | b as u64);
        self.pos = end;
        Ok(v)
    }

    fn signed(&mut self) -> Result<i64, String> {
        let control = self.byte()?;
        let v = self.magnitude((control & 0x0F) as usize)?;
        let v = i64::try_from(v).map_err(|_| "integer out of range".to_string())?;
        Ok(if control & 0x80 != 0 { -v } else { v })
    }

    fn unsigned(&mut self) -> Result<u64, String> {
        let control = self.byte()?;
        if control & 0x80 != 0 {
            return Err("negative value where a count or an index was expected".into());
        }
        self.magnitude((control & 0x0F) as usize)
    }

    /// A count, bounded by what the rest of the file could hold (each
    /// element takes at least `min_bytes`).
    fn count(&mut self, min_bytes: usize, what: &str) -> Result<usize, String> {
        let n = self.unsigned()?;
        let left = (self.bytes.len() - self.pos) as u64;
        if n.saturating_mul(min_bytes as u64) > left {
            return Err(format!(
                "{what}: count {n} is more than the rest of the file holds (the file ends early: truncated?)"
            ));
        }
        Ok(n as usize)
    }

    fn float(&mut self) -> Result<f32, String> {
        let first = *self
            .bytes
            .get(self.pos)
            .ok_or_else(|| "the file ends early (truncated?)".to_string())?;
        if first & 0x70 != 0 {
            return Err("a float in dlib's old text format (not supported)".into());
        }
        let mantissa = self.signed()?;
        let exponent = self.signed()?;
        match exponent {
            32000 => Ok(f32::INFINITY),
            32001 => Ok(f32::NEG_INFINITY),
            32002 => Ok(f32::NAN),
            e if (-32768..32000).contains(&e) => {
                // dlib: ldexp((float) mantissa, exponent).
                let m = mantissa as f32 as f64;
                Ok((m * 2f64.powi(e as i32)) as f32)
            }
            e => Err(format!("float exponent {e} out of range")),
        }
    }

    fn column(&mut self) -> Result<Vec<f32>, String> {
        let rows = self.signed()?.unsigned_abs();
        let cols = self.signed()?.unsigned_abs();
        if cols != 1 {
            return Err(format!("expected a column vector, found {rows}x{cols}"));
        }
        let left = (self.bytes.len() - self.pos) as u64;
        if rows.saturating_mul(4) > left {
            return Err(format!(
                "a vector of {rows} values is more than the rest of the file holds (the file ends early: truncated?)"
            ));
        }
        (0..rows).map(|_| self.float()).collect()
    }
}

pub(super) type Parsed = (Vec<f32>, Vec<Level>);

pub(super) fn parse(r: &mut Reader) -> Result<Parsed, String> {
    let version = r.signed()?;
    if version != 1 {
        return Err(format!("shape predictor version {version} (expected 1)"));
    }
    let mean = r.column()?;
    if mean.len() != 2 * LANDMARK_COUNT {
        return Err(format!(
            "the model has {} points; a 68-point model ({MODEL_FILE_NAME}) is needed",
            mean.len() / 2
        ));
    }
    if mean.iter().any(|v| !v.is_finite()) {
        return Err("the mean shape has a non-finite value".into());
    }
    let dim = mean.len();
    let n_levels = r.count(1, "levels")?;
    let mut levels = Vec::with_capacity(n_levels);
    for _ in 0..n_levels {
        let n_trees = r.count(2, "trees")?;
        let mut trees = Vec::with_capacity(n_trees);
        let mut leaves: Vec<f32> = Vec::new();
        for _ in 0..n_trees {
            let n_splits = r.count(6, "splits")?;
            let splits = (0..n_splits)
                .map(|_| {
                    let idx1 = r.unsigned()?;
                    let idx2 = r.unsigned()?;
                    let thresh = r.float()?;
                    let idx1 = u32::try_from(idx1).map_err(|_| "split index out of range")?;
                    let idx2 = u32::try_from(idx2).map_err(|_| "split index out of range")?;
                    Ok(Split { idx1, idx2, thresh })
                })
                .collect::<Result<Vec<_>, String>>()?;
            let n_leaves = r.count(3, "leaves")?;
            if n_leaves != n_splits + 1 || !n_leaves.is_power_of_two() {
                return Err(format!(
                    "a tree with {n_splits} splits and {n_leaves} leaves (not a complete tree)"
                ));
            }
            let leaf_start = leaves.len();
            for _ in 0..n_leaves {
                let leaf = r.column()?;
                if leaf.len() != dim {
                    return Err(format!("a leaf of {} values (expected {dim})", leaf.len()));
                }
                leaves.extend_from_slice(&leaf);
            }
            trees.push(Tree { splits, leaf_start });
        }
        levels.push(Level {
            anchors: Vec::new(),
            deltas: Vec::new(),
            trees,
            leaves,
        });
    }
    let n = r.count(1, "anchor levels")?;
    if n != n_levels {
        return Err(format!("{n} anchor lists for {n_levels} levels"));
    }
    for level in &mut levels {
        let k = r.count(2, "anchors")?;
        level.anchors = (0..k)
            .map(|_| {
                let a = r.unsigned()?;
                if a as usize >= LANDMARK_COUNT {
                    return Err(format!("anchor landmark {a} out of range"));
                }
                Ok(a as u32)
            })
            .collect::<Result<Vec<_>, String>>()?;
    }
    let n = r.count(1, "offset levels")?;
    if n != n_levels {
        return Err(format!("{n} offset lists for {n_levels} levels"));
    }
    for level in &mut levels {
        let k = r.count(4, "offsets")?;
        if k != level.anchors.len() {
            return Err(format!(
                "{k} feature offsets for {} anchors",
                level.anchors.len()
            ));
        }
        level.deltas = (0..k)
            .map(|_| Ok([r.float()?, r.float()?]))
            .collect::<Result<Vec<_>, String>>()?;
        let n_features = k as u64;
        for tree in &level.trees {
            if tree
                .splits
                .iter()
                .any(|s| s.idx1 as u64 >= n_features || s.idx2 as u64 >= n_features)
            {
                return Err(format!(
                    "a split uses a feature pixel beyond the {k} defined"
                ));
            }
        }
    }
    if r.pos != r.bytes.len() {
        return Err(format!("{} bytes after the model", r.bytes.len() - r.pos));
    }
    Ok((mean, levels))
}
