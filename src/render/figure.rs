//! The stick figure raster: floor grid, bones (left, right and centre in their own colours),
//! joints, sensor markers, the ghost of the raw sensors, and a joint's path.

use super::camera::Camera;
use crate::skeleton::{JOINT_COUNT, Joint, PerJoint};
use glam::DVec3;
use tiny_skia::{Color, LineCap, Paint, PathBuilder, Pixmap, Stroke, Transform};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FigureColours {
    pub background: [u8; 3],
    pub grid: [u8; 3],
    pub left: [u8; 3],
    pub right: [u8; 3],
    pub centre: [u8; 3],
    pub joint: [u8; 3],
    pub sensor: [u8; 3],
    pub ghost: [u8; 3],
    pub path: [u8; 3],
}

impl Default for FigureColours {
    fn default() -> Self {
        FigureColours {
            background: [16, 18, 24],
            grid: [48, 54, 66],
            left: [90, 170, 255],
            right: [255, 120, 90],
            centre: [220, 220, 220],
            joint: [255, 230, 120],
            sensor: [120, 255, 150],
            ghost: [110, 110, 130],
            path: [200, 120, 255],
        }
    }
}

/// What to draw in one frame.
pub struct Scene<'a> {
    pub joints: &'a PerJoint<DVec3>,
    /// Sensor positions the solved figure implies.
    pub sensors: &'a [DVec3],
    /// The raw sensors as they came from the tracker (world frame).
    pub ghost: &'a [DVec3],
    /// A joint's path over the visible range.
    pub path: &'a [DVec3],
}

fn paint(rgb: [u8; 3], alpha: u8) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(rgb[0], rgb[1], rgb[2], alpha);
    p.anti_alias = true;
    p
}

fn side_of(j: Joint) -> u8 {
    let n = j.name();
    if n.starts_with("left") {
        1
    } else if n.starts_with("right") {
        2
    } else {
        0
    }
}

