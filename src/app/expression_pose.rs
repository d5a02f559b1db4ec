//! The expression preview: the fit's morph targets ([`ExpressionTargets`],
//! computed once per finished fit on the solver thread) applied to the
//! objects the viewport shows by a weighted sum of their deltas, ready for
//! upload (positions, normals, the objects' own texture coordinates).
//!
//! A pose of weights `w_k` moves each vertex `i` of an object to
//! `p_i + sum_k w_k d_k,i`, with `p` the shown object (the export's head at
//! the current exaggeration k and the parts placed on it) and `d_k` target
//! k's deltas for that head: exactly the mesh a glTF viewer shows for the
//! exported file with those morph weights. Targets computed for another
//! head (the previous fit, or the previous k while the new ones are being
//! computed) are applied to the shown one as they are, on every object whose
//! name and vertex count match.

use glam::{Quat, Vec3};

use super::solver_worker::ViewObject;
use crate::expressions::animation::rotation_at;
use crate::expressions::{ExpressionTargets, Recording};
use crate::parts::PartKind;
use crate::pipeline::FACE_OBJECT;
use crate::render::RenderMesh;

/// One object's deltas, per target.
#[derive(Clone, Debug)]
struct PoseObject {
    name: String,
    vertex_count: usize,
    /// Per target (indices of [`PoseTargets::names`]): its deltas (cm, +y
    /// up), None where the target does not move this object.
    deltas: Vec<Option<Vec<[f32; 3]>>>,
}

/// Morph targets in the form a pose sums quickly (single precision).
#[derive(Clone, Debug)]
pub struct PoseTargets {
    /// Target names (ARKit's by default), in the targets' order.
    pub names: Vec<String>,
    objects: Vec<PoseObject>,
}

fn to_f32(deltas: &[glam::DVec3]) -> Vec<[f32; 3]> {
    deltas.iter().map(|d| d.as_vec3().to_array()).collect()
}

impl PoseTargets {
    /// `targets` in single precision, by object name (the head is
    /// [`FACE_OBJECT`], the parts their [`crate::parts::PartKind::name`]).
    pub fn new(targets: &ExpressionTargets) -> Self {
        let count = targets.names.len();
        let mut objects = vec![PoseObject {
            name: FACE_OBJECT.to_string(),
            vertex_count: targets.head.first().map_or(0, Vec::len),
            deltas: targets.head.iter().map(|d| Some(to_f32(d))).collect(),
        }];
        for part in &targets.parts {
            let mut deltas = vec![None; count];
            for (&k, d) in part.targets.iter().zip(&part.deltas) {
                if k < count {
                    deltas[k] = Some(to_f32(d));
                }
            }
            objects.push(PoseObject {
                name: part.kind.name().to_string(),
                vertex_count: part.deltas.first().map_or(0, Vec::len),
                deltas,
            });
        }
        Self {
            names: targets.names.clone(),
            objects,
        }
    }

    /// `objects` posed with `weights` (one per name; missing ones are 0)
    /// and the landmark markers on the posed face (`landmark_vertices`
    /// index the face, the first object). Objects no non-zero weight moves
    /// are returned as they are.
    pub fn pose(
        &self,
        objects: &[ViewObject],
        weights: &[f32],
        landmark_vertices: &[u32],
    ) -> (Vec<ViewObject>, Vec<[f32; 3]>) {
        self.pose_with_eyeballs(objects, weights, None, landmark_vertices)
    }

    /// [`Self::pose`], the eyeballs posed with `eyeball_weights` where
    /// given (a recording's eye angles turn them instead of their eyeLook
    /// targets, as the export keys those 0 on the eyeballs).
    pub fn pose_with_eyeballs(
        &self,
        objects: &[ViewObject],
        weights: &[f32],
        eyeball_weights: Option<&[f32]>,
        landmark_vertices: &[u32],
    ) -> (Vec<ViewObject>, Vec<[f32; 3]>) {
        let posed: Vec<ViewObject> = objects
            .iter()
            .map(|o| match eyeball_weights {
                Some(w) if eyeball_side(&o.name).is_some() => self.pose_one(o, w),
                _ => self.pose_one(o, weights),
            })
            .collect();
        let markers = match posed.first() {
            Some(face) => landmark_vertices
                .iter()
                .filter_map(|&v| face.mesh.positions_in_world.get(v as usize).copied())
                .collect(),
            None => Vec::new(),
        };
        (posed, markers)
    }

