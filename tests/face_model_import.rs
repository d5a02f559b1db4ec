//! Importing ICT-FaceKit from its zip or an unpacked folder, finding it, and
//! the errors for missing or corrupt files; the space cache.
mod common;

use std::io::Read;
use std::path::Path;

use caricature3d::deformation::BasisSpec;
use caricature3d::deformation::cache::{CacheOutcome, load_or_build};
use caricature3d::face_model::{FaceModel, KEPT_VERTICES, locate_face_model};

/// Unpacks a few files of the zip into `dir` (a small ICT-FaceKit folder).
fn unpack_some(dir: &Path, names: &[&str]) {
    let zip_path = common::face_model_path().join("ICT-FaceKit-master.zip");
    let mut archive = zip::ZipArchive::new(std::fs::File::open(zip_path).unwrap()).unwrap();
    for name in names {
        let inside = format!("ICT-FaceKit-master/{name}");
        let mut f = archive.by_name(&inside).unwrap();
        let mut bytes = Vec::new();
        f.read_to_end(&mut bytes).unwrap();
        let out = dir.join(name);
        std::fs::create_dir_all(out.parent().unwrap()).unwrap();
        std::fs::write(out, bytes).unwrap();
    }
}

#[test]
fn the_zip_in_shared_is_found_and_imported() {
    let model = common::face_model();
    assert_eq!(model.reference.vertex_count(), KEPT_VERTICES);
    assert_eq!(model.reference.triangles.len(), 2 * 11144);
    assert_eq!(
        model.landmark_sets.landmarks[30], 4857,
        "nose tip (landmark 30)"
    );
    assert_eq!(model.identity_names.len(), 100);
    assert_eq!(model.expression_names.len(), 53);
    // Units and axes as ABOUT.md states: face ~18 cm wide, outer eye corners
    // 8.9 apart, the nose tip the largest z.
    let p = &model.reference.positions;
    let eyes = p[model.landmark_sets.landmarks[36] as usize]
        .distance(p[model.landmark_sets.landmarks[45] as usize]);
    assert!((eyes - 8.9).abs() < 0.1, "{eyes}");
    assert!((model.face_width() - 18.4).abs() < 0.3);
    // With no flag and no variable, the default places include ../shared.
    if std::env::var_os("CARICATURE3D_FACE_MODEL").is_none() {
        let found = locate_face_model(None).unwrap();
        assert!(found.ends_with("ict-facekit"), "{}", found.display());
    }
}

