//! glTF 2.0 export: one node and mesh per object, each with positions,
//! normals, indices, its own material and (when textured) texture
//! coordinates with its image, as a binary .glb or as .gltf + .bin + .png;
//! morph targets (position deltas, default weight 0) with their names in
//! `mesh.extras.targetNames` and in the primitive's extras.
//! Positions are written in metres (glTF's unit) from the model's cm. A
//! textured object's seam copies ([`SeamedUv`](crate::mesh::uv_seams::SeamedUv))
//! follow its own vertices, so vertex k < n is still the object's vertex k;
//! textures repeat in u (a copy past the cylinder's seam reads the texture's
//! left edge) and clamp in v.
//!
//! With an [`ExportAnimation`], each object's node sits at its origin
//! (translation from its parent's), under its parent's node, and the
//! animation's channels key morph weights and node rotations (LINEAR).

use std::borrow::Cow;
use std::path::Path;

use serde_json::json;

use super::{
    ChannelValues, ExportAnimation, ExportError, ExportObject, FileSet, encode_png, sibling,
    srgb_to_linear, texture_file_name,
};
use crate::mesh::vertex_normals;

struct Packed {
    json: serde_json::Value,
    bin: Vec<u8>,
    /// (file name, PNG) of each texture written beside a .gltf.
    png: Vec<(String, Vec<u8>)>,
}

/// Morph-target deltas smaller than this (cm, in every coordinate) are
/// written as zero: 0.05 mm, far below what a viewer shows
/// (docs/expressions.md, "Cost": the .glb sizes).
pub const MORPH_EPSILON_CM: f64 = 5e-3;

fn pad4(buf: &mut Vec<u8>, byte: u8) {
    while !buf.len().is_multiple_of(4) {
        buf.push(byte);
    }
}

/// Appends `bytes` as a buffer view (4-byte aligned); returns its index.
fn push_view(
    bin: &mut Vec<u8>,
    views: &mut Vec<serde_json::Value>,
    bytes: &[u8],
    target: Option<u32>,
) -> usize {
    pad4(bin, 0);
    let offset = bin.len();
    bin.extend_from_slice(bytes);
    let mut view = json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()});
    if let Some(t) = target {
        view["target"] = json!(t);
    }
    views.push(view);
    views.len() - 1
}

