//! Wavefront OBJ export with vertex normals, and with textures an MTL file
//! and a PNG per textured object beside the OBJ. Objects are written in
//! order; within the first, file vertex k is ICT vertex k.

use std::fmt::Write as _;
use std::path::Path;

use super::fixed_decimal::push_fixed6;
use super::{ExportError, ExportObject, FileSet, encode_png, sibling, texture_file_name};
use crate::mesh::vertex_normals;

/// Writes `objects` as one OBJ, `<stem>.mtl` and the textures' PNGs. The
/// PNGs are encoded on a second thread, named "obj-textures", while the text
/// is formatted (itself in two halves per section: `lines`).
pub fn write_obj(objects: &[ExportObject], path: &Path) -> Result<(), ExportError> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "mesh".into());
    let ((text, mtl), pngs) = crate::util::join(
        "obj-textures",
        || obj_and_mtl_text(objects, &stem),
        || {
            objects
                .iter()
                .map(|o| o.mesh.texture.as_ref().map(|t| encode_png(t.image)))
                .collect::<Vec<_>>()
        },
    );
    let mut files = FileSet::default();
    for (index, (object, png)) in objects.iter().zip(pngs).enumerate() {
        if let Some(png) = png {
            let name = texture_file_name(&stem, index, object.name);
            files.stage(&path.with_file_name(&name), &png?)?;
        }
    }
    if let Some(mtl) = mtl {
        files.stage(&sibling(path, "mtl"), mtl.as_bytes())?;
    }
    files.stage(path, text.as_bytes())?;
    files.commit()
}

/// The OBJ's text and, where it has groups or textures, the MTL's.
fn obj_and_mtl_text(objects: &[ExportObject], stem: &str) -> (String, Option<String>) {
    let total: usize = objects.iter().map(|o| o.mesh.positions.len()).sum();
    let mut text = String::with_capacity(total * 80);
    text.push_str("# caricature3d: 3D caricature head (ICT-FaceKit topology; units: cm, +y up)\n");
    let grouped = objects.len() > 1;
    let with_mtl = grouped || objects.iter().any(|o| o.mesh.texture.is_some());
    if with_mtl {
        let _ = writeln!(text, "mtllib {stem}.mtl");
    }
    let mut mtl = String::from("# caricature3d\n");
    let (mut v_base, mut vt_base) = (0usize, 0usize);
    for (index, object) in objects.iter().enumerate() {
        let mesh = &object.mesh;
        if grouped {
            let _ = writeln!(text, "o {}\ng {}", object.name, object.name);
        }
        let normals = vertex_normals(mesh.positions, mesh.triangles);
        text.push_str(&lines(mesh.positions.len(), |k, out| {
            push_floats(out, "v", &mesh.positions[k].to_array());
        }));
        text.push_str(&lines(normals.len(), |k, out| {
            push_floats(out, "vn", &normals[k].to_array());
        }));
        let [r, g, b] = object.base_colour_srgb.map(|c| c as f64 / 255.0);
        let _ = write!(
            mtl,
            "newmtl {}\nKa 1 1 1\nKd {r:.4} {g:.4} {b:.4}\nKs 0 0 0\nillum 1\n",
            object.material_name
        );
        if let Some(tex) = &mesh.texture {
            text.push_str(&lines(tex.uv.uv.len(), |k, out| {
                push_floats(out, "vt", &tex.uv.uv[k].map(f64::from));
            }));
            let _ = writeln!(text, "usemtl {}", object.material_name);
            text.push_str(&lines(mesh.triangles.len(), |k, out| {
                let [a, b, c] = mesh.triangles[k].map(|i| i as usize + v_base + 1);
                let [ta, tb, tc] = tex.uv.triangles[k].map(|i| i as usize + vt_base + 1);
                let _ = writeln!(out, "f {a}/{ta}/{a} {b}/{tb}/{b} {c}/{tc}/{c}");
            }));
            let _ = writeln!(
                mtl,
                "map_Kd {}",
                texture_file_name(stem, index, object.name)
            );
            vt_base += tex.uv.uv.len();
        } else {
            if with_mtl {
                let _ = writeln!(text, "usemtl {}", object.material_name);
            }
            text.push_str(&lines(mesh.triangles.len(), |k, out| {
                let [a, b, c] = mesh.triangles[k].map(|i| i as usize + v_base + 1);
                let _ = writeln!(out, "f {a}//{a} {b}//{b} {c}//{c}");
            }));
        }
        v_base += mesh.positions.len();
    }
    (text, with_mtl.then_some(mtl))
}

/// `"{tag} {:.6} {:.6} ...\n"` of `values` ([`push_fixed6`]: the same
/// text as `write!`'s, several times faster).
fn push_floats(out: &mut String, tag: &str, values: &[f64]) {
    out.push_str(tag);
    for &v in values {
        out.push(' ');
        push_fixed6(out, v);
    }
    out.push('\n');
}

/// `line(k, out)` for `k` in `0..count`, in order: the two halves formatted
/// on two threads ([`crate::util::map_parts`]; float formatting was most of
/// the writer's time), then joined.
fn lines(count: usize, line: impl Fn(usize, &mut String) + Sync) -> String {
    let halves = vec![0..count / 2, count / 2..count];
    crate::util::map_parts(halves, |range| {
        let mut out = String::with_capacity(range.len() * 40);
        for k in range {
            line(k, &mut out);
        }
        out
    })
    .concat()
}
