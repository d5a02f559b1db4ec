//! On-disk cache of the built deformation space: a versioned binary file
//! keyed by the face model's fingerprint and the basis spec, with a checksum.
//! A corrupt, truncated or stale file is detected and rebuilt, never trusted.
//!
//! Layout (little-endian): magic `C3DSPACE`, format version (u32), 4 zero
//! bytes, key (u64), payload length (u64), payload checksum (u64), zeros to
//! byte 64, payload. The payload holds the reference mesh, landmark sets,
//! spec, basis names, `log R` (3n x m) and `S'` (6n x m) column-major f64,
//! the fixed w-step Hessian (2m x 2m), the w-step's compact f32 basis
//! (`CompactBasis`, n x 9 x stride), and Eq. 8's Cholesky factor
//! (`CholeskyFactor`: permutation, column pointers, rows, values). The
//! large arrays start at multiples of 64 bytes in the file, so that a
//! loaded space uses them where they lie in the file's memory map
//! (`shared_array`), without a copy.

use std::path::{Path, PathBuf};

use std::sync::Arc;

use super::cache_payload::{decode, encode};
use super::shared_array::{SharedBytes, aligned_copy};
use super::space::{BasisSpec, DeformationSpace, Progress, SpaceError, StoredBasis};
use crate::face_model::{FaceModel, FaceModelSource};
use crate::util::{Fnv64, hash_bytes, write_bytes_atomically};

const MAGIC: &[u8; 8] = b"C3DSPACE";
/// Bumped whenever the layout or the way the space is computed changes.
pub const FORMAT_VERSION: u32 = 6;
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
    Ok(cache_file(dir, cache_key(model, spec)?))
}

/// The cache file of `key` inside `dir`: `space-<key in hex>.bin`.
fn cache_file(dir: &Path, key: u64) -> PathBuf {
    dir.join(format!("{FILE_PREFIX}{key:016x}{FILE_SUFFIX}"))
}

const FILE_PREFIX: &str = "space-";
const FILE_SUFFIX: &str = ".bin";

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
    let path = cache_file(dir, key);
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
    let path = cache_file(dir, key);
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
    Ok(try_load(&cache_file(dir, key), key).ok())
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
            Ok(()) => {
                remove_other_format_versions(dir_of(&path));
                match reason {
                    Some(why) => CacheOutcome::Rebuilt(path, why),
                    None => CacheOutcome::Built(path),
                }
            }
            Err(e) => CacheOutcome::BuiltNotSaved(format!("{}: {e}", path.display())),
        };
    Ok((space, outcome))
}

/// Removes the cache files in `dir` written in another format version
/// (120 MB each, never read again by this program), after a new one was
/// saved. Files of this version stay, whatever model they were made from;
/// a file that cannot be read or removed is left as it is.
fn remove_other_format_versions(dir: &Path) {
    crate::util::remove_stale_files(dir, FILE_PREFIX, FILE_SUFFIX, |head: &[u8; 12]| {
        format_version(head).is_some_and(|v| v != FORMAT_VERSION)
    });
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
        StoredBasis {
            log_rotations: parts.log_rotations,
            stretches: parts.stretches,
            weight_hessian: Some(parts.hessian),
            compact: Some(parts.compact),
            factor: Some(parts.factor),
        },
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
/// The format version a cache file's first 12 bytes announce (`None`: not a
/// cache file).
fn format_version(head: &[u8]) -> Option<u32> {
    let version = head.get(8..12)?;
    (head.get(..8)? == MAGIC).then(|| u32::from_le_bytes(version.try_into().expect("4 bytes")))
}

fn verify_header(bytes: &[u8], key: u64) -> Result<(&[u8], u64), String> {
    let version = match format_version(bytes) {
        Some(v) if bytes.len() >= HEADER_LEN => v,
        _ => return Err("not a caricature3d cache file".into()),
    };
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
