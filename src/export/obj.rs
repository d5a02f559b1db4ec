//! Wavefront OBJ export with vertex normals, and with a texture an MTL file
//! and a PNG beside the OBJ. Vertex k of the file is ICT vertex k.

use std::fmt::Write as _;
use std::path::Path;

use super::{ExportError, ExportMesh, FileSet, encode_png, sibling};
use crate::mesh::vertex_normals;

/// Writes `mesh` as OBJ (and, when textured, `<stem>.mtl` and `<stem>.png`).
pub fn write_obj(mesh: &ExportMesh, path: &Path) -> Result<(), ExportError> {
    let normals = vertex_normals(mesh.positions, mesh.triangles);
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "mesh".into());
    let mut files = FileSet::default();
    let mut text = String::with_capacity(mesh.positions.len() * 80);
    text.push_str("# caricature3d: 3D caricature head (ICT-FaceKit topology; units: cm, +y up)\n");
    if mesh.texture.is_some() {
        let _ = writeln!(text, "mtllib {stem}.mtl");
    }
    for p in mesh.positions {
        let _ = writeln!(text, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z);
    }
    for n in &normals {
        let _ = writeln!(text, "vn {:.6} {:.6} {:.6}", n.x, n.y, n.z);
    }
    if let Some(tex) = &mesh.texture {
        for uv in tex.uv {
            let _ = writeln!(text, "vt {:.6} {:.6}", uv[0], uv[1]);
        }
        text.push_str("usemtl caricature\n");
        for t in mesh.triangles {
            let [a, b, c] = t.map(|i| i + 1);
            let _ = writeln!(text, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}");
        }
        let png = encode_png(tex.image)?;
        let mtl = format!(
            "# caricature3d\nnewmtl caricature\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nillum 1\nmap_Kd {stem}.png\n"
        );
        files.stage(&sibling(path, "png"), &png)?;
        files.stage(&sibling(path, "mtl"), mtl.as_bytes())?;
    } else {
        for t in mesh.triangles {
            let [a, b, c] = t.map(|i| i + 1);
            let _ = writeln!(text, "f {a}//{a} {b}//{b} {c}//{c}");
        }
    }
    files.stage(path, text.as_bytes())?;
    files.commit()
}
