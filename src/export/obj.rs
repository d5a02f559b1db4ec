//! Wavefront OBJ export with vertex normals, and with textures an MTL file
//! and a PNG per textured object beside the OBJ. Objects are written in
//! order; within the first, file vertex k is ICT vertex k.

use std::fmt::Write as _;
use std::path::Path;

use super::{ExportError, ExportObject, FileSet, encode_png, sibling, texture_file_name};
use crate::mesh::vertex_normals;

/// Writes `objects` as one OBJ, `<stem>.mtl` and the textures' PNGs.
pub fn write_obj(objects: &[ExportObject], path: &Path) -> Result<(), ExportError> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "mesh".into());
    let mut files = FileSet::default();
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
        for p in mesh.positions {
            let _ = writeln!(text, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z);
        }
        for n in &normals {
            let _ = writeln!(text, "vn {:.6} {:.6} {:.6}", n.x, n.y, n.z);
        }
        let [r, g, b] = object.base_colour_srgb.map(|c| c as f64 / 255.0);
        let _ = write!(
            mtl,
            "newmtl {}\nKa 1 1 1\nKd {r:.4} {g:.4} {b:.4}\nKs 0 0 0\nillum 1\n",
            object.material_name
        );
        if let Some(tex) = &mesh.texture {
            for uv in tex.uv {
                let _ = writeln!(text, "vt {:.6} {:.6}", uv[0], uv[1]);
            }
            let _ = writeln!(text, "usemtl {}", object.material_name);
            for t in mesh.triangles {
                let [a, b, c] = t.map(|i| i as usize + v_base + 1);
                let [ta, tb, tc] = t.map(|i| i as usize + vt_base + 1);
                let _ = writeln!(text, "f {a}/{ta}/{a} {b}/{tb}/{b} {c}/{tc}/{c}");
            }
            let name = texture_file_name(&stem, index, object.name);
            let _ = writeln!(mtl, "map_Kd {name}");
            let png = encode_png(tex.image)?;
            files.stage(&path.with_file_name(&name), &png)?;
            vt_base += tex.uv.len();
        } else {
            if with_mtl {
                let _ = writeln!(text, "usemtl {}", object.material_name);
            }
            for t in mesh.triangles {
                let [a, b, c] = t.map(|i| i as usize + v_base + 1);
                let _ = writeln!(text, "f {a}//{a} {b}//{b} {c}//{c}");
            }
        }
        v_base += mesh.positions.len();
    }
    if with_mtl {
        files.stage(&sibling(path, "mtl"), mtl.as_bytes())?;
    }
    files.stage(path, text.as_bytes())?;
    files.commit()
}
