//! The space correction's Gram entries `phi_a^T K phi_b` (Eq. 15 over
//! space deformations, `space_correction`) between its fixed columns (the
//! affine functions and the inner landmark vertices' kernels) and every
//! column a fit may use (those, the default jaw vertices and every
//! silhouette candidate), computed once per space and kept in a file beside
//! the space's cache.
//!
//! A fresh process used to compute them on its first fit: the inner
//! columns' entries before it (`FitPrecomputation::new`, about 1500 dot
//! products of n values) and the jaw's silhouette columns against them in
//! its first P'-steps (about 1200 more, each new column also a kernel pass
//! and a Laplacian product). The table holds 2200 x 55 entries (1 MB);
//! each is the very dot product `space_correction` computes (the same
//! operands in the same order, `dot_in_lanes`), so a fit gives the same
//! bits with or without it. What a fit still computes itself are the
//! entries between two jaw columns (at most 136 a P'-step).

use std::path::{Path, PathBuf};

use super::silhouette::SilhouetteLines;
use super::space_correction::{Column, SpaceCorrectionBasis};
use crate::deformation::DeformationSpace;
use crate::util::{Fnv64, hash_bytes, write_bytes_atomically};

/// Entries between `rows` (every column a fit may use) and `fixed` (a
/// subset), row-major: `values[r * fixed.len() + f]`.
pub struct GramTable {
    fixed: Vec<Column>,
    rows: Vec<Column>,
    values: Vec<f64>,
    /// Per vertex: its kernel's row, or `u32::MAX`.
    row_of_vertex: Vec<u32>,
    /// Per vertex: its kernel's index in `fixed`, or `u32::MAX`.
    fixed_of_vertex: Vec<u32>,
}

/// Bumped whenever the entries or the file's layout change (2: the
/// checksum became XXH64).
pub const TABLE_VERSION: u32 = 2;
const MAGIC: &[u8; 8] = b"C3DGRAMT";
const HEADER_LEN: usize = 32;

impl GramTable {
    /// The fixed columns (affine, inner landmark vertices) and the rows
    /// (those, all 68 landmark vertices, every silhouette candidate), both
    /// sorted as `space_correction` orders its columns.
    fn columns(
        space: &DeformationSpace,
        silhouette: &SilhouetteLines,
    ) -> (Vec<Column>, Vec<Column>) {
        let landmarks = space.landmark_sets().landmarks;
        let mut fixed: Vec<Column> = (0..4).map(Column::Affine).collect();
        fixed.extend(landmarks[17..].iter().map(|&v| Column::Kernel(v)));
        fixed.sort_unstable();
        fixed.dedup();
        let mut rows = fixed.clone();
        rows.extend(landmarks.iter().map(|&v| Column::Kernel(v)));
        rows.extend(
            silhouette
                .candidates
                .iter()
                .flatten()
                .map(|&v| Column::Kernel(v)),
        );
        rows.sort_unstable();
        rows.dedup();
        (fixed, rows)
    }

    /// Computes every entry (on the two threads; about 0.3 s).
    pub fn build(
        space: &DeformationSpace,
        basis: &SpaceCorrectionBasis,
        silhouette: &SilhouetteLines,
    ) -> Self {
        let (fixed, rows) = Self::columns(space, silhouette);
        let values = basis.gram_rows(space, &rows, &fixed);
        Self::from_parts(space.vertex_count(), fixed, rows, values)
    }

    fn from_parts(n: usize, fixed: Vec<Column>, rows: Vec<Column>, values: Vec<f64>) -> Self {
        let index = |columns: &[Column]| {
            let mut of_vertex = vec![u32::MAX; n];
            for (k, c) in columns.iter().enumerate() {
                if let Column::Kernel(v) = *c {
                    of_vertex[v as usize] = k as u32;
                }
            }
            of_vertex
        };
        Self {
            row_of_vertex: index(&rows),
            fixed_of_vertex: index(&fixed),
            fixed,
            rows,
            values,
        }
    }

    fn row(&self, c: Column) -> Option<usize> {
        match c {
            Column::Affine(k) => Some(k as usize),
            Column::Kernel(v) => self.row_of_vertex.get(v as usize).map(|&r| r as usize),
        }
        .filter(|&r| r != u32::MAX as usize && r < self.rows.len())
    }

    fn fixed_index(&self, c: Column) -> Option<usize> {
        match c {
            Column::Affine(k) => Some(k as usize),
            Column::Kernel(v) => self.fixed_of_vertex.get(v as usize).map(|&f| f as usize),
        }
        .filter(|&f| f != u32::MAX as usize && f < self.fixed.len())
    }