/// Builds the glTF document: one node, mesh and material per object;
/// `embed_image` puts the PNGs in the binary buffer (for .glb), otherwise
/// object k's image is referenced as [`texture_file_name`].
fn pack(
    objects: &[ExportObject],
    animation: Option<&ExportAnimation>,
    stem: &str,
    embed_image: bool,
    bin_uri: Option<String>,
) -> Result<Packed, ExportError> {
    if let Some(a) = animation {
        check_animation(objects, a)?;
    }
    let origin_of = |k: usize| {
        animation
            .map(|a| a.origins_cm[k])
            .unwrap_or(glam::DVec3::ZERO)
    };
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let (mut nodes, mut meshes, mut materials) = (Vec::new(), Vec::new(), Vec::new());
    let (mut images, mut textures) = (Vec::new(), Vec::new());
    let mut png_out = Vec::new();
    for (index, object) in objects.iter().enumerate() {
        let mesh = &object.mesh;
        let mesh_n = mesh.positions.len();
        // A textured mesh's seam copies become vertices after its own: the
        // copies take their vertex's position, normal (of the whole, unsplit
        // surface, so no shading seam) and morph deltas.
        let seamed = mesh.texture.as_ref().map(|t| t.uv);
        let normals = vertex_normals(mesh.positions, mesh.triangles);
        let (positions, normals, triangles) = match seamed {
            Some(s) => (
                Cow::Owned(s.expand(mesh.positions)),
                s.expand(&normals),
                s.triangles.as_slice(),
            ),
            None => (Cow::Borrowed(mesh.positions), normals, mesh.triangles),
        };
        let n = positions.len();
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        // Positions (cm -> m), relative to the node's origin.
        let origin = origin_of(index);
        let mut bytes = Vec::with_capacity(n * 12);
        for p in positions.iter() {
            let p = *p - origin;
            let v = [
                (p.x * 0.01) as f32,
                (p.y * 0.01) as f32,
                (p.z * 0.01) as f32,
            ];
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
                bytes.extend_from_slice(&v[k].to_le_bytes());
            }
        }
        let view = push_view(&mut bin, &mut views, &bytes, Some(34962));
        accessors.push(json!({"bufferView": view, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi}));
        let mut attributes = json!({"POSITION": accessors.len() - 1});
        // Normals.
        bytes.clear();
        for nv in &normals {
            let v = if nv.length_squared() > 0.0 {
                *nv
            } else {
                glam::DVec3::Z
            };
            for k in 0..3 {
                bytes.extend_from_slice(&(v[k] as f32).to_le_bytes());
            }
        }
        let view = push_view(&mut bin, &mut views, &bytes, Some(34962));
        accessors
            .push(json!({"bufferView": view, "componentType": 5126, "count": n, "type": "VEC3"}));
        attributes["NORMAL"] = json!(accessors.len() - 1);
        // Texture coordinates (glTF's v points down the image).
        if let Some(tex) = &mesh.texture {
            bytes.clear();
            for uv in &tex.uv.uv {
                bytes.extend_from_slice(&uv[0].to_le_bytes());
                bytes.extend_from_slice(&(1.0 - uv[1]).to_le_bytes());
            }
            let view = push_view(&mut bin, &mut views, &bytes, Some(34962));
            accessors.push(
                json!({"bufferView": view, "componentType": 5126, "count": n, "type": "VEC2"}),
            );
            attributes["TEXCOORD_0"] = json!(accessors.len() - 1);
        }
        // Indices.
        bytes.clear();
        for t in triangles {
            for &i in t {
                bytes.extend_from_slice(&i.to_le_bytes());
            }
        }
        let view = push_view(&mut bin, &mut views, &bytes, Some(34963));
        accessors.push(json!({"bufferView": view, "componentType": 5125, "count": triangles.len() * 3, "type": "SCALAR"}));
        let index_accessor = accessors.len() - 1;
        let mut material = json!({"name": object.material_name, "pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 0.9}});
        if let Some(tex) = &mesh.texture {
            let png = encode_png(tex.image)?;
            material["pbrMetallicRoughness"]["baseColorFactor"] = json!([1.0, 1.0, 1.0, 1.0]);
            material["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": textures.len()});
            textures.push(json!({"source": images.len(), "sampler": 0}));
            if embed_image {
                let view = push_view(&mut bin, &mut views, &png, None);
                images.push(json!({"bufferView": view, "mimeType": "image/png"}));
            } else {
                let name = texture_file_name(stem, index, object.name);
                images.push(json!({"uri": name}));
                png_out.push((name, png));
            }
        } else {
            let [r, g, b] = object.base_colour_srgb.map(srgb_to_linear);
            material["pbrMetallicRoughness"]["baseColorFactor"] = json!([r, g, b, 1.0]);
        }
        materials.push(material);
        let mut primitive = json!({"attributes": attributes, "indices": index_accessor, "material": materials.len() - 1, "mode": 4});
        let mut gltf_mesh = json!({"name": object.name});
        if !object.morph_targets.is_empty() {
            let mut targets = Vec::new();
            for target in &object.morph_targets {
                if target.deltas.len() != mesh_n {
                    return Err(ExportError::MorphTargetSize {
                        object: object.name.to_string(),
                        name: target.name.to_string(),
                        expected: mesh_n,
                        found: target.deltas.len(),
                    });
                }
                let deltas = match seamed {
                    Some(s) => Cow::Owned(s.expand(target.deltas)),
                    None => Cow::Borrowed(target.deltas),
                };
                // Deltas below MORPH_EPSILON_CM are written as zero; a target
                // that moves few vertices is a sparse accessor (indices and
                // values of the moved ones only).
                let moved: Vec<(u32, [f32; 3])> = deltas
                    .iter()
                    .enumerate()
                    .filter(|(_, d)| d.abs().max_element() >= MORPH_EPSILON_CM)
                    .map(|(i, d)| {
                        let v = [
                            (d.x * 0.01) as f32,
                            (d.y * 0.01) as f32,
                            (d.z * 0.01) as f32,
                        ];
                        (i as u32, v)
                    })
                    .collect();
                let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
                for (_, v) in &moved {
                    for k in 0..3 {
                        lo[k] = lo[k].min(v[k]);
                        hi[k] = hi[k].max(v[k]);
                    }
                }
                if moved.len() < n {
                    // The vertices left out are zero.
                    for k in 0..3 {
                        lo[k] = lo[k].min(0.0);
                        hi[k] = hi[k].max(0.0);
                    }
                }
                if 2 * moved.len() < n {
                    bytes.clear();
                    for (i, _) in &moved {
                        bytes.extend_from_slice(&i.to_le_bytes());
                    }
                    let indices = push_view(&mut bin, &mut views, &bytes, None);
                    bytes.clear();
                    for (_, v) in &moved {
                        for x in v {
                            bytes.extend_from_slice(&x.to_le_bytes());
                        }
                    }
                    let values = push_view(&mut bin, &mut views, &bytes, None);
                    let mut accessor = json!({"componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi});
                    if !moved.is_empty() {
                        accessor["sparse"] = json!({
                            "count": moved.len(),
                            "indices": {"bufferView": indices, "componentType": 5125},
                            "values": {"bufferView": values},
                        });
                    }
                    accessors.push(accessor);
                } else {
                    bytes.clear();
                    let mut next = moved.iter().peekable();
                    for i in 0..n as u32 {
                        let v = match next.peek() {
                            Some((j, v)) if *j == i => {
                                let v = *v;
                                next.next();
                                v
                            }
                            _ => [0.0; 3],
                        };
                        for x in v {
                            bytes.extend_from_slice(&x.to_le_bytes());
                        }
                    }
                    let view = push_view(&mut bin, &mut views, &bytes, Some(34962));
                    accessors.push(json!({"bufferView": view, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi}));
                }
                targets.push(json!({"POSITION": accessors.len() - 1}));
            }
            let names: Vec<&str> = object.morph_targets.iter().map(|t| t.name).collect();
            primitive["targets"] = json!(targets);
            primitive["extras"] = json!({"targetNames": names});
            gltf_mesh["weights"] = json!(vec![0.0; names.len()]);
            gltf_mesh["extras"] = json!({"targetNames": names});
        }
        gltf_mesh["primitives"] = json!([primitive]);
        meshes.push(gltf_mesh);
        nodes.push(json!({"mesh": meshes.len() - 1, "name": object.name}));
    }
    let mut roots: Vec<usize> = (0..nodes.len()).collect();
    let mut animations = Vec::new();
    if let Some(a) = animation {
        roots.clear();
        for k in 0..nodes.len() {
            let parent_origin = a.parents[k].map(&origin_of).unwrap_or(glam::DVec3::ZERO);
            let t = (origin_of(k) - parent_origin) * 0.01;
            if t != glam::DVec3::ZERO {
                nodes[k]["translation"] = json!([t.x as f32, t.y as f32, t.z as f32]);
            }
            match a.parents[k] {
                Some(p) => {
                    let children = nodes[p]
                        .as_object_mut()
                        .expect("node object")
                        .entry("children")
                        .or_insert_with(|| json!([]));
                    children.as_array_mut().expect("array").push(json!(k));
                }
                None => roots.push(k),
            }
        }
        animations.push(pack_animation(a, &mut bin, &mut views, &mut accessors));
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "caricature3d"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
    });
    if !textures.is_empty() {
        doc["textures"] = json!(textures);
        doc["images"] = json!(images);
        doc["samplers"] =
            json!([{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 33071}]);
    }
    if !animations.is_empty() {
        doc["animations"] = json!(animations);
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

/// Checks `animation` against `objects`: one origin and parent per object,
/// parents first, strictly increasing finite times, and per channel one
/// value (per target) per keyframe.
fn check_animation(objects: &[ExportObject], a: &ExportAnimation) -> Result<(), ExportError> {
    let bad = |what: String| Err(ExportError::Animation(what));
    if a.origins_cm.len() != objects.len() || a.parents.len() != objects.len() {
        return bad(format!(
            "{} origins and {} parents for {} objects",
            a.origins_cm.len(),
            a.parents.len(),
            objects.len()
        ));
    }
    if let Some(k) = (0..objects.len()).find(|&k| a.parents[k].is_some_and(|p| p >= k)) {
        return bad(format!("object {k}'s parent does not come before it"));
    }
    if a.times_s.is_empty() {
        return bad("no keyframes".into());
    }
    if a.times_s.iter().any(|t| !t.is_finite()) || a.times_s.windows(2).any(|w| w[1] <= w[0]) {
        return bad("keyframe times are not finite and strictly increasing".into());
    }
    let frames = a.times_s.len();
    for c in &a.channels {
        let Some(object) = objects.get(c.object) else {
            return bad(format!("a channel names object {}", c.object));
        };
        match &c.values {
            ChannelValues::Weights(w) => {
                let targets = object.morph_targets.len();
                if targets == 0 || w.len() != frames * targets {
                    return bad(format!(
                        "{}: {} weights for {frames} keyframes of {targets} targets",
                        object.name,
                        w.len()
                    ));
                }
            }
            ChannelValues::Rotation(r) => {
                if r.len() != frames {
                    return bad(format!(
                        "{}: {} rotations for {frames} keyframes",
                        object.name,
                        r.len()
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The animation's JSON: one shared input accessor (the times), one output
/// accessor and sampler per channel.
fn pack_animation(
    a: &ExportAnimation,
    bin: &mut Vec<u8>,
    views: &mut Vec<serde_json::Value>,
    accessors: &mut Vec<serde_json::Value>,
) -> serde_json::Value {
    let mut bytes: Vec<u8> = a.times_s.iter().flat_map(|t| t.to_le_bytes()).collect();
    let view = push_view(bin, views, &bytes, None);
    let (first, last) = (a.times_s[0], a.times_s[a.times_s.len() - 1]);
    accessors.push(json!({"bufferView": view, "componentType": 5126, "count": a.times_s.len(), "type": "SCALAR", "min": [first], "max": [last]}));
    let input = accessors.len() - 1;
    let (mut samplers, mut channels) = (Vec::new(), Vec::new());
    for c in &a.channels {
        bytes.clear();
        let (path, count, kind) = match &c.values {
            ChannelValues::Weights(w) => {
                bytes.extend(w.iter().flat_map(|x| x.to_le_bytes()));
                ("weights", w.len(), "SCALAR")
            }
            ChannelValues::Rotation(r) => {
                bytes.extend(r.iter().flatten().flat_map(|x| x.to_le_bytes()));
                ("rotation", r.len(), "VEC4")
            }
        };
        let view = push_view(bin, views, &bytes, None);
        accessors
            .push(json!({"bufferView": view, "componentType": 5126, "count": count, "type": kind}));
        samplers.push(
            json!({"input": input, "output": accessors.len() - 1, "interpolation": "LINEAR"}),
        );
        channels.push(
            json!({"sampler": samplers.len() - 1, "target": {"node": c.object, "path": path}}),
        );
    }
    json!({"name": a.name, "samplers": samplers, "channels": channels})
}

fn stem_of(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "mesh".into())
}

/// Writes a binary glTF (.glb) with everything embedded.
pub fn write_glb(
    objects: &[ExportObject],
    animation: Option<&ExportAnimation>,
    path: &Path,
) -> Result<(), ExportError> {
    let packed = pack(objects, animation, &stem_of(path), true, None)?;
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
pub fn write_gltf(
    objects: &[ExportObject],
    animation: Option<&ExportAnimation>,
    path: &Path,
) -> Result<(), ExportError> {
    let stem = stem_of(path);
    let packed = pack(
        objects,
        animation,
        &stem,
        false,
        Some(format!("{stem}.bin")),
    )?;
    let mut files = FileSet::default();
    files.stage(&sibling(path, "bin"), &packed.bin)?;
    for (name, png) in &packed.png {
        files.stage(&path.with_file_name(name), png)?;
    }
    let text = serde_json::to_vec_pretty(&packed.json).expect("JSON value serialises");
    files.stage(path, &text)?;
    files.commit()
}