#[test]
fn an_unpacked_folder_imports_the_same_and_its_cache_follows_file_changes() {
    let dir = tempfile::tempdir().unwrap();
    unpack_some(
        dir.path(),
        &[
            "README.md",
            "FaceXModel/generic_neutral_mesh.obj",
            "FaceXModel/vertex_indices.json",
            "FaceXModel/identity000.obj",
            "FaceXModel/identity001.obj",
        ],
    );
    let model = FaceModel::open_at(dir.path()).unwrap();
    assert_eq!(model.reference, common::face_model().reference);
    assert_eq!(model.landmark_sets, common::face_model().landmark_sets);
    let spec = BasisSpec {
        identity_modes: 2,
        identity_amplitude: 1.0,
        expression_count: 0,
    };
    let cache = tempfile::tempdir().unwrap();
    // A cache file of an older format version goes when a new one is saved;
    // one of this version made from other model files, and other files, stay.
    let older = cache.path().join("space-00000000000000aa.bin");
    let mut old = b"C3DSPACE".to_vec();
    old.extend_from_slice(&(caricature3d::deformation::cache::FORMAT_VERSION - 1).to_le_bytes());
    old.resize(4096, 0);
    std::fs::write(&older, &old).unwrap();
    let other_model = cache.path().join("space-00000000000000bb.bin");
    let mut current = b"C3DSPACE".to_vec();
    current.extend_from_slice(&caricature3d::deformation::cache::FORMAT_VERSION.to_le_bytes());
    current.resize(4096, 0);
    std::fs::write(&other_model, &current).unwrap();
    let unrelated = cache.path().join("notes.bin");
    std::fs::write(&unrelated, &old).unwrap();
    let (built, outcome) = load_or_build(&model, &spec, cache.path(), &mut |_, _, _| {}).unwrap();
    assert!(!older.exists(), "the older format's file is removed");
    assert!(other_model.exists() && unrelated.exists());
    let CacheOutcome::Built(path) = outcome else {
        panic!("expected a build, got {outcome:?}")
    };
    let (loaded, outcome) = load_or_build(&model, &spec, cache.path(), &mut |_, _, _| {}).unwrap();
    assert_eq!(outcome, CacheOutcome::Loaded(path.clone()));
    assert_eq!(built.log_rotations(), loaded.log_rotations());
    assert_eq!(built.stretches(), loaded.stretches());
    assert_eq!(built.weight_hessian(), loaded.weight_hessian());
    assert_eq!(built.basis_names(), loaded.basis_names());
    // The w-step's f32 layout is stored too, the same values it is derived as.
    assert_eq!(built.compact().values(), loaded.compact().values());
    let w = caricature3d::deformation::Weights {
        rotation: vec![0.7, -0.4],
        scale: vec![0.3, 0.9],
    };
    assert_eq!(
        built.reconstruct(&w).unwrap(),
        loaded.reconstruct(&w).unwrap()
    );

    // A truncated cache is detected and rebuilt.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let (_, outcome) = load_or_build(&model, &spec, cache.path(), &mut |_, _, _| {}).unwrap();
    assert!(
        matches!(&outcome, CacheOutcome::Rebuilt(_, why) if why.contains("truncated")),
        "{outcome:?}"
    );
    // A flipped byte in the payload too.
    let mut bytes = std::fs::read(&path).unwrap();
    let k = bytes.len() - 100;
    bytes[k] ^= 0x5a;
    std::fs::write(&path, &bytes).unwrap();
    let (again, outcome) = load_or_build(&model, &spec, cache.path(), &mut |_, _, _| {}).unwrap();
    assert!(
        matches!(&outcome, CacheOutcome::Rebuilt(_, why) if why.contains("checksum")),
        "{outcome:?}"
    );
    assert_eq!(again.log_rotations(), built.log_rotations());

    // Changing a model file changes the key: the old cache is not used.
    let f = dir.path().join("FaceXModel/identity001.obj");
    let text = std::fs::read_to_string(&f)
        .unwrap()
        .replacen("v ", "v  ", 1);
    std::thread::sleep(std::time::Duration::from_millis(20));
    std::fs::write(&f, text).unwrap();
    let model = FaceModel::open_at(dir.path()).unwrap();
    let (_, outcome) = load_or_build(&model, &spec, cache.path(), &mut |_, _, _| {}).unwrap();
    assert!(
        matches!(&outcome, CacheOutcome::Built(p) if *p != path),
        "{outcome:?}"
    );
}

#[test]
fn missing_or_corrupt_models_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nowhere");
    let err = FaceModel::open_at(&missing).err().unwrap().to_string();
    assert!(
        err.contains("nowhere") && err.contains("not found"),
        "{err}"
    );

    let not_a_zip = dir.path().join("ICT-FaceKit-master.zip");
    std::fs::write(&not_a_zip, b"this is not a zip archive").unwrap();
    let err = FaceModel::open_at(&not_a_zip).err().unwrap().to_string();
    assert!(
        err.contains("ICT-FaceKit-master.zip") && err.contains("zip"),
        "{err}"
    );

    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let err = FaceModel::open_at(&empty).err().unwrap().to_string();
    assert!(err.contains("generic_neutral_mesh.obj"), "{err}");

    // A truncated neutral mesh: the OBJ has too few vertices.
    let folder = dir.path().join("kit");
    unpack_some(
        &folder,
        &["README.md", "FaceXModel/generic_neutral_mesh.obj"],
    );
    let f = folder.join("FaceXModel/generic_neutral_mesh.obj");
    let text = std::fs::read_to_string(&f).unwrap();
    std::fs::write(&f, &text[..text.len() / 3]).unwrap();
    let err = FaceModel::open_at(&folder).err().unwrap().to_string();
    assert!(err.contains("generic_neutral_mesh.obj"), "{err}");

    // A broken face (a flipped quad) is reported as a topology error.
    let flipped: String = {
        let mut seen = 0;
        text.lines()
            .map(|l| {
                if l.starts_with("f ") {
                    seen += 1;
                    if seen == 100 {
                        let mut parts: Vec<&str> = l.split_whitespace().collect();
                        parts[1..].reverse();
                        return parts.join(" ") + "\n";
                    }
                }
                format!("{l}\n")
            })
            .collect()
    };
    std::fs::write(&f, flipped).unwrap();
    let err = FaceModel::open_at(&folder).err().unwrap().to_string();
    assert!(
        err.contains("manifold") && err.contains("orientation"),
        "{err}"
    );
}
