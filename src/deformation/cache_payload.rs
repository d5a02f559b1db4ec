//! The cache file's payload: the deformation space's stored parts as
//! little-endian bytes (layout in [`super::cache`]), encoded for a save and
//! decoded with every count, index and number checked, the four large
//! arrays left where they lie in the shared bytes.

use faer::{Mat, MatRef};
use glam::DVec3;

use super::cholesky_factor::CholeskyFactor;
use super::compact_basis::CompactBasis;
use super::shared_array::{ALIGN, Number, SharedArray, SharedBytes, SharedMatrix};
use super::space::{BasisSpec, DeformationSpace};
use crate::face_model::LandmarkSets;
use crate::mesh::TriMesh;

/// What a payload stores of a space.
pub(super) struct Parts {
    pub(super) reference: TriMesh,
    pub(super) landmark_sets: LandmarkSets,
    pub(super) spec: BasisSpec,
    pub(super) names: Vec<String>,
    pub(super) log_rotations: SharedMatrix,
    pub(super) stretches: SharedMatrix,
    pub(super) hessian: Mat<f64>,
    pub(super) compact: CompactBasis,
    pub(super) factor: CholeskyFactor,
}

pub(super) fn encode(space: &DeformationSpace) -> Vec<u8> {
    let mut w = Writer(Vec::new());
    let n = space.vertex_count();
    w.u64(n as u64);
    for p in &space.reference().positions {
        w.f64s(&p.to_array());
    }
    w.u64(space.reference().triangles.len() as u64);
    for t in &space.reference().triangles {
        w.u32s(t);
    }
    w.u32s(&space.landmark_sets().landmarks);
    w.bytes(
        serde_json::to_string(&space.spec())
            .unwrap_or_default()
            .as_bytes(),
    );
    w.u64(space.basis_names().len() as u64);
    for name in space.basis_names() {
        w.bytes(name.as_bytes());
    }
    w.mat(space.log_rotations());
    w.mat(space.stretches());
    w.mat(space.weight_hessian().as_ref());
    let compact = space.compact();
    w.u64(compact.vertex_count as u64);
    w.u64(compact.basis_len as u64);
    w.align();
    w.f32s(compact.values());
    let (perm, col_ptr, rows, values) = space.precomputation().factor().parts();
    w.u64(perm.len() as u64);
    w.u32s(perm);
    w.u32s(col_ptr);
    w.u64(rows.len() as u64);
    w.u32s(rows);
    w.align();
    w.f64s(values);
    w.0
}

/// The payload at `start..start + len` of `shared`.
pub(super) fn decode(shared: &SharedBytes, start: usize, len: usize) -> Result<Parts, String> {
    let all: &[u8] = (**shared).as_ref();
    let bytes = all.get(start..start + len).ok_or("truncated payload")?;
    let mut r = Reader {
        bytes,
        at: 0,
        shared,
        start,
    };
    let n = r.count(50_000_000, 24)?;
    let mut positions = Vec::with_capacity(n);
    for _ in 0..n {
        positions.push(DVec3::new(r.f64()?, r.f64()?, r.f64()?));
    }
    let t = r.count(100_000_000, 12)?;
    let mut triangles = Vec::with_capacity(t);
    for _ in 0..t {
        let tri = [r.u32()?, r.u32()?, r.u32()?];
        if tri.iter().any(|&v| v as usize >= n) {
            return Err("triangle index out of range".into());
        }
        triangles.push(tri);
    }
    let mut landmarks = [0u32; 68];
    for l in &mut landmarks {
        *l = r.u32()?;
    }
    if landmarks.iter().any(|&v| v as usize >= n) {
        return Err("landmark index out of range".into());
    }
    let spec: BasisSpec = serde_json::from_slice(r.bytes()?).map_err(|e| e.to_string())?;
    let m = r.count(100_000, 8)?;
    let names = (0..m)
        .map(|_| r.bytes().map(|b| String::from_utf8_lossy(b).to_string()))
        .collect::<Result<Vec<_>, _>>()?;
    let log_rotations = r.shared_mat(3 * n, m)?;
    let stretches = r.shared_mat(6 * n, m)?;
    let hessian = r.mat(2 * m, 2 * m)?;
    let (cn, cm) = (r.u64()? as usize, r.u64()? as usize);
    if (cn, cm) != (n, m) {
        return Err(format!(
            "compact basis is for {cn} vertices and {cm} models, expected {n} and {m}"
        ));
    }
    r.align()?;
    let values = n
        .checked_mul(9 * CompactBasis::stride_for(m))
        .ok_or("overflow")?;
    let compact = CompactBasis::from_values(n, m, r.shared_array(values)?)?;
    if r.count(50_000_000, 4)? != n {
        return Err("the factor is not of the mesh's order".into());
    }
    let perm = r.u32s(n)?;
    let col_ptr = r.u32s(n + 1)?;
    let nnz = r.count(1_000_000_000, 12)?;
    let rows = r.u32s(nnz)?;
    r.align()?;
    let factor = CholeskyFactor::from_parts(perm, col_ptr, rows, r.shared_array(nnz)?)?;
    if r.at != bytes.len() {
        return Err("trailing bytes".into());
    }
    Ok(Parts {
        reference: TriMesh {
            positions,
            triangles,
        },
        landmark_sets: LandmarkSets { landmarks },
        spec,
        names,
        log_rotations,
        stretches,
        hessian,
        compact,
        factor,
    })
}

