//! An orthographic camera onto the world (Y up): front, side, top, or orbiting, with zoom
//! and an optional follow of the root.

use glam::{DQuat, DVec3};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    Front,
    Side,
    Top,
    Orbit,
}

impl View {
    pub fn next(self) -> View {
        match self {
            View::Front => View::Side,
            View::Side => View::Top,
            View::Top => View::Orbit,
            View::Orbit => View::Front,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            View::Front => "front",
            View::Side => "side",
            View::Top => "top",
            View::Orbit => "orbit",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub view: View,
    /// Orbit angle about Y, radians (used by Orbit).
    pub orbit: f64,
    pub zoom: f64,
    /// World point at the centre of the picture (x, z; y is the figure's middle).
    pub target: DVec3,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            view: View::Front,
            orbit: 0.6,
            zoom: 1.0,
            target: DVec3::new(0.0, 0.9, 0.0),
        }
    }
}

impl Camera {
    /// Rotation taking world into camera axes (x right, y up, z toward the viewer).
    fn rotation(&self) -> DQuat {
        let (yaw, pitch) = match self.view {
            // The actor faces +Z: the front view looks at the face, a little from above so
            // the floor grid shows.
            View::Front => (0.0, 0.22),
            View::Side => (-std::f64::consts::FRAC_PI_2, 0.22),
            View::Top => (0.0, std::f64::consts::FRAC_PI_2),
            View::Orbit => (self.orbit, 0.35),
        };
        DQuat::from_rotation_x(pitch) * DQuat::from_rotation_y(yaw)
    }

    /// Projects a world point to pixel coordinates in a `w × h` raster (y down), plus depth.
    pub fn project(&self, p: DVec3, w: f64, h: f64) -> (f64, f64, f64) {
        let c = self.rotation() * (p - self.target);
        // 2.1 m of world fill the height at zoom 1.
        let scale = self.scale(h);
        (w / 2.0 + c.x * scale, h / 2.0 - c.y * scale, c.z)
    }

    /// Pixels per metre at this size.
    pub fn scale(&self, h: f64) -> f64 {
        h / 2.1 * self.zoom
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn front_view_puts_the_actors_left_on_the_right_and_up_up() {
        let cam = Camera::default();
        let (xl, _, _) = cam.project(DVec3::new(0.3, 0.9, 0.0), 100.0, 100.0);
        let (xr, _, _) = cam.project(DVec3::new(-0.3, 0.9, 0.0), 100.0, 100.0);
        assert!(xl > xr, "facing us, the actor's left hand is on our right");
        let (_, y_head, _) = cam.project(DVec3::new(0.0, 1.6, 0.0), 100.0, 100.0);
        let (_, y_foot, _) = cam.project(DVec3::new(0.0, 0.1, 0.0), 100.0, 100.0);
        assert!(y_head < y_foot, "head above feet (pixel y grows down)");
    }
}