/// Draws `scene` into `pixmap` (cleared first).
pub fn draw(pixmap: &mut Pixmap, cam: &Camera, scene: &Scene, c: &FigureColours) {
    let (w, h) = (pixmap.width() as f64, pixmap.height() as f64);
    pixmap.fill(Color::from_rgba8(
        c.background[0],
        c.background[1],
        c.background[2],
        255,
    ));
    let px = |p: DVec3| {
        let (x, y, _) = cam.project(p, w, h);
        (x as f32, y as f32)
    };
    let thin = Stroke {
        width: 1.0,
        line_cap: LineCap::Round,
        ..Stroke::default()
    };
    let bone_w = (cam.scale(h) * 0.035).clamp(1.0, 6.0) as f32;
    let bone = Stroke {
        width: bone_w,
        line_cap: LineCap::Round,
        ..Stroke::default()
    };

    // Floor grid: 0.5 m squares around the target (fixed to the floor, so it slides as the
    // camera follows the actor).
    let mut grid = PathBuilder::new();
    let (cx, cz) = (
        (cam.target.x / 0.5).round() * 0.5,
        (cam.target.z / 0.5).round() * 0.5,
    );
    for k in -4..=4 {
        let o = k as f64 * 0.5;
        for (a, b) in [
            (
                DVec3::new(cx + o, 0.0, cz - 2.0),
                DVec3::new(cx + o, 0.0, cz + 2.0),
            ),
            (
                DVec3::new(cx - 2.0, 0.0, cz + o),
                DVec3::new(cx + 2.0, 0.0, cz + o),
            ),
        ] {
            let (a, b) = (px(a), px(b));
            // Seen edge on (front and side views) a grid line is a dot or lies on the floor
            // line: drawn once, not nine times over (which made a heavy bar).
            let edge_on = (a.1 - b.1).abs() < 0.5;
            if edge_on && (k != 0 || (a.0 - b.0).abs() < 0.5) {
                continue;
            }
            grid.move_to(a.0, a.1);
            grid.line_to(b.0, b.1);
        }
    }
    if let Some(path) = grid.finish() {
        pixmap.stroke_path(
            &path,
            &paint(c.grid, 255),
            &thin,
            Transform::identity(),
            None,
        );
    }

    // A joint's path.
    if scene.path.len() > 1 {
        let mut pb = PathBuilder::new();
        let p0 = px(scene.path[0]);
        pb.move_to(p0.0, p0.1);
        for p in &scene.path[1..] {
            let q = px(*p);
            pb.line_to(q.0, q.1);
        }
        if let Some(path) = pb.finish() {
            pixmap.stroke_path(
                &path,
                &paint(c.path, 200),
                &thin,
                Transform::identity(),
                None,
            );
        }
    }

    // Ghost of the raw sensors.
    for g in scene.ghost {
        let (x, y) = px(*g);
        if let Some(path) = PathBuilder::from_circle(x, y, (bone_w * 0.9).max(1.0)) {
            pixmap.fill_path(
                &path,
                &paint(c.ghost, 160),
                tiny_skia::FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    }

    // Bones, far ones first.
    let mut bones: Vec<(f64, Joint)> = Joint::ALL
        .iter()
        .filter(|j| j.parent().is_some())
        .map(|&j| (cam.project(scene.joints[j.index()], w, h).2, j))
        .collect();
    bones.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, j) in bones {
        let p = j.parent().unwrap();
        let (a, b) = (px(scene.joints[p.index()]), px(scene.joints[j.index()]));
        let mut pb = PathBuilder::new();
        pb.move_to(a.0, a.1);
        pb.line_to(b.0 + 0.01, b.1);
        let colour = match side_of(j) {
            1 => c.left,
            2 => c.right,
            _ => c.centre,
        };
        if let Some(path) = pb.finish() {
            pixmap.stroke_path(
                &path,
                &paint(colour, 255),
                &bone,
                Transform::identity(),
                None,
            );
        }
    }
    for j in Joint::ALL {
        let (x, y) = px(scene.joints[j.index()]);
        let r = if j == Joint::Head {
            bone_w * 2.2
        } else {
            bone_w * 0.8
        };
        if let Some(path) = PathBuilder::from_circle(x, y, r.max(0.8)) {
            pixmap.fill_path(
                &path,
                &paint(c.joint, 255),
                tiny_skia::FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    }
    for s in scene.sensors {
        let (x, y) = px(*s);
        let r = (bone_w * 0.9).max(1.0);
        if let Some(rect) = tiny_skia::Rect::from_xywh(x - r, y - r, 2.0 * r, 2.0 * r) {
            pixmap.fill_rect(rect, &paint(c.sensor, 255), Transform::identity(), None);
        }
    }
}

/// The colour of pixel (x, y), straight RGB.
pub fn pixel(pixmap: &Pixmap, x: u32, y: u32) -> [u8; 3] {
    pixmap
        .pixel(x, y)
        .map(|p| {
            let d = p.demultiply();
            [d.red(), d.green(), d.blue()]
        })
        .unwrap_or([0, 0, 0])
}

/// An empty pose (all joints at zero) for callers that have nothing to show.
pub fn empty_joints() -> PerJoint<DVec3> {
    [DVec3::ZERO; JOINT_COUNT]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actor::Actor;

    fn render(w: u32, h: u32, joints: &PerJoint<DVec3>) -> Pixmap {
        let mut pm = Pixmap::new(w, h).unwrap();
        let cam = Camera::default();
        draw(
            &mut pm,
            &cam,
            &Scene {
                joints,
                sensors: &[],
                ghost: &[],
                path: &[],
            },
            &FigureColours::default(),
        );
        pm
    }

    /// Rows with a pixel mostly of `colour` (anti-aliased lines blend at their edges).
    fn lit_rows(pm: &Pixmap, colour: [u8; 3]) -> Vec<u32> {
        let near = |p: [u8; 3]| {
            p.iter()
                .zip(colour)
                .all(|(a, b)| (*a as i32 - b as i32).abs() < 70)
        };
        (0..pm.height())
            .filter(|&y| (0..pm.width()).any(|x| near(pixel(pm, x, y))))
            .collect()
    }

    #[test]
    fn head_is_drawn_above_the_pelvis() {
        let a = Actor::from_height(1.75);
        let pm = render(240, 160, &a.standing);
        let cam = Camera::default();
        let (_, head_y, _) = cam.project(a.joint(Joint::Head), 240.0, 160.0);
        let (_, pelvis_y, _) = cam.project(a.joint(Joint::Pelvis), 240.0, 160.0);
        assert!(head_y < pelvis_y);
        // The joint colour is painted at the head's pixel and the figure spans many rows.
        let c = FigureColours::default();
        let (hx, hy, _) = cam.project(a.joint(Joint::Head), 240.0, 160.0);
        assert_eq!(pixel(&pm, hx as u32, hy as u32), c.joint);
        assert!(lit_rows(&pm, c.centre).len() > 10);
    }

    #[test]
    fn left_arm_lands_on_the_right_half_in_left_colour() {
        let a = Actor::from_height(1.75);
        let pm = render(120, 80, &a.standing);
        let cam = Camera::default();
        let mid = (a.joint(Joint::LeftElbow) + a.joint(Joint::LeftShoulder)) / 2.0;
        let (x, y, _) = cam.project(mid, 120.0, 80.0);
        assert!(x > 60.0);
        assert_eq!(
            pixel(&pm, x.round() as u32, y.round() as u32),
            FigureColours::default().left
        );
    }
}