struct Writer(Vec<u8>);
impl Writer {
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.0.extend_from_slice(b);
    }
    /// Rows, columns, zeros to a multiple of [`ALIGN`], the columns.
    fn mat(&mut self, m: MatRef<f64>) {
        self.u64(m.nrows() as u64);
        self.u64(m.ncols() as u64);
        self.align();
        for c in 0..m.ncols() {
            for v in m.col(c).iter() {
                self.0.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    fn u32s(&mut self, v: &[u32]) {
        for x in v {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
    }
    fn f64s(&mut self, v: &[f64]) {
        for x in v {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
    }
    fn f32s(&mut self, v: &[f32]) {
        for x in v {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
    }
    /// Zeros up to the next multiple of [`ALIGN`] bytes of the payload.
    fn align(&mut self) {
        let len = self.0.len().next_multiple_of(ALIGN);
        self.0.resize(len, 0);
    }
}

struct Reader<'a> {
    /// The payload.
    bytes: &'a [u8],
    at: usize,
    /// The bytes the payload lies in, from `start`.
    shared: &'a SharedBytes,
    start: usize,
}
impl<'a> Reader<'a> {
    fn take(&mut self, k: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(k).ok_or("length overflow")?;
        let s = self.bytes.get(self.at..end).ok_or("truncated payload")?;
        self.at = end;
        Ok(s)
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    /// `len` u32 values, copied.
    fn u32s(&mut self, len: usize) -> Result<Vec<u32>, String> {
        let bytes = self.take(len.checked_mul(4).ok_or("length overflow")?)?;
        Ok(bytes
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect())
    }
    fn f64(&mut self) -> Result<f64, String> {
        let v = f64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes"));
        if v.is_finite() {
            Ok(v)
        } else {
            Err("non-finite number".into())
        }
    }
    fn len(&mut self, max: usize) -> Result<usize, String> {
        let v = self.u64()? as usize;
        if v > max {
            Err(format!("implausible length {v}"))
        } else {
            Ok(v)
        }
    }
    /// A count of items of at least `item_bytes` each, checked against the
    /// bytes left before anything is reserved for them.
    fn count(&mut self, max: usize, item_bytes: usize) -> Result<usize, String> {
        let v = self.len(max)?;
        let left = self.bytes.len() - self.at;
        if v.saturating_mul(item_bytes) > left {
            Err(format!(
                "{v} items of {item_bytes} bytes announced, {left} bytes left"
            ))
        } else {
            Ok(v)
        }
    }
    fn bytes(&mut self) -> Result<&'a [u8], String> {
        let k = self.len(1 << 20)?;
        self.take(k)
    }
    /// A small matrix as [`Writer::mat`] wrote it, copied out.
    fn mat(&mut self, rows: usize, cols: usize) -> Result<Mat<f64>, String> {
        Ok(self.shared_mat(rows, cols)?.view().to_owned())
    }
    /// Skips the zeros up to the next multiple of [`ALIGN`] bytes.
    fn align(&mut self) -> Result<(), String> {
        let to = self.at.next_multiple_of(ALIGN);
        self.take(to - self.at).map(|_| ())
    }
    /// `len` f32 or f64 values, where they lie in the shared bytes.
    fn shared_array<T: Number>(&mut self, len: usize) -> Result<SharedArray<T>, String> {
        let at = self.at;
        self.take(len.checked_mul(T::BYTES).ok_or("overflow")?)?;
        SharedArray::from_bytes(self.shared, self.start + at, len)
    }
    /// A matrix as [`Writer::mat`] wrote it, where it lies.
    fn shared_mat(&mut self, rows: usize, cols: usize) -> Result<SharedMatrix, String> {
        let (r, c) = (self.u64()? as usize, self.u64()? as usize);
        if (r, c) != (rows, cols) {
            return Err(format!("matrix is {r}x{c}, expected {rows}x{cols}"));
        }
        self.align()?;
        let values = self.shared_array(rows.checked_mul(cols).ok_or("overflow")?)?;
        SharedMatrix::new(rows, cols, values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A payload that announces far more vertices than it holds is refused
    /// by the count check, before anything is reserved for them (it used to
    /// reserve 1.2 GB, then find the payload truncated).
    #[test]
    fn announced_counts_are_checked_against_the_bytes_left() {
        let mut payload = Vec::new();
        payload.extend_from_slice(&49_999_999u64.to_le_bytes());
        payload.extend_from_slice(&[0u8; 48]);
        let err = decode_copy(&payload).err().expect("refused");
        assert!(
            err.contains("49999999 items of 24 bytes announced, 48 bytes left"),
            "{err}"
        );
        // Counts that fit go on to the next check.
        let mut payload = Vec::new();
        payload.extend_from_slice(&2u64.to_le_bytes());
        payload.extend_from_slice(&[0u8; 48]);
        let err = decode_copy(&payload).err().expect("refused");
        assert!(err.contains("truncated"), "{err}");
    }

    fn decode_copy(payload: &[u8]) -> Result<Parts, String> {
        decode(
            &crate::deformation::shared_array::aligned_copy(payload),
            0,
            payload.len(),
        )
    }
}
