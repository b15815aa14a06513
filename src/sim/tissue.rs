//! Soft tissue: a strapped sensor is not rigid with the bone. Bone-pin studies (Leardini et
//! al. 2005, Peters et al. 2010) find skin moving against bone by up to about a centimetre,
//! following the joint angles rather than at random; a distal-forearm strap also turns partly
//! with pronation, and the chest's skin rises with each breath. Each site's artefact here is a
//! fixed random mix of the joint angles near it, drawn per draw.

use crate::formats::bvh_clip::{BvhClip, BvhPose};
use crate::math::{Rng, angle_deg};
use crate::sensors::{SITE_COUNT, Site};
use crate::skeleton::Joint;
use glam::{DQuat, DVec3};

/// Joint angles the artefacts follow (radians, relative to the ideal standing posture).
#[derive(Clone, Copy, Debug, Default)]
pub struct Angles {
    hip_flex: [f64; 2],
    knee_flex: [f64; 2],
    elbow_flex: [f64; 2],
    arm_raise: [f64; 2],
    neck_flex: f64,
    /// The hand's twist against the forearm about its long axis.
    pronation: [f64; 2],
}

const LEFT_RIGHT: [(Joint, Joint, Joint, Joint, Joint, Joint); 2] = [
    (
        Joint::LeftHip,
        Joint::LeftKnee,
        Joint::LeftAnkle,
        Joint::LeftShoulder,
        Joint::LeftElbow,
        Joint::LeftWrist,
    ),
    (
        Joint::RightHip,
        Joint::RightKnee,
        Joint::RightAnkle,
        Joint::RightShoulder,
        Joint::RightElbow,
        Joint::RightWrist,
    ),
];

