//! On-disk cache of the built deformation space: a versioned binary file
//! keyed by the face model's fingerprint and the basis spec, with a checksum.
//! A corrupt, truncated or stale file is detected and rebuilt, never trusted.
//!
//! Layout (little-endian): magic `C3DSPACE`, format version (u32), 4 zero
//! bytes, key (u64), payload length (u64), payload checksum (u64), zeros to
//! byte 64, payload. The payload holds the reference mesh, landmark sets,
//! spec, basis names, `log R` (3n x m) and `S'` (6n x m) column-major f64,
//! the fixed w-step Hessian (2m x 2m), and the w-step's compact f32 basis
//! (`CompactBasis`, n x 9 x stride). The four large arrays start at
//! multiples of 64 bytes in the file, so that a loaded space uses them where
//! they lie in the file's memory map (`shared_array`), without a copy.

use std::path::{Path, PathBuf};

use std::sync::Arc;

use faer::{Mat, MatRef};
use glam::DVec3;

use super::compact_basis::CompactBasis;
use super::shared_array::{ALIGN, Number, SharedArray, SharedBytes, SharedMatrix, aligned_copy};
use super::space::{BasisSpec, DeformationSpace, Progress, SpaceError};
use crate::face_model::{FaceModel, FaceModelSource, LandmarkSets};
use crate::mesh::TriMesh;
use crate::util::{Fnv64, hash_bytes, write_bytes_atomically};

const MAGIC: &[u8; 8] = b"C3DSPACE";
/// Bumped whenever the layout or the way the space is computed changes.
pub const FORMAT_VERSION: u32 = 4;
/// Bytes before the payload.
pub const HEADER_LEN: usize = 64;
/// Environment variable overriding the cache folder.
pub const CACHE_DIR_ENV: &str = "CARICATURE3D_CACHE_DIR";

/// What happened when the space was requested.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CacheOutcome {
    Loaded(PathBuf),
    /// Built because no cache existed; saved to the path.
    Built(PathBuf),
    /// Built because the cache was unusable (the reason); saved to the path.
    Rebuilt(PathBuf, String),
    /// Built, but the cache could not be written (the reason).
    BuiltNotSaved(String),
}

/// The state of the cache file for a model and spec, without building.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CacheState {
    Fresh(PathBuf),
    Missing(PathBuf),
    Unusable(PathBuf, String),
}

/// The cache folder: `$CARICATURE3D_CACHE_DIR`, else `$XDG_CACHE_HOME/caricature3d`,
/// else `~/.cache/caricature3d`, else the system temporary folder.
pub fn default_cache_dir() -> PathBuf {
    if let Some(p) = std::env::var_os(CACHE_DIR_ENV).filter(|v| !v.is_empty()) {
        return PathBuf::from(p);
    }
    if let Some(p) = std::env::var_os("XDG_CACHE_HOME").filter(|v| !v.is_empty()) {
        return PathBuf::from(p).join("caricature3d");
    }
    if let Some(h) = std::env::var_os("HOME").filter(|v| !v.is_empty()) {
        return PathBuf::from(h).join(".cache/caricature3d");
    }
    std::env::temp_dir().join("caricature3d")
}

/// The cache key of a model and spec.
pub fn cache_key(model: &FaceModel, spec: &BasisSpec) -> Result<u64, SpaceError> {
    cache_key_of(&model.source, spec)
}

/// [`cache_key`] from the model's source alone (its fingerprint).
pub fn cache_key_of(source: &FaceModelSource, spec: &BasisSpec) -> Result<u64, SpaceError> {
    let mut h = Fnv64::new();
    h.write(&source.fingerprint()?.to_le_bytes());
    h.write(serde_json::to_string(spec).unwrap_or_default().as_bytes());
    h.write(&FORMAT_VERSION.to_le_bytes());
    Ok(h.finish())
}

/// The cache file for a model and spec inside `dir`.
pub fn cache_path(dir: &Path, model: &FaceModel, spec: &BasisSpec) -> Result<PathBuf, SpaceError> {
    Ok(dir.join(format!("space-{:016x}.bin", cache_key(model, spec)?)))
}

/// Whether a usable cache exists (reads and verifies it).
pub fn cache_state(
    dir: &Path,
    model: &FaceModel,
    spec: &BasisSpec,
) -> Result<CacheState, SpaceError> {
    let path = cache_path(dir, model, spec)?;
    if !path.exists() {
        return Ok(CacheState::Missing(path));
    }
    let key = cache_key(model, spec)?;
    Ok(
        match std::fs::read(&path)
            .map_err(|e| e.to_string())
            .and_then(|b| verify(&b, key).map(|_| ()))
        {
            Ok(()) => CacheState::Fresh(path),
            Err(why) => CacheState::Unusable(path, why),
        },
    )
}

/// Loads the space from the cache in `dir`, or builds it (reporting progress)
/// and saves it there.
pub fn load_or_build(
    model: &FaceModel,
    spec: &BasisSpec,
    dir: &Path,
    progress: Progress,
) -> Result<(DeformationSpace, CacheOutcome), SpaceError> {
    let key = cache_key(model, spec)?;
    let path = dir.join(format!("space-{key:016x}.bin"));
    let loaded = try_load(&path, key);
    finish_load_or_build(model, spec, path, key, loaded, progress)
}