    fn pose_one(&self, object: &ViewObject, weights: &[f32]) -> ViewObject {
        let n = object.mesh.vertex_count();
        let Some(targets) = self
            .objects
            .iter()
            .find(|p| p.name == object.name && p.vertex_count == n)
        else {
            return object.clone();
        };
        let active: Vec<(f32, &Vec<[f32; 3]>)> = weights
            .iter()
            .zip(&targets.deltas)
            .filter_map(|(&w, d)| match d {
                Some(d) if w != 0.0 && d.len() == n => Some((w, d)),
                _ => None,
            })
            .collect();
        if active.is_empty() {
            return object.clone();
        }
        let mut positions = object.mesh.positions_in_world.clone();
        for (w, deltas) in active {
            for (p, d) in positions.iter_mut().zip(deltas) {
                p[0] += w * d[0];
                p[1] += w * d[1];
                p[2] += w * d[2];
            }
        }
        let normals = vertex_normals_f32(&positions, &object.triangles);
        ViewObject {
            name: object.name.clone(),
            mesh: RenderMesh {
                positions_in_world: positions,
                normals_in_world: normals,
                uv: object.mesh.uv.clone(),
            },
            triangles: object.triangles.clone(),
            texture: object.texture.clone(),
            seams: object.seams.clone(),
        }
    }
}

/// 0 for the left eyeball, 1 for the right, by object name.
fn eyeball_side(name: &str) -> Option<usize> {
    [PartKind::EyeLeft, PartKind::EyeRight]
        .iter()
        .position(|k| k.name() == name)
}

/// A recording's turns at one time, as the exported animation's nodes turn
/// (`pipeline::write::recording_animation`): the head about the centre of
/// its bounding box, each eyeball about its own centre, relative to the
/// head (a child node), each as a unit quaternion in the world frame's
/// axes ([`crate::expressions::animation::ypr_rotation`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turns {
    pub head: Option<Quat>,
    /// [left, right].
    pub eyes: [Option<Quat>; 2],
}

impl Turns {
    /// The turns of `recording` at `t_s` (the export's LINEAR sampling);
    /// `None` when it has no angles.
    pub fn at(recording: &Recording, t_s: f32) -> Option<Self> {
        let at = |ypr: &Option<Vec<[f32; 3]>>| {
            ypr.as_ref()
                .map(|ypr| Quat::from_array(rotation_at(recording, ypr, t_s)))
        };
        let turns = Self {
            head: at(&recording.head_ypr_rad),
            eyes: [
                at(&recording.eye_left_ypr_rad),
                at(&recording.eye_right_ypr_rad),
            ],
        };
        (turns.head.is_some() || turns.turns_eyes()).then_some(turns)
    }

    /// Whether the eyes' angles turn the eyeballs.
    pub fn turns_eyes(&self) -> bool {
        self.eyes.iter().any(Option::is_some)
    }

    /// Turns `posed` (and the face's landmark `markers`) as the export's
    /// nodes do: each eyeball about its centre on `neutral` (the shown
    /// objects before any pose), then every object about the centre of
    /// `neutral`'s head bounding box. Positions and normals both turn.
    pub fn apply(
        &self,
        posed: &mut [ViewObject],
        neutral: &[ViewObject],
        markers: &mut [[f32; 3]],
    ) {
        let Some(head) = neutral.first() else {
            return;
        };
        let in_cm = |o: &ViewObject| -> Vec<glam::DVec3> {
            o.mesh
                .positions_in_world
                .iter()
                .map(|p| Vec3::from(*p).as_dvec3())
                .collect()
        };
        let pivot = crate::mesh::bounding_box_centre(&in_cm(head)).as_vec3();
        for object in posed.iter_mut() {
            let eye = eyeball_side(&object.name).and_then(|side| {
                let q = self.eyes[side]?;
                let neutral = neutral.iter().find(|o| o.name == object.name)?;
                let centre =
                    crate::parts::eyeball_centre(&in_cm(neutral), &neutral.triangles).as_vec3();
                Some((q, centre))
            });
            if let Some((q, centre)) = eye {
                turn(&mut object.mesh, q, centre);
            }
            if let Some(q) = self.head {
                turn(&mut object.mesh, q, pivot);
            }
        }
        if let Some(q) = self.head {
            for m in markers.iter_mut() {
                *m = (pivot + q * (Vec3::from(*m) - pivot)).to_array();
            }
        }
    }
}

