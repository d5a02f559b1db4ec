//! Where ICT-FaceKit is and how its files are read: the GitHub zip archive in
//! place (`ICT-FaceKit-master.zip`, everything under one top folder) or the
//! unpacked repository folder.

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::FaceModelError;

/// Environment variable naming the face model (folder or zip).
pub const FACE_MODEL_ENV: &str = "CARICATURE3D_FACE_MODEL";

/// Largest zip entry read (bytes, after decompression): ICT's OBJ files are
/// a few megabytes each, so anything far beyond is a corrupt or hostile entry
/// (a declared or deflated size of gigabytes) and is refused, not read.
pub const MAX_ZIP_ENTRY_BYTES: u64 = 256 * 1024 * 1024;

/// What a zip archive is read from: a file, or bytes in memory.
pub trait ZipReader: Read + std::io::Seek + Send {}
impl<T: Read + std::io::Seek + Send> ZipReader for T {}

/// Files of one ICT-FaceKit copy.
pub enum FaceModelSource {
    /// An unpacked folder; `model_dir` is its `FaceXModel/`.
    Folder { root: PathBuf, model_dir: PathBuf },
    /// The zip archive; `prefix` is the path of `FaceXModel/` inside it.
    Zip {
        path: PathBuf,
        prefix: String,
        archive: Mutex<zip::ZipArchive<Box<dyn ZipReader>>>,
    },
}

