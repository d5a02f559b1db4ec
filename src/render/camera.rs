//! An orbit camera around a target point, in model units (cm, +y up, the face
//! looking along +z). Pure math (glam only).

use glam::{Mat4, Vec3};

/// Named views.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewPreset {
    Front,
    /// From the face's right (the viewer's left), 90 degrees.
    Side,
    /// 45 degrees to the face's right.
    ThreeQuarter,
}

/// Looks at `target_in_world` from `distance_cm` away, turned by `yaw_rad`
/// about +y (0: looking from +z at the face) and tilted by `pitch_rad`
/// (positive: from above).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    pub target_in_world: Vec3,
    pub yaw_rad: f32,
    pub pitch_rad: f32,
    pub distance_cm: f32,
    pub vertical_fov_rad: f32,
}

impl OrbitCamera {
    /// Frames a bounding sphere from the front.
    pub fn framing(centre_in_world: Vec3, radius_cm: f32) -> Self {
        let vertical_fov_rad = 30f32.to_radians();
        let radius_cm = radius_cm.max(1e-3);
        Self {
            target_in_world: centre_in_world,
            yaw_rad: 0.0,
            pitch_rad: 0.0,
            distance_cm: radius_cm / (0.5 * vertical_fov_rad).sin() * 1.05,
            vertical_fov_rad,
        }
    }

    /// Frames the points from the front (centre of the bounding box, radius
    /// the largest distance from it).
    pub fn framing_points(points_in_world: &[Vec3]) -> Self {
        if points_in_world.is_empty() {
            return Self::framing(Vec3::ZERO, 10.0);
        }
        let (lo, hi) = points_in_world.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let centre = 0.5 * (lo + hi);
        let radius = points_in_world
            .iter()
            .map(|p| p.distance(centre))
            .fold(0.0, f32::max);
        Self::framing(centre, radius)
    }

    pub fn set_view(&mut self, view: ViewPreset) {
        self.pitch_rad = 0.0;
        self.yaw_rad = match view {
            ViewPreset::Front => 0.0,
            ViewPreset::Side => -std::f32::consts::FRAC_PI_2,
            ViewPreset::ThreeQuarter => -std::f32::consts::FRAC_PI_4,
        };
    }

    /// The camera position.
    pub fn eye_in_world(&self) -> Vec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        self.target_in_world + self.distance_cm * Vec3::new(sy * cp, sp, cy * cp)
    }

    pub fn view_from_world(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye_in_world(), self.target_in_world, Vec3::Y)
    }

    /// Perspective with wgpu's depth range [0, 1].
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let near = (self.distance_cm * 0.05).max(0.01);
        let far = self.distance_cm * 20.0 + 100.0;
        glam::camera::rh::proj::directx::perspective(
            self.vertical_fov_rad,
            aspect.max(1e-3),
            near,
            far,
        ) * self.view_from_world()
    }

    /// Turns by a drag of `(dx_px, dy_px)` pixels.
    pub fn orbit(&mut self, dx_px: f32, dy_px: f32) {
        self.yaw_rad -= dx_px * 0.01;
        let limit = 89f32.to_radians();
        self.pitch_rad = (self.pitch_rad + dy_px * 0.01).clamp(-limit, limit);
    }

    /// Moves the target in the view plane by a drag of `(dx_px, dy_px)` in a
    /// view `height_px` tall, so that the point under the cursor follows it.
    pub fn pan(&mut self, dx_px: f32, dy_px: f32, height_px: f32) {
        let cm_per_px =
            2.0 * self.distance_cm * (0.5 * self.vertical_fov_rad).tan() / height_px.max(1.0);
        let view = self.view_from_world();
        let right = Vec3::new(view.x_axis.x, view.y_axis.x, view.z_axis.x);
        let up = Vec3::new(view.x_axis.y, view.y_axis.y, view.z_axis.y);
        self.target_in_world += (-dx_px * right + dy_px * up) * cm_per_px;
    }

    /// Zooms by `steps` wheel steps (positive: closer).
    pub fn zoom(&mut self, steps: f32) {
        self.distance_cm = (self.distance_cm * (-0.1 * steps).exp()).clamp(1.0, 10_000.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn front_view_projects_the_target_to_the_centre_and_up_stays_up() {
        let camera = OrbitCamera::framing(Vec3::new(1.0, 2.0, 3.0), 10.0);
        let m = camera.clip_from_world(1.0);
        let c = m * Vec3::new(1.0, 2.0, 3.0).extend(1.0);
        assert!((c.x / c.w).abs() < 1e-5 && (c.y / c.w).abs() < 1e-5);
        assert!(c.z / c.w > 0.0 && c.z / c.w < 1.0);
        let above = m * Vec3::new(1.0, 7.0, 3.0).extend(1.0);
        assert!(above.y / above.w > 0.1);
    }

    #[test]
    fn side_view_looks_from_minus_x() {
        let mut camera = OrbitCamera::framing(Vec3::ZERO, 10.0);
        camera.set_view(ViewPreset::Side);
        let eye = camera.eye_in_world();
        assert!(eye.x < -1.0 && eye.z.abs() < 1e-3, "{eye}");
    }
}