fn twist_about(q: DQuat, axis: DVec3) -> f64 {
    let v = DVec3::new(q.x, q.y, q.z);
    let a = 2.0 * v.dot(axis).atan2(q.w);
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

impl Angles {
    /// The angles of a pose, absolute.
    fn of(clip: &BvhClip, pose: &BvhPose) -> Angles {
        let at = |j: Joint| pose.joint(&clip.map, j).expect("mapped joint");
        let rad = |a: DVec3, b: DVec3| angle_deg(a, b).to_radians();
        let trunk = at(Joint::Chest) - at(Joint::Pelvis);
        let mut a = Angles {
            neck_flex: rad(at(Joint::Head) - at(Joint::Neck), trunk),
            ..Angles::default()
        };
        for (k, (hip, knee, ankle, sh, el, wr)) in LEFT_RIGHT.into_iter().enumerate() {
            a.hip_flex[k] = rad(at(knee) - at(hip), -trunk);
            a.knee_flex[k] = std::f64::consts::PI - rad(at(hip) - at(knee), at(ankle) - at(knee));
            a.arm_raise[k] = rad(at(el) - at(sh), -trunk);
            a.elbow_flex[k] = std::f64::consts::PI - rad(at(sh) - at(el), at(wr) - at(el));
            let (fore, hand) = (clip.map.get(el).unwrap(), clip.map.get(wr).unwrap());
            let rf = pose.rot[fore.rotation];
            let rel = rf.inverse() * pose.rot[hand.rotation];
            let axis = (rf.inverse() * (at(wr) - at(el))).normalize_or(DVec3::Y);
            a.pronation[k] = twist_about(rel, axis);
        }
        a
    }

    fn minus(self, rest: &Angles) -> Angles {
        let d2 = |a: [f64; 2], b: [f64; 2]| [a[0] - b[0], a[1] - b[1]];
        Angles {
            hip_flex: d2(self.hip_flex, rest.hip_flex),
            knee_flex: d2(self.knee_flex, rest.knee_flex),
            elbow_flex: d2(self.elbow_flex, rest.elbow_flex),
            arm_raise: d2(self.arm_raise, rest.arm_raise),
            neck_flex: self.neck_flex - rest.neck_flex,
            pronation: d2(self.pronation, rest.pronation),
        }
    }
}

/// One site's artefact: a displacement (m per rad) and a turn (rad per rad) per angle it
/// follows, in the strap's joint frame.
#[derive(Clone, Debug, Default)]
struct SiteArtefact {
    shift: Vec<DVec3>,
    turn: Vec<DVec3>,
    /// Fraction of pronation a forearm strap turns with.
    pronation_gain: f64,
}

#[derive(Clone, Debug)]
pub struct Tissue {
    rest: Angles,
    sites: [SiteArtefact; SITE_COUNT],
    /// The chest's skin displacement at full breath (m, joint frame).
    breath: DVec3,
}

fn draw_site(
    rng: &mut Rng,
    n: usize,
    cm_per_rad: (f64, f64),
    deg_per_rad: (f64, f64),
) -> SiteArtefact {
    let dir = |rng: &mut Rng, lo: f64, hi: f64| {
        rng.gauss_vec(1.0).normalize_or(DVec3::X) * rng.range(lo, hi)
    };
    SiteArtefact {
        shift: (0..n)
            .map(|_| dir(rng, cm_per_rad.0 * 0.01, cm_per_rad.1 * 0.01))
            .collect(),
        turn: (0..n)
            .map(|_| dir(rng, deg_per_rad.0.to_radians(), deg_per_rad.1.to_radians()))
            .collect(),
        pronation_gain: 0.0,
    }
}

impl Tissue {
    pub fn draw(clip: &BvhClip, ideal_standing: &BvhPose, rng: &mut Rng) -> Tissue {
        let sites = Site::ALL.map(|site| match site {
            Site::Hip => draw_site(rng, 2, (0.4, 1.0), (1.0, 3.0)),
            Site::Chest => draw_site(rng, 2, (0.2, 0.5), (0.5, 1.5)),
            Site::Head => draw_site(rng, 1, (0.1, 0.3), (0.3, 1.0)),
            Site::LeftWrist | Site::RightWrist => SiteArtefact {
                pronation_gain: rng.range(0.3, 0.6),
                ..draw_site(rng, 1, (0.3, 0.8), (1.0, 2.0))
            },
            Site::LeftAnkle | Site::RightAnkle => draw_site(rng, 1, (0.4, 1.0), (1.0, 3.0)),
        });
        Tissue {
            rest: Angles::of(clip, ideal_standing),
            sites,
            breath: rng.gauss_vec(1.0).normalize_or(DVec3::Z) * rng.range(0.002, 0.004),
        }
    }

    /// The angles a pose's artefacts follow.
    pub fn angles(&self, clip: &BvhClip, pose: &BvhPose) -> Angles {
        Angles::of(clip, pose).minus(&self.rest)
    }

    /// Moves a strapped sensor (place and orientation in its joint's frame) off where the bone
    /// would carry it. `breath` is the breathing phase (−1..1).
    pub fn displace(
        &self,
        site: Site,
        strap: &super::straps::Strap,
        angles: &Angles,
        breath: f64,
    ) -> (DVec3, DQuat) {
        let side = matches!(site, Site::RightWrist | Site::RightAnkle) as usize;
        let follows: Vec<f64> = match site {
            Site::Hip => angles.hip_flex.to_vec(),
            Site::Chest => angles.arm_raise.to_vec(),
            Site::Head => vec![angles.neck_flex],
            Site::LeftWrist | Site::RightWrist => vec![angles.elbow_flex[side]],
            Site::LeftAnkle | Site::RightAnkle => vec![angles.knee_flex[side]],
        };
        let art = &self.sites[site.index()];
        let mut offset = strap.offset;
        let mut turn = DVec3::ZERO;
        for (k, g) in follows.iter().enumerate() {
            offset += art.shift[k] * *g;
            turn += art.turn[k] * *g;
        }
        if site == Site::Chest {
            offset += self.breath * breath;
        }
        let mut rotation = (DQuat::from_scaled_axis(turn) * strap.rotation).normalize();
        if let (Some((axis, origin)), true) = (strap.axis, art.pronation_gain > 0.0) {
            let twist = DQuat::from_axis_angle(axis, art.pronation_gain * angles.pronation[side]);
            offset = origin + twist * (offset - origin);
            rotation = (twist * rotation).normalize();
        }
        (offset, rotation)
    }
}