impl FaceModelSource {
    /// Opens a folder (the repository root, or `FaceXModel/` itself) or a zip.
    pub fn open(path: &Path) -> Result<Self, FaceModelError> {
        if !path.exists() {
            return Err(FaceModelError::NotFound {
                path: path.to_path_buf(),
                what: "the ICT-FaceKit folder or its zip archive".into(),
            });
        }
        if path.is_dir() {
            for model_dir in [path.join("FaceXModel"), path.to_path_buf()] {
                if model_dir.join("generic_neutral_mesh.obj").is_file() {
                    return Ok(Self::Folder {
                        root: path.to_path_buf(),
                        model_dir,
                    });
                }
            }
            // A folder holding the zip (such as ../shared/ict-facekit).
            let zip_path = path.join("ICT-FaceKit-master.zip");
            if zip_path.is_file() {
                return Self::open(&zip_path);
            }
            return Err(FaceModelError::NotFound {
                path: path.join("FaceXModel/generic_neutral_mesh.obj"),
                what: "ICT's neutral mesh (is this an ICT-FaceKit folder?)".into(),
            });
        }
        let file = File::open(path).map_err(|e| FaceModelError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        Self::from_zip_reader(Box::new(file), path)
    }

    /// A zip archive held in memory (`path` names it in errors): the entry
    /// point of the zip fuzz target.
    pub fn from_zip_bytes(bytes: Vec<u8>, path: &Path) -> Result<Self, FaceModelError> {
        Self::from_zip_reader(Box::new(std::io::Cursor::new(bytes)), path)
    }

    fn from_zip_reader(reader: Box<dyn ZipReader>, path: &Path) -> Result<Self, FaceModelError> {
        let archive = zip::ZipArchive::new(reader).map_err(|e| FaceModelError::Corrupt {
            path: path.to_path_buf(),
            what: format!("a zip archive ({e})"),
        })?;
        let prefix = archive
            .file_names()
            .filter_map(|n| n.ok())
            .find_map(|n| {
                n.strip_suffix("generic_neutral_mesh.obj")
                    .map(str::to_string)
            })
            .ok_or_else(|| FaceModelError::Corrupt {
                path: path.to_path_buf(),
                what: "a zip holding FaceXModel/generic_neutral_mesh.obj".into(),
            })?;
        Ok(Self::Zip {
            path: path.to_path_buf(),
            prefix,
            archive: Mutex::new(archive),
        })
    }

    /// The path shown to the user.
    pub fn display_path(&self) -> &Path {
        match self {
            Self::Folder { root, .. } => root,
            Self::Zip { path, .. } => path,
        }
    }

    /// Reads `FaceXModel/<name>` as text.
    pub fn read_model_file(&self, name: &str) -> Result<String, FaceModelError> {
        match self {
            Self::Folder { model_dir, .. } => read_text(&model_dir.join(name)),
            Self::Zip {
                path,
                prefix,
                archive,
            } => read_zip_text(path, archive, &format!("{prefix}{name}")),
        }
    }

    /// Reads the repository's README.md (which lists the landmark vertices).
    pub fn read_readme(&self) -> Result<String, FaceModelError> {
        match self {
            Self::Folder { root, model_dir } => {
                let candidates = [root.join("README.md"), model_dir.join("../README.md")];
                for c in &candidates {
                    if c.is_file() {
                        return read_text(c);
                    }
                }
                Err(FaceModelError::NotFound {
                    path: root.join("README.md"),
                    what: "ICT-FaceKit's README.md (it lists the landmark vertices)".into(),
                })
            }
            Self::Zip {
                path,
                prefix,
                archive,
            } => {
                let top = prefix.trim_end_matches('/');
                let top = top.strip_suffix("FaceXModel").unwrap_or(top);
                read_zip_text(path, archive, &format!("{top}README.md"))
            }
        }
    }

    /// Names (file stems) of the OBJ meshes in `FaceXModel/`, sorted.
    pub fn mesh_names(&self) -> Result<Vec<String>, FaceModelError> {
        let mut names: Vec<String> = match self {
            Self::Folder { model_dir, .. } => std::fs::read_dir(model_dir)
                .map_err(|e| FaceModelError::Io {
                    path: model_dir.clone(),
                    source: e,
                })?
                .filter_map(|e| e.ok())
                .filter_map(|e| {
                    let name = e.file_name().to_string_lossy().to_string();
                    name.strip_suffix(".obj").map(str::to_string)
                })
                .collect(),
            Self::Zip {
                prefix, archive, ..
            } => {
                let archive = archive.lock().unwrap_or_else(|e| e.into_inner());
                archive
                    .file_names()
                    .filter_map(|n| n.ok())
                    .filter_map(|n| n.strip_prefix(prefix.as_str()).map(str::to_string))
                    .filter(|n| !n.contains('/'))
                    .filter_map(|n| n.strip_suffix(".obj").map(str::to_string))
                    .collect()
            }
        };
        names.sort();
        Ok(names)
    }

    /// A fingerprint of the files (sizes and modification times, or the zip's
    /// CRCs) that changes when the model changes; used as the cache key.
    pub fn fingerprint(&self) -> Result<u64, FaceModelError> {
        let mut h = crate::util::Fnv64::new();
        match self {
            Self::Folder { model_dir, .. } => {
                for name in self.mesh_names()? {
                    let p = model_dir.join(format!("{name}.obj"));
                    let meta = std::fs::metadata(&p).map_err(|e| FaceModelError::Io {
                        path: p.clone(),
                        source: e,
                    })?;
                    h.write(name.as_bytes());
                    h.write(&meta.len().to_le_bytes());
                    if let Ok(m) = meta.modified()
                        && let Ok(d) = m.duration_since(std::time::UNIX_EPOCH)
                    {
                        h.write(&d.as_nanos().to_le_bytes());
                    }
                }
            }
            Self::Zip { archive, .. } => {
                let mut archive = archive.lock().unwrap_or_else(|e| e.into_inner());
                for i in 0..archive.len() {
                    if let Ok(f) = archive.by_index_raw(i) {
                        h.write(f.name().unwrap_or_default().as_bytes());
                        h.write(&f.crc32().to_le_bytes());
                        h.write(&f.size().to_le_bytes());
                    }
                }
            }
        }
        Ok(h.finish())
    }
}

fn read_text(path: &Path) -> Result<String, FaceModelError> {
    let bytes = std::fs::read(path).map_err(|e| FaceModelError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    String::from_utf8(bytes).map_err(|_| FaceModelError::Corrupt {
        path: path.to_path_buf(),
        what: "UTF-8 text".into(),
    })
}

fn read_zip_text(
    zip_path: &Path,
    archive: &Mutex<zip::ZipArchive<Box<dyn ZipReader>>>,
    entry: &str,
) -> Result<String, FaceModelError> {
    let mut archive = archive.lock().unwrap_or_else(|e| e.into_inner());
    let shown = zip_path.join(entry);
    let mut file = archive
        .by_name(entry)
        .map_err(|_| FaceModelError::NotFound {
            path: shown.clone(),
            what: format!("{entry} inside the zip"),
        })?;
    // The declared size is only a hint: reserve no more than the limit and
    // read no more than the limit (a deflated entry can expand far beyond
    // what it declares).
    let too_large = |size: u64| FaceModelError::Corrupt {
        path: shown.clone(),
        what: format!("a zip entry of at most {MAX_ZIP_ENTRY_BYTES} bytes, not {size}"),
    };
    if file.size() > MAX_ZIP_ENTRY_BYTES {
        return Err(too_large(file.size()));
    }
    let mut bytes = Vec::with_capacity(file.size() as usize);
    (&mut file)
        .take(MAX_ZIP_ENTRY_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| FaceModelError::Corrupt {
            path: shown.clone(),
            what: format!("a readable zip entry ({e})"),
        })?;
    if bytes.len() as u64 > MAX_ZIP_ENTRY_BYTES {
        return Err(too_large(bytes.len() as u64));
    }
    String::from_utf8(bytes).map_err(|_| FaceModelError::Corrupt {
        path: shown,
        what: "a UTF-8 zip entry".into(),
    })
}

/// Finds the face model: `explicit` (the `--face-model` flag), then
/// `$CARICATURE3D_FACE_MODEL`, then the documented default places:
/// `../shared/ict-facekit` and `./ict-facekit`, `./ICT-FaceKit`,
/// `./ICT-FaceKit-master(.zip)` relative to the working directory and to the
/// crate root, and `$XDG_DATA_HOME/caricature3d/ICT-FaceKit`.
pub fn locate_face_model(explicit: Option<&Path>) -> Result<PathBuf, FaceModelError> {
    if let Some(p) = explicit {
        return Ok(p.to_path_buf());
    }
    if let Some(p) = std::env::var_os(FACE_MODEL_ENV).filter(|v| !v.is_empty()) {
        return Ok(PathBuf::from(p));
    }
    let candidates = default_places();
    for c in &candidates {
        if c.exists() {
            return Ok(c.clone());
        }
    }
    Err(FaceModelError::NotLocated {
        tried: candidates
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
    })
}

fn default_places() -> Vec<PathBuf> {
    let mut bases = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        bases.push(cwd);
    }
    bases.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")));
    if let Ok(exe) = std::env::current_exe()
        && let Some(dir) = exe.parent()
    {
        bases.push(dir.to_path_buf());
    }
    let mut out = Vec::new();
    for b in &bases {
        for rel in [
            "../shared/ict-facekit",
            "ict-facekit",
            "ICT-FaceKit",
            "ICT-FaceKit-master",
            "ICT-FaceKit-master.zip",
        ] {
            out.push(b.join(rel));
        }
    }
    if let Some(data) = std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))
    {
        out.push(data.join("caricature3d/ICT-FaceKit"));
    }
    out
}
