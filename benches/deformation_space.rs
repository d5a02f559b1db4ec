//! Building the space from the OBJ files, loading the cache (and where its
//! time goes), one
//! reconstruction solve (Eq. 8) for the 11,248-vertex head.

use std::path::PathBuf;
use std::time::Duration;

use caricature3d::deformation::cache::{
    HEADER_LEN, cache_key, load, load_or_build, space_from_payload,
};
use caricature3d::deformation::reconstruct::{add_anchor, deformation_rhs};
use caricature3d::deformation::{BasisSpec, DeformationSpace, Weights};
use caricature3d::face_model::FaceModel;
use criterion::{Criterion, criterion_group, criterion_main};

fn model() -> FaceModel {
    FaceModel::open_at(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/ict-facekit"))
        .expect("ICT-FaceKit")
}

fn benches(c: &mut Criterion) {
    let model = model();
    let spec = BasisSpec::default();
    let mut group = c.benchmark_group("deformation_space");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20));
    group.bench_function("build_from_obj", |b| {
        b.iter(|| DeformationSpace::build(&model, &spec, &mut |_, _, _| {}).expect("build"))
    });
    let dir = tempfile::tempdir().expect("temp dir");
    let (space, _) = load_or_build(&model, &spec, dir.path(), &mut |_, _, _| {}).expect("space");
    let key = cache_key(&model, &spec).expect("key");
    let path = dir.path().join(format!("space-{key:016x}.bin"));
    group.bench_function("load_cache", |b| b.iter(|| load(&path, key).expect("load")));
    // Where the load's time goes: the key (the model files' fingerprint),
    // reading the file, its checksum, decoding and assembling the space
    // (the basis arrays stay in the bytes; it factors the Laplacian).
    group.bench_function("load_cache_key", |b| {
        b.iter(|| cache_key(&model, &spec).expect("key"))
    });
    group.bench_function("load_cache_read", |b| {
        b.iter(|| std::fs::read(&path).expect("read"))
    });
    let bytes = std::fs::read(&path).expect("read");
    group.bench_function("load_cache_checksum", |b| {
        b.iter(|| caricature3d::util::hash_bytes(&bytes[HEADER_LEN..]))
    });
    // From a slice, so the payload is first copied into aligned bytes.
    group.bench_function("load_cache_decode_and_assemble", |b| {
        b.iter(|| space_from_payload(&bytes[HEADER_LEN..]).expect("space"))
    });
    drop(bytes);
    group.finish();

    let mut group = c.benchmark_group("reconstruction");
    let mut w = Weights::zeros(space.basis_len());
    w.rotation[space.basis_index("jawOpen").unwrap()] = 1.5;
    w.scale[space.basis_index("jawOpen").unwrap()] = 1.5;
    w.rotation[3] = 1.0;
    w.scale[3] = 1.0;
    let t = space.blend(&w).unwrap().gradients();
    group.bench_function("solve_only", |b| {
        let mut rhs = deformation_rhs(&space.reference().positions, space.edge_weights(), &t);
        add_anchor(
            space.precomputation(),
            &mut rhs,
            space.reference().positions[space.anchor()],
        );
        b.iter(|| {
            let mut x = rhs.clone();
            space.precomputation().solve_in_place(x.as_mut());
            x
        })
    });
    group.bench_function("blend_rhs_and_solve", |b| {
        b.iter(|| space.reconstruct(&w).unwrap())
    });
    group.finish();
}

criterion_group! {
    name = all;
    // No plots: criterion's plotters backend panics where no font is installed.
    config = Criterion::default().without_plots();
    targets = benches
}
criterion_main!(all);
