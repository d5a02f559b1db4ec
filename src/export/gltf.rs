//! glTF 2.0 export: positions, normals, indices and (when textured) texture
//! coordinates with the image, as a binary .glb or as .gltf + .bin + .png.
//! Positions are written in metres (glTF's unit) from the model's cm.

use std::path::Path;

use serde_json::json;

use super::{ExportError, ExportMesh, FileSet, encode_png, sibling};
use crate::mesh::vertex_normals;

struct Packed {
    json: serde_json::Value,
    bin: Vec<u8>,
    png: Option<Vec<u8>>,
}

fn pad4(buf: &mut Vec<u8>, byte: u8) {
    while !buf.len().is_multiple_of(4) {
        buf.push(byte);
    }
}

/// Builds the glTF document; `embed_image` puts the PNG in the binary buffer
/// (for .glb), otherwise the image is referenced as `<stem>.png`.
fn pack(
    mesh: &ExportMesh,
    stem: &str,
    embed_image: bool,
    bin_uri: Option<String>,
) -> Result<Packed, ExportError> {
    let n = mesh.positions.len();
    let normals = vertex_normals(mesh.positions, mesh.triangles);
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    // Positions (cm -> m).
    let offset = bin.len();
    for p in mesh.positions {
        let v = [
            (p.x * 0.01) as f32,
            (p.y * 0.01) as f32,
            (p.z * 0.01) as f32,
        ];
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
            bin.extend_from_slice(&v[k].to_le_bytes());
        }
    }
    views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bin.len() - offset, "target": 34962}));
    accessors.push(json!({"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi}));
    // Normals.
    let offset = bin.len();
    for nv in &normals {
        let v = if nv.length_squared() > 0.0 {
            *nv
        } else {
            glam::DVec3::Z
        };
        for k in 0..3 {
            bin.extend_from_slice(&(v[k] as f32).to_le_bytes());
        }
    }
    views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bin.len() - offset, "target": 34962}));
    accessors.push(json!({"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"}));
    let mut attributes = json!({"POSITION": 0, "NORMAL": 1});
    // Texture coordinates (glTF's v points down the image).
    if let Some(tex) = &mesh.texture {
        let offset = bin.len();
        for uv in tex.uv {
            bin.extend_from_slice(&uv[0].to_le_bytes());
            bin.extend_from_slice(&(1.0 - uv[1]).to_le_bytes());
        }
        views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bin.len() - offset, "target": 34962}));
        accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5126, "count": n, "type": "VEC2"}));
        attributes["TEXCOORD_0"] = json!(accessors.len() - 1);
    }
    // Indices.
    let offset = bin.len();
    for t in mesh.triangles {
        for &i in t {
            bin.extend_from_slice(&i.to_le_bytes());
        }
    }
    views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bin.len() - offset, "target": 34963}));
    accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5125, "count": mesh.triangles.len() * 3, "type": "SCALAR"}));
    let index_accessor = accessors.len() - 1;
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "caricature3d"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": stem}],
        "meshes": [{"name": stem, "primitives": [{"attributes": attributes, "indices": index_accessor, "material": 0, "mode": 4}]}],
        "materials": [{"name": "caricature", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.9}}],
    });
    let mut png_out = None;
    if let Some(tex) = &mesh.texture {
        let png = encode_png(tex.image)?;
        doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": 0});
        doc["textures"] = json!([{"source": 0, "sampler": 0}]);
        doc["samplers"] =
            json!([{"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071}]);
        if embed_image {
            pad4(&mut bin, 0);
            let offset = bin.len();
            bin.extend_from_slice(&png);
            views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": png.len()}));
            doc["images"] = json!([{"bufferView": views.len() - 1, "mimeType": "image/png"}]);
        } else {
            doc["images"] = json!([{"uri": format!("{stem}.png")}]);
            png_out = Some(png);
        }
    }
    pad4(&mut bin, 0);
    let mut buffer = json!({"byteLength": bin.len()});
    if let Some(uri) = bin_uri {
        buffer["uri"] = json!(uri);
    }
    doc["buffers"] = json!([buffer]);
    doc["bufferViews"] = json!(views);
    doc["accessors"] = json!(accessors);
    Ok(Packed {
        json: doc,
        bin,
        png: png_out,
    })
}

fn stem_of(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "mesh".into())
}

/// Writes a binary glTF (.glb) with everything embedded.
pub fn write_glb(mesh: &ExportMesh, path: &Path) -> Result<(), ExportError> {
    let packed = pack(mesh, &stem_of(path), true, None)?;
    let mut json_bytes = serde_json::to_vec(&packed.json).expect("JSON value serialises");
    pad4(&mut json_bytes, b' ');
    let total = 12 + 8 + json_bytes.len() + 8 + packed.bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(packed.bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&packed.bin);
    let mut files = FileSet::default();
    files.stage(path, &out)?;
    files.commit()
}

/// Writes .gltf (JSON) with `<stem>.bin` and, when textured, `<stem>.png`.
pub fn write_gltf(mesh: &ExportMesh, path: &Path) -> Result<(), ExportError> {
    let stem = stem_of(path);
    let packed = pack(mesh, &stem, false, Some(format!("{stem}.bin")))?;
    let mut files = FileSet::default();
    files.stage(&sibling(path, "bin"), &packed.bin)?;
    if let Some(png) = &packed.png {
        files.stage(&sibling(path, "png"), png)?;
    }
    let text = serde_json::to_vec_pretty(&packed.json).expect("JSON value serialises");
    files.stage(path, &text)?;
    files.commit()
}
