//! A recording as glTF keyframes: times, per-target weights and the head's
//! and eyes' rotations.
//!
//! **Axes.** The export's frame is the fit's world frame, as glTF wants it:
//! +Y up, +Z out of the face towards the viewer, +X the subject's left
//! (right-handed). ARKit's face anchor uses the same axes, so a recording's
//! angles are read as right-handed rotations about them:
//! yaw about +Y (positive turns the face towards the subject's left),
//! pitch about +X (positive tips the face down),
//! roll about +Z (positive tilts the top of the head towards the subject's
//! right shoulder), composed as `R = R_y(yaw) R_x(pitch) R_z(roll)` (roll
//! first, yaw last). Eye angles are the same, relative to the head (an eye
//! node is a child of the head node): positive yaw turns the gaze towards
//! +X, positive pitch turns it down. Live Link Face does not document its
//! signs; a take whose head turns the wrong way needs its columns negated.

use glam::{DQuat, EulerRot};

use super::Recording;

/// The rotation of `[yaw, pitch, roll]` (radians), `R_y(yaw) R_x(pitch)
/// R_z(roll)`, as a glTF quaternion `[x, y, z, w]`.
pub fn ypr_rotation(ypr_rad: [f32; 3]) -> [f32; 4] {
    let [yaw, pitch, roll] = ypr_rad.map(f64::from);
    let q = DQuat::from_euler(EulerRot::YXZ, yaw, pitch, roll).normalize();
    [q.x as f32, q.y as f32, q.z as f32, q.w as f32]
}

/// The keyframes of a recording: one per row, except that rows sharing a
/// time (as written, in f32 seconds) collapse into the last of them, since
/// glTF keyframe times must strictly increase.
#[derive(Clone, Debug, PartialEq)]
pub struct Keyframes {
    /// Strictly increasing, the first 0 (s).
    pub times_s: Vec<f32>,
    /// The recording's row behind each keyframe.
    pub rows: Vec<usize>,
}

impl Keyframes {
    pub fn of(recording: &Recording) -> Self {
        let mut times_s: Vec<f32> = Vec::with_capacity(recording.times_s.len());
        let mut rows: Vec<usize> = Vec::with_capacity(recording.times_s.len());
        for (row, &t) in recording.times_s.iter().enumerate() {
            if times_s.last() == Some(&t) {
                *rows.last_mut().expect("a row per time") = row;
            } else {
                times_s.push(t);
                rows.push(row);
            }
        }
        Self { times_s, rows }
    }

    /// Rows that collapsed into a later one with the same time.
    pub fn merged_rows(&self, recording: &Recording) -> usize {
        recording.times_s.len() - self.rows.len()
    }

    /// Per keyframe, the weights of `names` (the object's targets, in its
    /// order; [`Recording::column_of`] maps ARKit and ICT names, others get
    /// 0); `zero` names are keyed 0 throughout. Row-major: keyframes x names.
    pub fn weights(&self, recording: &Recording, names: &[&str], zero: &[&str]) -> Vec<f32> {
        let width = recording.target_names.len();
        let columns: Vec<Option<usize>> = names
            .iter()
            .map(|n| {
                if zero.contains(n) {
                    None
                } else {
                    recording.column_of(n)
                }
            })
            .collect();
        let mut out = Vec::with_capacity(self.rows.len() * names.len());
        for &row in &self.rows {
            out.extend(
                columns
                    .iter()
                    .map(|c| c.map_or(0.0, |c| recording.weights[row * width + c])),
            );
        }
        out
    }

    /// Per keyframe, the rotation of the angles `ypr` (one per recording row).
    pub fn rotations(&self, ypr: &[[f32; 3]]) -> Vec<[f32; 4]> {
        self.rows
            .iter()
            .map(|&row| ypr_rotation(ypr[row]))
            .collect()
    }
}

/// The rotation (a unit quaternion `[x, y, z, w]`) that the exported
/// animation's LINEAR sampler gives at `t_s` for the angles `ypr` (one per
/// recording row): the spherical interpolation between the keyframes
/// around `t_s` (glTF's rule for rotations), clamped to the recording.
pub fn rotation_at(recording: &Recording, ypr: &[[f32; 3]], t_s: f32) -> [f32; 4] {
    let (i, j, f) = recording.bracket(t_s);
    let (Some(&a), Some(&b)) = (ypr.get(i), ypr.get(j)) else {
        return [0.0, 0.0, 0.0, 1.0];
    };
    let (a, b) = (
        glam::Quat::from_array(ypr_rotation(a)),
        glam::Quat::from_array(ypr_rotation(b)),
    );
    a.slerp(b, f).normalize().to_array()
}