    /// The entry of columns `a` and `b`, if the table holds it (one of them
    /// fixed).
    pub(super) fn get(&self, a: Column, b: Column) -> Option<f64> {
        let at = |row: Column, fixed: Column| {
            Some(self.values[self.row(row)? * self.fixed.len() + self.fixed_index(fixed)?])
        };
        at(a, b).or_else(|| at(b, a))
    }

    /// The table's file in `dir`, named by its space's [`fingerprint`].
    pub fn path(dir: &Path, fingerprint: u64) -> PathBuf {
        dir.join(format!("gram-{fingerprint:016x}.bin"))
    }

    /// Reads the table kept at `path` for the space of `fingerprint`:
    /// `None` if it is missing, truncated, corrupt or for other columns.
    pub fn load(
        path: &Path,
        fingerprint: u64,
        space: &DeformationSpace,
        silhouette: &SilhouetteLines,
    ) -> Option<Self> {
        let bytes = std::fs::read(path).ok()?;
        let (head, payload) = bytes.split_at_checked(HEADER_LEN)?;
        let word =
            |k: usize| u64::from_le_bytes(head[8 + 8 * k..16 + 8 * k].try_into().expect("8 bytes"));
        if &head[..8] != MAGIC
            || word(0) != u64::from(TABLE_VERSION)
            || word(1) != fingerprint
            || word(2) != hash_bytes(payload)
        {
            return None;
        }
        let (fixed, rows) = Self::columns(space, silhouette);
        if payload.len() != 8 * fixed.len() * rows.len() {
            return None;
        }
        let values: Vec<f64> = payload
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        if !values.iter().all(|v| v.is_finite()) {
            return None;
        }
        Some(Self::from_parts(space.vertex_count(), fixed, rows, values))
    }

    /// Writes the table of the space of `fingerprint` to `path` (a
    /// temporary file renamed over it).
    pub fn save(&self, path: &Path, fingerprint: u64) -> std::io::Result<()> {
        let mut payload = Vec::with_capacity(8 * self.values.len());
        for v in &self.values {
            payload.extend_from_slice(&v.to_le_bytes());
        }
        let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&u64::from(TABLE_VERSION).to_le_bytes());
        out.extend_from_slice(&fingerprint.to_le_bytes());
        out.extend_from_slice(&hash_bytes(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        write_bytes_atomically(path, &out)
    }

    /// The table kept in `dir`, or one built now and kept there (a folder
    /// that cannot be written keeps nothing: the table is then this
    /// process's alone).
    pub fn load_or_build(
        dir: &Path,
        space: &DeformationSpace,
        basis: &SpaceCorrectionBasis,
        silhouette: &SilhouetteLines,
    ) -> Self {
        let key = fingerprint(space, silhouette);
        let path = Self::path(dir, key);
        if let Some(table) = Self::load(&path, key, space, silhouette) {
            return table;
        }
        let table = Self::build(space, basis, silhouette);
        if table.save(&path, key).is_ok() {
            remove_other_versions(dir);
        }
        table
    }
}

/// Removes the tables in `dir` written by another [`TABLE_VERSION`] (never
/// read again), after a new one was kept; tables of this version stay,
/// whatever space they are of. A file that cannot be read or removed is
/// left as it is.
fn remove_other_versions(dir: &Path) {
    crate::util::remove_stale_files(dir, "gram-", ".bin", |head: &[u8; 16]| {
        &head[..8] == MAGIC && head[8..] != u64::from(TABLE_VERSION).to_le_bytes()
    });
}

/// Everything the entries depend on, hashed: the reference, its
/// Laplacian and anchor, the landmark and candidate vertices, the kernel's
/// tip, the table's version.
pub fn fingerprint(space: &DeformationSpace, silhouette: &SilhouetteLines) -> u64 {
    let mut h = Fnv64::new();
    let mut floats = Vec::new();
    for p in &space.reference().positions {
        floats.extend_from_slice(&p.to_array());
    }
    floats.extend_from_slice(&space.edge_weights().weights);
    floats.push(space.precomputation().anchor_weight);
    floats.push(super::kernel_sum::TIP_RADIUS);
    let mut bytes: Vec<u8> = floats.iter().flat_map(|x| x.to_le_bytes()).collect();
    for e in &space.edge_weights().edges {
        bytes.extend_from_slice(&e[0].to_le_bytes());
        bytes.extend_from_slice(&e[1].to_le_bytes());
    }
    bytes.extend_from_slice(&(space.precomputation().anchor as u64).to_le_bytes());
    for v in space
        .landmark_sets()
        .landmarks
        .iter()
        .chain(silhouette.candidates.iter().flatten())
    {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    h.write(&hash_bytes(&bytes).to_le_bytes());
    h.write(&TABLE_VERSION.to_le_bytes());
    h.finish()
}
