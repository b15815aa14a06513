//! Where an operator straps each sensor, drawn per draw from wide ranges (DESIGN.md's sites,
//! not one template): trunk sensors 6–15 cm from their joint in any direction over the skin,
//! limb sensors anywhere around and along the distal half of the forearm or shin, each turned
//! any way round; a sensor on the hand sits on its back, one on the foot on its instep. The
//! ranges are this simulator's own; the calibration knows none of them.

use crate::formats::bvh_clip::{BvhClip, BvhPose};
use crate::math::Rng;
use crate::sensors::{Mount, Site};
use crate::skeleton::Joint;
use glam::{DQuat, DVec3};

/// How straps are placed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Placement {
    /// Anywhere the ranges above allow (the default).
    Wide,
    /// At a conventional spot (sacrum, sternum, back of the head, back of the distal forearm,
    /// front of the distal shin) moved `d` metres over the skin in a random direction: for
    /// sweeping error against strap displacement.
    Displaced(f64),
}

/// One sensor's strap: rigid with a BVH joint's frame.
#[derive(Clone, Debug)]
pub struct Strap {
    pub bvh_joint: usize,
    /// The sensor's place and orientation in that joint's frame.
    pub offset: DVec3,
    pub rotation: DQuat,
    /// For a limb strap: the segment's long axis (proximal → distal) in the joint's frame,
    /// and the proximal joint's place in it; a distal-forearm strap turns about it with
    /// pronation.
    pub axis: Option<(DVec3, DVec3)>,
}

/// A uniformly random orientation (Shoemake): a strap can put a sensor any way round.
pub fn random_rotation(rng: &mut Rng) -> DQuat {
    let (u1, u2, u3) = (
        rng.uniform(),
        rng.uniform() * std::f64::consts::TAU,
        rng.uniform() * std::f64::consts::TAU,
    );
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    DQuat::from_xyzw(a * u2.sin(), a * u2.cos(), b * u3.sin(), b * u3.cos()).normalize()
}

fn unit_at(azimuth: f64, elevation: f64) -> DVec3 {
    DVec3::new(
        elevation.cos() * azimuth.sin(),
        elevation.sin(),
        elevation.cos() * azimuth.cos(),
    )
}

/// The segment a site's sensor rides in the standing pose: proximal and distal joint.
fn limb_joints(site: Site) -> Option<(Joint, Joint)> {
    Some(match site {
        Site::LeftWrist => (Joint::LeftElbow, Joint::LeftWrist),
        Site::RightWrist => (Joint::RightElbow, Joint::RightWrist),
        Site::LeftAnkle => (Joint::LeftKnee, Joint::LeftAnkle),
        Site::RightAnkle => (Joint::RightKnee, Joint::RightAnkle),
        _ => return None,
    })
}

/// Draws the strap of `site` on the actor standing in `standing` (BVH world, metres, facing
/// +Z, left +X, Y up).
pub fn draw(
    clip: &BvhClip,
    standing: &BvhPose,
    site: Site,
    mount: Mount,
    placement: Placement,
    rng: &mut Rng,
) -> Strap {
    let at = |j: Joint| standing.joint(&clip.map, j).expect("mapped joint");
    let seg = clip.map.get(site.segment(mount)).expect("mapped segment");
    let frame_rot = standing.rot[seg.rotation];
    let frame_pos = standing.pos[seg.rotation];
    let (place, axis) = match limb_joints(site) {
        None => (
            torso_place(at(site.near_joint()), site, placement, rng),
            None,
        ),
        // Rigid on the hand or foot: no pronation to follow.
        Some((prox, dist)) if mount == Mount::Distal => {
            (hand_or_foot_place(at(prox), at(dist), site, rng), None)
        }
        Some((prox, dist)) => {
            let (a, b) = (at(prox), at(dist));
            (limb_place(a, b, site, placement, rng), Some((a, b)))
        }
    };
    let inv = frame_rot.inverse();
    Strap {
        bvh_joint: seg.rotation,
        offset: inv * (place - frame_pos),
        rotation: (inv * random_rotation(rng)).normalize(),
        axis: axis.map(|(a, b)| ((inv * (b - a)).normalize(), inv * (a - frame_pos))),
    }
}