/// `mesh` turned by `q` about `centre` (positions and normals).
fn turn(mesh: &mut RenderMesh, q: Quat, centre: Vec3) {
    for p in &mut mesh.positions_in_world {
        *p = (centre + q * (Vec3::from(*p) - centre)).to_array();
    }
    for n in &mut mesh.normals_in_world {
        *n = (q * Vec3::from(*n)).to_array();
    }
}

/// Area-weighted unit vertex normals (as [`crate::mesh::vertex_normals`],
/// in single precision).
pub fn vertex_normals_f32(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| {
            positions
                .get(i as usize)
                .map_or(Vec3::ZERO, |p| Vec3::from_array(*p))
        });
        let n = (b - a).cross(c - a);
        for &i in t {
            if let Some(m) = normals.get_mut(i as usize) {
                *m += n;
            }
        }
    }
    normals
        .into_iter()
        .map(|n| n.normalize_or_zero().to_array())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expressions::PartTargets;
    use crate::parts::PartKind;
    use glam::DVec3;
    use std::sync::Arc;

    fn object(name: &str, positions: Vec<[f32; 3]>, triangles: Vec<[u32; 3]>) -> ViewObject {
        let n = positions.len();
        ViewObject {
            name: name.into(),
            mesh: RenderMesh {
                normals_in_world: vertex_normals_f32(&positions, &triangles),
                positions_in_world: positions,
                uv: vec![[0.5, 0.5]; n],
            },
            triangles: Arc::new(triangles),
            texture: None,
            seams: None,
        }
    }

    #[test]
    fn a_pose_is_the_weighted_sum_of_the_deltas_and_zero_weights_keep_the_mesh() {
        let tri = vec![[0, 1, 2]];
        let face = object(
            FACE_OBJECT,
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            tri.clone(),
        );
        let teeth = object(
            "teeth",
            vec![[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]],
            tri,
        );
        let targets = ExpressionTargets {
            names: vec!["jawOpen".into(), "eyeBlinkLeft".into()],
            head: vec![
                vec![DVec3::new(0.0, -1.0, 0.0); 3],
                vec![DVec3::new(0.0, 0.0, 2.0); 3],
            ],
            parts: vec![PartTargets {
                kind: PartKind::Teeth,
                targets: vec![0],
                deltas: vec![vec![DVec3::new(0.0, -0.5, 0.0); 3]],
            }],
        };
        let pose = PoseTargets::new(&targets);
        let objects = vec![face.clone(), teeth.clone()];
        let (posed, markers) = pose.pose(&objects, &[0.5, 0.25], &[1]);
        assert_eq!(posed[0].mesh.positions_in_world[1], [1.0, -0.5, 0.5]);
        assert_eq!(posed[1].mesh.positions_in_world[0], [0.0, -0.25, 1.0]);
        assert_eq!(markers, vec![[1.0, -0.5, 0.5]]);
        // The blink does not move the teeth; zero weights keep every mesh.
        let (posed, _) = pose.pose(&objects, &[0.0, 1.0], &[]);
        assert_eq!(posed[1].mesh, teeth.mesh);
        let (posed, _) = pose.pose(&objects, &[0.0, 0.0], &[]);
        assert_eq!(posed[0].mesh, face.mesh);
        // Normals follow the moved triangle.
        let (posed, _) = pose.pose(&objects, &[0.0, 1.0], &[]);
        let n = Vec3::from_array(posed[0].mesh.normals_in_world[0]);
        assert!((n.length() - 1.0).abs() < 1e-6 && n.z > 0.0);
        // An object with another vertex count is left alone.
        let other = object(FACE_OBJECT, vec![[0.0; 3]; 4], vec![[0, 1, 2]]);
        let (posed, _) = pose.pose(std::slice::from_ref(&other), &[1.0, 1.0], &[]);
        assert_eq!(posed[0].mesh, other.mesh);
    }
}