/// [`FaceModel::from_source`] and [`load_or_build`] at once: the cache file
/// (named by the source's fingerprint alone) is read and decoded on a
/// second thread, named "space-cache", while the model's neutral mesh, its
/// landmark sets and names are imported; a space is built only after both,
/// when the cache was missing or unusable. The same model, space and
/// outcome as the two calls one after the other.
pub fn open_model_and_space(
    source: FaceModelSource,
    spec: &BasisSpec,
    dir: &Path,
    progress: Progress,
) -> Result<(FaceModel, DeformationSpace, CacheOutcome), SpaceError> {
    let key = cache_key_of(&source, spec)?;
    let path = dir.join(format!("space-{key:016x}.bin"));
    let (model, loaded) = crate::util::join(
        "space-cache",
        || FaceModel::from_source(source),
        || try_load(&path, key),
    );
    let model = model?;
    let (space, outcome) = finish_load_or_build(&model, spec, path, key, loaded, progress)?;
    Ok((model, space, outcome))
}

/// The space cached for `source` and `spec` in `dir`, read without
/// importing the face model (the file is named by the source's fingerprint
/// alone): `None` when there is no usable cache, which
/// [`load_or_build`] then reports and rebuilds.
pub fn load_cached(
    source: &FaceModelSource,
    spec: &BasisSpec,
    dir: &Path,
) -> Result<Option<DeformationSpace>, SpaceError> {
    let key = cache_key_of(source, spec)?;
    Ok(try_load(&dir.join(format!("space-{key:016x}.bin")), key).ok())
}

/// What reading the cache at `path` gave: the space, or (when a file was
/// there) why it was not used.
type Loaded = Result<DeformationSpace, Option<String>>;

fn try_load(path: &Path, key: u64) -> Loaded {
    if !path.exists() {
        return Err(None);
    }
    match load(path, key) {
        Ok(space) => Ok(space),
        Err(LoadError::Unusable(why)) => Err(Some(why)),
        // Data that pass the checks but do not make a space (they do not
        // factor, say) are rebuilt too, never fatal.
        Err(LoadError::Space(e)) => Err(Some(format!("its data make no space ({e})"))),
    }
}

/// The loaded space, or the space built (and saved to `path`) when `loaded`
/// failed.
fn finish_load_or_build(
    model: &FaceModel,
    spec: &BasisSpec,
    path: PathBuf,
    key: u64,
    loaded: Loaded,
    progress: Progress,
) -> Result<(DeformationSpace, CacheOutcome), SpaceError> {
    let reason = match loaded {
        Ok(space) => return Ok((space, CacheOutcome::Loaded(path))),
        Err(reason) => reason,
    };
    let space = DeformationSpace::build(model, spec, progress)?;
    let outcome =
        match std::fs::create_dir_all(dir_of(&path)).and_then(|_| save(&space, &path, key)) {
            Ok(()) => match reason {
                Some(why) => CacheOutcome::Rebuilt(path, why),
                None => CacheOutcome::Built(path),
            },
            Err(e) => CacheOutcome::BuiltNotSaved(format!("{}: {e}", path.display())),
        };
    Ok((space, outcome))
}

fn dir_of(path: &Path) -> &Path {
    path.parent().unwrap_or(Path::new("."))
}

/// Why a cache file was not used.
#[derive(Debug)]
pub enum LoadError {
    Unusable(String),
    Space(SpaceError),
}

/// Writes the space to `path` (atomically).
pub fn save(space: &DeformationSpace, path: &Path, key: u64) -> std::io::Result<()> {
    let payload = encode(space);
    let mut out = Vec::with_capacity(payload.len() + HEADER_LEN);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&[0u8; 4]);
    out.extend_from_slice(&key.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&hash_bytes(&payload).to_le_bytes());
    out.resize(HEADER_LEN, 0);
    out.extend_from_slice(&payload);
    write_bytes_atomically(path, &out)
}

/// Reads and verifies the cache at `path`, expecting `key`.
///
/// The file is mapped into memory rather than read, and the space keeps the
/// map: its four large arrays (120 MB) are used where they lie in it (their
/// copy and its page faults were most of the load). The cache is only ever
/// replaced by renaming a new file over it (`write_bytes_atomically`),
/// never rewritten in place, so a mapped file does not change while a
/// process uses it (a replaced file lives on, unnamed, until its map is
/// dropped); another program truncating it in place would end the process
/// (SIGBUS). Where mapping fails, the file is read into memory.
pub fn load(path: &Path, key: u64) -> Result<DeformationSpace, LoadError> {
    let file = std::fs::File::open(path).map_err(|e| LoadError::Unusable(e.to_string()))?;
    // SAFETY: see above; the map is read only.
    match unsafe { memmap2::MmapOptions::new().populate().map(&file) } {
        Ok(map) => load_shared(Arc::new(map), key),
        Err(_) => {
            let bytes = std::fs::read(path).map_err(|e| LoadError::Unusable(e.to_string()))?;
            load_bytes(&bytes, key)
        }
    }
}