fn torso_place(joint: DVec3, site: Site, placement: Placement, rng: &mut Rng) -> DVec3 {
    let deg = f64::to_radians;
    match placement {
        Placement::Wide => {
            let (elevation, distance) = match site {
                Site::Hip => (rng.range(deg(-20.0), deg(25.0)), rng.range(0.06, 0.15)),
                Site::Chest => (rng.range(deg(-20.0), deg(30.0)), rng.range(0.06, 0.14)),
                _ => (rng.range(deg(15.0), deg(80.0)), rng.range(0.08, 0.15)),
            };
            let azimuth = rng.range(0.0, std::f64::consts::TAU);
            joint + unit_at(azimuth, elevation) * distance
        }
        Placement::Displaced(d) => {
            let nominal = match site {
                Site::Hip => DVec3::new(0.0, -0.02, -0.12),
                Site::Chest => DVec3::new(0.0, 0.02, 0.11),
                _ => DVec3::new(0.0, 0.06, -0.10),
            };
            // Over the skin: along the sphere about the joint by an arc of d.
            let r = nominal.length();
            let radial = nominal / r;
            let tangent =
                crate::math::perpendicular(rng.gauss_vec(1.0), radial).normalize_or(DVec3::X);
            let angle = d / r;
            joint + (radial * angle.cos() + tangent * angle.sin()) * r
        }
    }
}

/// On the back of the hand (3–7 cm past the wrist, within 60° of the side away from the
/// body: hands hang palm in) or on the instep (3–9 cm in front of the ankle joint, up to 3 cm
/// below it), the sensor's centre 1–3 cm out from the bones.
fn hand_or_foot_place(prox: DVec3, dist: DVec3, site: Site, rng: &mut Rng) -> DVec3 {
    let lateral = if site.is_left() { DVec3::X } else { -DVec3::X };
    if site.is_arm() {
        let u = (dist - prox).normalize();
        let out = crate::math::perpendicular(lateral, u).normalize();
        let around = DQuat::from_axis_angle(u, rng.range(-60f64, 60.0).to_radians());
        dist + u * rng.range(0.03, 0.07) + around * out * rng.range(0.015, 0.03)
    } else {
        dist + DVec3::new(0.0, rng.range(-0.03, 0.0), rng.range(0.03, 0.09))
            + lateral * rng.range(-0.02, 0.02)
    }
}

fn limb_place(prox: DVec3, dist: DVec3, site: Site, placement: Placement, rng: &mut Rng) -> DVec3 {
    let arm = matches!(site, Site::LeftWrist | Site::RightWrist);
    let lateral = if site.is_left() { DVec3::X } else { -DVec3::X };
    let along = dist - prox;
    let u = along.normalize();
    let front = crate::math::perpendicular(DVec3::Z, u).normalize();
    let side = u.cross(front);
    // Girth tapers from the proximal end to the distal one; the sensor's centre sits about
    // 8 mm out from the skin.
    let (r_prox, r_dist) = if arm {
        (rng.range(0.035, 0.045), rng.range(0.022, 0.030))
    } else {
        (rng.range(0.045, 0.060), rng.range(0.028, 0.036))
    };
    let radius = |f: f64| r_prox + (r_dist - r_prox) * f + 0.008;
    let (f, around) = match placement {
        Placement::Wide => (rng.range(0.5, 0.92), rng.range(0.0, std::f64::consts::TAU)),
        Placement::Displaced(d) => {
            let (f0, dir0) = if arm {
                (0.85, lateral)
            } else {
                (0.75, DVec3::Z)
            };
            let a0 = dir0.dot(side).atan2(dir0.dot(front));
            let psi = rng.range(0.0, std::f64::consts::TAU);
            let f = (f0 + d * psi.cos() / along.length()).clamp(0.3, 0.98);
            (f, a0 + d * psi.sin() / radius(f0))
        }
    };
    prox + along * f + (front * around.cos() + side * around.sin()) * radius(f)
}
