//! Minimal Wavefront OBJ reading that keeps the file's vertex numbering.
//!
//! tobj renumbers vertices per material group in order of first use, which
//! would break "vertex k of every mesh is ICT vertex k"; ICT's files are plain
//! `v`/`vt`/`f` lines, so a direct reader keeps the numbering exactly.

use glam::DVec3;

use super::FaceModelError;

/// Positions (OBJ `v` lines, in order) and polygons (OBJ `f` lines, 0-based
/// position indices, in order) of one OBJ file, with the texture coordinates
/// (OBJ `vt` lines, u right, v up) and each polygon corner's `vt` index
/// (`None` where the corner names none).
#[derive(Debug, Clone)]
pub struct ObjGeometry {
    pub positions: Vec<DVec3>,
    pub polygons: Vec<Vec<u32>>,
    pub texcoords: Vec<[f64; 2]>,
    pub polygon_texcoords: Vec<Vec<Option<u32>>>,
}

/// Parses the bytes of an OBJ file (UTF-8 text); `name` is used in errors
/// only. The entry point of the OBJ fuzz target.
pub fn parse_obj_bytes(bytes: &[u8], name: &str) -> Result<ObjGeometry, FaceModelError> {
    let text = std::str::from_utf8(bytes).map_err(|_| FaceModelError::Corrupt {
        path: name.into(),
        what: "UTF-8 text".into(),
    })?;
    parse_obj(text, name)
}

/// Parses OBJ text. `name` is used in errors only.
pub fn parse_obj(text: &str, name: &str) -> Result<ObjGeometry, FaceModelError> {
    let mut positions = Vec::new();
    let mut polygons = Vec::new();
    let mut texcoords = Vec::new();
    let mut polygon_texcoords = Vec::new();
    for (line_no, line) in text.lines().enumerate() {
        let bad = |what: &str| FaceModelError::BadObj {
            file: name.to_string(),
            line: line_no + 1,
            what: what.to_string(),
        };
        let mut parts = line.split_ascii_whitespace();
        match parts.next() {
            Some("v") => {
                let mut xyz = [0.0f64; 3];
                for c in &mut xyz {
                    *c = parts
                        .next()
                        .and_then(|s| s.parse::<f64>().ok())
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| bad("a vertex needs three finite numbers"))?;
                }
                positions.push(DVec3::from_array(xyz));
            }
            Some("vt") => {
                let mut uv = [0.0f64; 2];
                for c in &mut uv {
                    *c = parts
                        .next()
                        .and_then(|s| s.parse::<f64>().ok())
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| bad("a texture coordinate needs two finite numbers"))?;
                }
                texcoords.push(uv);
            }
            Some("f") => {
                let mut poly = Vec::with_capacity(4);
                let mut corner_uvs = Vec::with_capacity(4);
                for tok in parts {
                    let mut fields = tok.split('/');
                    let idx = fields.next().unwrap_or("");
                    let uv = fields
                        .next()
                        .and_then(|t| t.parse::<i64>().ok())
                        .and_then(|i| {
                            let r = if i > 0 {
                                i - 1
                            } else {
                                texcoords.len() as i64 + i
                            };
                            (r >= 0 && r < texcoords.len() as i64).then_some(r as u32)
                        });
                    corner_uvs.push(uv);
                    let i: i64 = idx
                        .parse()
                        .map_err(|_| bad("a face index is not a number"))?;
                    let resolved = if i > 0 {
                        i - 1
                    } else if i < 0 {
                        positions.len() as i64 + i
                    } else {
                        -1
                    };
                    if resolved < 0 || resolved >= positions.len() as i64 {
                        return Err(bad("a face index points past the vertices defined so far"));
                    }
                    poly.push(resolved as u32);
                }
                if poly.len() < 3 {
                    return Err(bad("a face needs at least three vertices"));
                }
                polygons.push(poly);
                polygon_texcoords.push(corner_uvs);
            }
            _ => {}
        }
    }
    if positions.is_empty() {
        return Err(FaceModelError::BadObj {
            file: name.to_string(),
            line: 0,
            what: "no vertices".into(),
        });
    }
    Ok(ObjGeometry {
        positions,
        polygons,
        texcoords,
        polygon_texcoords,
    })
}