/// [`load`] from a whole cache file's bytes, copied.
pub fn load_bytes(bytes: &[u8], key: u64) -> Result<DeformationSpace, LoadError> {
    load_shared(aligned_copy(bytes), key)
}

/// Verifies a whole cache file's bytes (header, key, checksum) and decodes
/// it: the checksum on a second thread while the payload is decoded (the
/// decoder checks every count, index and number, so a corrupt payload
/// decodes to an error or to a space that is then thrown away).
fn load_shared(bytes: SharedBytes, key: u64) -> Result<DeformationSpace, LoadError> {
    let all: &[u8] = (*bytes).as_ref();
    let (payload, sum) = verify_header(all, key).map_err(LoadError::Unusable)?;
    let (space, sum_ok) = crate::util::join(
        "cache-checksum",
        || space_from_shared(&bytes, HEADER_LEN, payload.len()),
        || hash_bytes(payload) == sum,
    );
    if !sum_ok {
        return Err(LoadError::Unusable(CHECKSUM_MISMATCH.into()));
    }
    space
}

const CHECKSUM_MISMATCH: &str = "checksum mismatch (corrupt)";

/// Decodes a payload (the bytes after the header, already verified) into a
/// space. The entry point of the cache fuzz target, which skips the checksum
/// so that mutations reach the decoder.
pub fn space_from_payload(payload: &[u8]) -> Result<DeformationSpace, LoadError> {
    space_from_shared(&aligned_copy(payload), 0, payload.len())
}

/// The space of the payload at `start..start + len` of `bytes`.
fn space_from_shared(
    bytes: &SharedBytes,
    start: usize,
    len: usize,
) -> Result<DeformationSpace, LoadError> {
    let parts = decode(bytes, start, len).map_err(LoadError::Unusable)?;
    DeformationSpace::assemble(
        parts.reference,
        parts.landmark_sets,
        parts.spec,
        parts.names,
        parts.log_rotations,
        parts.stretches,
        Some(parts.hessian),
        Some(parts.compact),
    )
    .map_err(LoadError::Space)
}

fn verify(bytes: &[u8], key: u64) -> Result<&[u8], String> {
    let (payload, sum) = verify_header(bytes, key)?;
    if hash_bytes(payload) != sum {
        return Err(CHECKSUM_MISMATCH.into());
    }
    Ok(payload)
}

/// The header's checks (magic, version, key, length); the payload and the
/// checksum it announces.
fn verify_header(bytes: &[u8], key: u64) -> Result<(&[u8], u64), String> {
    if bytes.len() < HEADER_LEN || &bytes[..8] != MAGIC {
        return Err("not a caricature3d cache file".into());
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(format!(
            "format version {version}, expected {FORMAT_VERSION}"
        ));
    }
    let file_key = u64::from_le_bytes(bytes[16..24].try_into().expect("8 bytes"));
    if file_key != key {
        return Err("made from other model files".into());
    }
    let len = u64::from_le_bytes(bytes[24..32].try_into().expect("8 bytes")) as usize;
    let sum = u64::from_le_bytes(bytes[32..40].try_into().expect("8 bytes"));
    let payload = &bytes[HEADER_LEN..];
    if payload.len() != len {
        return Err(format!(
            "truncated: {} of {len} payload bytes",
            payload.len()
        ));
    }
    Ok((payload, sum))
}

struct Parts {
    reference: TriMesh,
    landmark_sets: LandmarkSets,
    spec: BasisSpec,
    names: Vec<String>,
    log_rotations: SharedMatrix,
    stretches: SharedMatrix,
    hessian: Mat<f64>,
    compact: CompactBasis,
}

fn encode(space: &DeformationSpace) -> Vec<u8> {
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
    w.0
}

/// The payload at `start..start + len` of `shared`.
fn decode(shared: &SharedBytes, start: usize, len: usize) -> Result<Parts, String> {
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
    })
}

struct Writer(Vec<u8>);
impl Writer {
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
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
    fn mat(&mut self, rows: usize, cols: usize) -> Result<Mat<f64>, String> {
        let (r, c) = (self.u64()? as usize, self.u64()? as usize);
        if (r, c) != (rows, cols) {
            return Err(format!("matrix is {r}x{c}, expected {rows}x{cols}"));
        }
        self.align()?;
        let raw = self.take(
            rows.checked_mul(cols)
                .and_then(|k| k.checked_mul(8))
                .ok_or("overflow")?,
        )?;
        let mut m = Mat::<f64>::zeros(rows, cols);
        let mut chunks = raw.chunks_exact(8);
        for col in 0..cols {
            let dst = m
                .col_mut(col)
                .try_as_col_major_mut()
                .expect("contiguous")
                .as_slice_mut();
            for v in dst.iter_mut() {
                let x =
                    f64::from_le_bytes(chunks.next().expect("sized").try_into().expect("8 bytes"));
                if !x.is_finite() {
                    return Err("non-finite number".into());
                }
                *v = x;
            }
        }
        Ok(m)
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
        decode(&aligned_copy(payload), 0, payload.len())
    }
}