/// Whether target `name` is an eyeLook target (ARKit's `eyeLookUpLeft` or
/// ICT's `eyeLookUp_L`): where a recording has the eyes' angles, they turn
/// the eyeballs and these targets are keyed 0 on the eyeballs.
pub fn is_eye_look(name: &str) -> bool {
    crate::expressions::eye_look_rotation(name).is_some()
        || name
            .strip_suffix("Left")
            .map(|b| format!("{b}_L"))
            .or_else(|| name.strip_suffix("Right").map(|b| format!("{b}_R")))
            .is_some_and(|ict| crate::expressions::eye_look_rotation(&ict).is_some())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expressions::parse_recording;
    use glam::DVec3;

    fn turn(ypr: [f32; 3], v: DVec3) -> DVec3 {
        let [x, y, z, w] = ypr_rotation(ypr).map(f64::from);
        DQuat::from_xyzw(x, y, z, w) * v
    }

    #[test]
    fn angles_turn_as_documented() {
        let a = 0.3f32;
        // Yaw: the face (+z) towards the subject's left (+x).
        let f = turn([a, 0.0, 0.0], DVec3::Z);
        assert!(f.x > 0.29 && f.y.abs() < 1e-6);
        // Pitch: the face down (-y).
        let f = turn([0.0, a, 0.0], DVec3::Z);
        assert!(f.y < -0.29 && f.x.abs() < 1e-6);
        // Roll: the top (+y) towards the subject's right (-x).
        let f = turn([0.0, 0.0, a], DVec3::Y);
        assert!(f.x < -0.29 && f.z.abs() < 1e-6);
        // Roll first, yaw last: the head's up axis after pitch then yaw.
        let (y, p) = (0.4f64, 0.2f64);
        let up = turn([y as f32, p as f32, 0.0], DVec3::Y);
        let expected = DQuat::from_rotation_y(y) * (DQuat::from_rotation_x(p) * DVec3::Y);
        assert!((up - expected).length() < 1e-6);
    }

    #[test]
    fn rotations_between_keyframes_are_the_samplers_slerp() {
        let r = parse_recording(
            "time,jawOpen,HeadYaw,HeadPitch,HeadRoll\n0,0,0,0,0\n0,0,0.9,0,0\n1,0,0.4,0,0\n2,0,0.8,0,0\n",
            30.0,
        )
        .unwrap();
        let ypr = r.head_ypr_rad.clone().unwrap();
        let yaw_at = |t: f32| {
            let q = glam::Quat::from_array(rotation_at(&r, &ypr, t));
            let (yaw, pitch, roll) = q.to_euler(glam::EulerRot::YXZ);
            assert!(pitch.abs() < 1e-5 && roll.abs() < 1e-5);
            yaw
        };
        // Rows sharing a time: the last of them, as the keyframes keep it.
        assert!((yaw_at(0.0) - 0.9).abs() < 1e-5);
        assert!((yaw_at(0.5) - 0.65).abs() < 1e-5);
        assert!((yaw_at(1.0) - 0.4).abs() < 1e-5);
        assert!((yaw_at(1.25) - 0.5).abs() < 1e-5);
        // Clamped to the recording.
        assert!((yaw_at(9.0) - 0.8).abs() < 1e-5);
        assert!(is_eye_look("eyeLookOutLeft") && is_eye_look("eyeLookUp_R"));
        assert!(!is_eye_look("eyeBlinkLeft") && !is_eye_look("jawOpen"));
    }

    #[test]
    fn equal_times_collapse_into_the_last_row() {
        let r = parse_recording(
            "time,jawOpen,eyeBlinkLeft\n0,0.1,0\n0,0.2,0\n1,0.3,1\n",
            30.0,
        )
        .unwrap();
        let k = Keyframes::of(&r);
        assert_eq!(k.times_s, [0.0, 1.0]);
        assert_eq!(k.rows, [1, 2]);
        assert_eq!(k.merged_rows(&r), 1);
        assert_eq!(
            k.weights(&r, &["eyeBlinkLeft", "jawOpen", "mouthClose"], &[]),
            [0.0, 0.2, 0.0, 1.0, 0.3, 0.0]
        );
        assert_eq!(
            k.weights(&r, &["eyeBlink_L", "jawOpen"], &["jawOpen"]),
            [0.0, 0.0, 1.0, 0.0]
        );
    }
}
