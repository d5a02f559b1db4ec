//! Reading back what the exporter wrote: a .glb's chunks and accessors.

use std::path::Path;

/// A .glb's JSON and binary chunk.
pub fn parts(path: &Path) -> (serde_json::Value, Vec<u8>) {
    let glb = std::fs::read(path).unwrap();
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin_start = 20 + json_len + 8;
    (json, glb[bin_start..].to_vec())
}

fn width_of(kind: &str) -> usize {
    match kind {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        t => panic!("{t}"),
    }
}

fn view_bytes<'a>(doc: &serde_json::Value, bin: &'a [u8], view: &serde_json::Value) -> &'a [u8] {
    let view = &doc["bufferViews"][view.as_u64().unwrap() as usize];
    let offset = view["byteOffset"].as_u64().unwrap_or(0) as usize;
    let length = view["byteLength"].as_u64().unwrap() as usize;
    &bin[offset..offset + length]
}

fn words(bytes: &[u8]) -> impl Iterator<Item = [u8; 4]> + '_ {
    bytes.chunks_exact(4).map(|w| w.try_into().unwrap())
}

/// The floats of a float accessor (row-major, its type's width per
/// element), a sparse one's zeros and substitutions included.
pub fn floats(doc: &serde_json::Value, bin: &[u8], accessor: usize) -> Vec<f32> {
    let a = &doc["accessors"][accessor];
    assert_eq!(a["componentType"], 5126);
    let width = width_of(a["type"].as_str().unwrap());
    let n = a["count"].as_u64().unwrap() as usize * width;
    let mut out: Vec<f32> = match a.get("bufferView") {
        Some(v) => words(view_bytes(doc, bin, v))
            .take(n)
            .map(f32::from_le_bytes)
            .collect(),
        None => vec![0.0; n],
    };
    if let Some(sparse) = a.get("sparse") {
        assert_eq!(sparse["indices"]["componentType"], 5125);
        let indices = words(view_bytes(doc, bin, &sparse["indices"]["bufferView"]))
            .map(|w| u32::from_le_bytes(w) as usize);
        let values: Vec<f32> = words(view_bytes(doc, bin, &sparse["values"]["bufferView"]))
            .map(f32::from_le_bytes)
            .collect();
        for (k, i) in indices
            .take(sparse["count"].as_u64().unwrap() as usize)
            .enumerate()
        {
            out[i * width..(i + 1) * width].copy_from_slice(&values[k * width..(k + 1) * width]);
        }
    }
    out
}

/// The integers of an unsigned 32-bit accessor (the exporter's indices).
pub fn u32s(doc: &serde_json::Value, bin: &[u8], accessor: usize) -> Vec<u32> {
    let a = &doc["accessors"][accessor];
    assert_eq!(a["componentType"], 5125);
    let n = a["count"].as_u64().unwrap() as usize * width_of(a["type"].as_str().unwrap());
    words(view_bytes(doc, bin, &a["bufferView"]))
        .take(n)
        .map(u32::from_le_bytes)
        .collect()
}

/// A mesh as written: its name, texture coordinates (if any) and triangles.
pub type WrittenMesh = (String, Option<Vec<[f32; 2]>>, Vec<[u32; 3]>);

/// Per mesh of `doc`, its name, texture coordinates (if any) and triangles
/// (the first primitive's).
pub fn textured_meshes(doc: &serde_json::Value, bin: &[u8]) -> Vec<WrittenMesh> {
    doc["meshes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let p = &m["primitives"][0];
            let uv = p["attributes"].get("TEXCOORD_0").map(|a| {
                floats(doc, bin, a.as_u64().unwrap() as usize)
                    .chunks_exact(2)
                    .map(|c| [c[0], c[1]])
                    .collect()
            });
            let triangles = u32s(doc, bin, p["indices"].as_u64().unwrap() as usize)
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect();
            (m["name"].as_str().unwrap().to_string(), uv, triangles)
        })
        .collect()
}
