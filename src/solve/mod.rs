//! The per-frame solver: world sensor poses → a pose of the canonical skeleton.
//!
//! Root translation and rotation from the hip sensor (paper §3.2.1); spine aimed at the chest
//! sensor's chest, neck at the head sensor's head; arms and legs by the two-bone IK of
//! `ik.rs`. A wrist (ankle) sensor rides the forearm (shin), so its orientation gives that
//! segment's direction and, with the segment length, the elbow (knee): that is the plane hint
//! of eq (4) (for that hint alone, a hand sensor's frame is taken for the forearm's at a
//! straight wrist, and a foot sensor's frame gives the knee's hinge axis), and the
//! shoulder is re-placed at upper-arm length from that elbow near its chest-rigid place (the
//! clavicle moves). The limb's bend is the angle between the upper segment (root to that
//! elbow) and the sensor's segment, which stays well conditioned where the root-to-wrist
//! distance does not (a limb near straight); with a hand or foot sensor, which sees neither
//! segment, the bend is the root-to-end distance's. Everything allocated once; a frame costs
//! a few dozen quaternion products.

pub mod ik;
pub mod plane;

use crate::calibrate::Calibration;
use crate::math::{perpendicular, rotation_arc, unit_arc};
use crate::sensors::{Mount, SITE_COUNT, Site};
use crate::skeleton::{JOINT_COUNT, Joint, PerJoint, Pose, Skeleton};
use glam::{DQuat, DVec3};
use ik::{TwoBone, perpendicular_direction};
use plane::{Limb, LimbPlane, PlaneMode};

/// A sensor's pose in the world frame.
pub type SensorPose = (DVec3, DQuat);

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameFlags {
    /// Limbs whose target was out of reach (in `Limb::ALL` order).
    pub clamped: [bool; 4],
}

struct LimbConsts {
    limb: Limb,
    site: Site,
    root_parent: Joint,
    root: Joint,
    middle: Joint,
    end: Joint,
    ik: TwoBone,
    /// Length from the root's parent (clavicle, pelvis) to the root.
    root_len: f64,
    /// Direction the middle joint moves when the limb bends, rest frame.
    rest_bend: DVec3,
    /// Each segment's hinge frame at rest (bone direction, bend across it, their cross
    /// product) as a rotation from the axes: a solved segment's rotation is its solved frame
    /// times this one's inverse.
    rest_upper: DQuat,
    rest_lower: DQuat,
    /// 1 / the lower segment's length.
    lower_len_inv: f64,
    /// 1 / the bend's offset from the root-to-end line below which the sensor's own rest
    /// bend is blended in (5 % of the upper segment).
    blend_len_inv: f64,
    /// The middle joint's hinge axis at rest (the lower segment's direction × the bend):
    /// what a foot sensor's frame says of the knee.
    rest_hinge: DVec3,
    /// 1 / the root's length from its parent (the clavicle's).
    root_len_inv: f64,
}

/// The rotation from the axes to the frame of a bone `dir` with `bend` across it.
fn hinge_frame(dir: DVec3, bend: DVec3) -> DQuat {
    let u = dir.try_normalize().unwrap_or(DVec3::NEG_Y);
    let v = perpendicular(bend, u)
        .try_normalize()
        .unwrap_or_else(|| u.any_orthonormal_vector());
    DQuat::from_rotation_axes(u, v, u.cross(v))
}

pub struct Solver {
    pub skeleton: Skeleton,
    mounts_inv: [DQuat; SITE_COUNT],
    mount_offsets: [DVec3; SITE_COUNT],
    mounts: [Mount; SITE_COUNT],
    limbs: [LimbConsts; 4],
    pub planes: [LimbPlane; 4],
    previous_bend: [Option<DVec3>; 4],
    device_rotation: DQuat,
    device_translation: DVec3,
}

/// The smallest rotation that aims `rest_dir` (rotated by `base`) at `target_dir`, applied
/// on top of `base`.
fn aim(base: DQuat, rest_dir: DVec3, target_dir: DVec3) -> DQuat {
    // A product of unit quaternions stays unit to rounding: no renormalising on the hot path.
    rotation_arc(base * rest_dir, target_dir) * base
}

/// The rotation halfway between two: slerp at ½ is exactly the normalised sum (same hemisphere).
fn halfway(a: DQuat, b: DQuat) -> DQuat {
    (a + crate::math::same_hemisphere(b, a)).normalize()
}

/// The prior against the pelvis turning on its sensor toward the hips the knees ask for, as
/// Tikhonov's λ = (σ of a hip's distance from its knee / σ of the turn)², m²: a centimetre
/// (each knee from a shin sensor's calibration) against about 6°. A knee says only how far its
/// hip is along the thigh, and with the legs straight only a pitch about the hips' few
/// centimetres in front of the pelvis joint moves both hips along their thighs: thighs a
/// centimetre off in length asked for a pitch of 10–20°. Fitted exactly (hip to hip, then the
/// pair's midpoint), a standing-only solve's pelvis sat at its 12° limit on two frames in
/// three. A side-to-side tilt, which moves one hip up its thigh and the other down, is what
/// the knees see best; the prior keeps half of it.
const PELVIS_TURN_PRIOR: f64 = 0.01;

/// How far a clavicle turns from its chest-rigid place: half a radian (29°), about as far as
/// a real shoulder girdle retracts, protracts or rises (the arm's own sensor decides the rest),
/// as its cosine and sine (this runs twice a frame). At a whole radian an elbow a few
/// centimetres off, swinging fast, dragged the shoulder with it: dance-short's right shoulder
/// stepped 8 cm in one frame at 30 Hz where the truth's stepped 2.3. Measured (`bench
/// accuracy`, 4 draws, ideal / FOB / real world): 1 rad 0.62 / 0.78 / 2.26 cm, real-world
/// worst pop 5.6 cm; 0.7 rad the same; 0.5 rad and 0.35 rad the same cm, worst pop 5.2 (05_06's
/// ankle; dance-short's shoulder 5.6 → 3.7).
const CLAVICLE_LIMIT_COS: f64 = 0.877_582_561_890_372_8;
const CLAVICLE_LIMIT_SIN: f64 = 0.479_425_538_604_203;

/// How much of the way toward upper-arm length from the forearm sensor's elbow a shoulder goes
/// over its clavicle's sphere. That elbow is itself a centimetre or two off (where it sits in
/// the forearm sensor's frame is calibrated), and a shoulder taken all the way carries that
/// error into the trunk; the chest-rigid place is the other estimate, and the two are weighed.
/// Measured (`bench accuracy`, 4 draws, ideal / FOB / real world): all the way 0.61 / 0.77 /
/// 2.26 cm; 0.9 0.61 / 0.77 / 2.25; 0.75 0.61 / 0.76 / 2.24; 0.6 0.62 / 0.77 / 2.24; half 0.62 /
/// 0.77 / 2.24. At 0.75, 10 draws: real-world shoulders 2.03 → 1.97 cm, jitter 0.95 → 0.93.
const CLAVICLE_SHARE: f64 = 0.75;

/// One shoulder's question: where it goes on the clavicle's sphere (centre `parent`, radius
/// `r`) from its chest-rigid place `rigid`, slid over the sphere toward upper-arm length `l1`
/// from the sensor's elbow `elbow`, within the clavicle's limit of where it started. A few steps of
/// "move along the line to the elbow, back onto the sphere": every step is smooth in its
/// inputs, so the shoulder never jumps (the nearest point of the spheres' circle of
/// intersection does, when the arm points along the clavicle and the rigid place sits on
/// that circle's axis).
///
/// Every step stays in the plane of the clavicle's rest direction and the elbow (both moves
/// are along lines in it), so the steps run on two coordinates in that plane, and the move
/// toward the elbow is folded into the direction back onto the sphere: `p + (e − p)(d − l1)/d`
/// seen from the centre points along `l1·p + (d − l1)·e`. That leaves two square roots and a
/// division a step, on a chain of dependent operations (this runs eight times a frame and
/// was a quarter of the solve in three dimensions).
#[derive(Clone, Copy)]
struct Clavicle {
    parent: DVec3,
    r: f64,
    rigid: DVec3,
    elbow: DVec3,
    l1: f64,
}

/// Both shoulders at once (see [`Clavicle`]): the two chains of steps interleave,
/// so the processor works on one while the other waits for its square root.
fn shoulders_on_clavicles(q: [Clavicle; 2]) -> [DVec3; 2] {
    // The plane of each: the rest direction e1, the elbow at (wx, wy ≥ 0) in it.
    let mut e1 = [DVec3::ZERO; 2];
    let mut e2 = [DVec3::ZERO; 2];
    let (mut wx, mut wy) = ([0.0; 2], [0.0; 2]);
    let mut done = [false; 2];
    for i in 0..2 {
        let Some(rest) = (q[i].rigid - q[i].parent).try_normalize() else {
            done[i] = true;
            continue;
        };
        let w = q[i].elbow - q[i].parent;
        e1[i] = rest;
        wx[i] = w.dot(rest);
        let across = w - rest * wx[i];
        wy[i] = across.length();
        // The elbow on the clavicle's line: every step stays on it.
        e2[i] = if wy[i] > 0.0 {
            across / wy[i]
        } else {
            DVec3::ZERO
        };
    }
    let (mut ux, mut uy) = ([q[0].r, q[1].r], [0.0; 2]);
    for _ in 0..4 {
        for i in 0..2 {
            let (r, l1) = (q[i].r, q[i].l1);
            let (dx, dy) = (wx[i] - ux[i], wy[i] - uy[i]);
            let d = (dx * dx + dy * dy).sqrt();
            // At the elbow: the steps stop there.
            done[i] |= d < 1e-9;
            if done[i] {
                continue;
            }
            let (vx, vy) = (l1 * ux[i] + (d - l1) * wx[i], l1 * uy[i] + (d - l1) * wy[i]);
            let n = (vx * vx + vy * vy).sqrt();
            (ux[i], uy[i]) = if !(n > 0.0 && n.is_finite()) {
                (r, 0.0)
            } else if vx < CLAVICLE_LIMIT_COS * n {
                // Back to the edge of the cone, on the same meridian.
                let side = if vy > 0.0 {
                    1.0
                } else if vy < 0.0 {
                    -1.0
                } else {
                    0.0
                };
                (r * CLAVICLE_LIMIT_COS, r * side * CLAVICLE_LIMIT_SIN)
            } else {
                let k = r / n;
                (vx * k, vy * k)
            };
        }
    }
    std::array::from_fn(|i| {
        if e1[i] == DVec3::ZERO {
            q[i].rigid
        } else {
            q[i].parent + e1[i] * ux[i] + e2[i] * uy[i]
        }
    })
}

/// The pole-vector heuristic's direction for a limb's middle joint (world): elbows back, a
/// little out and down, knees forward and a little out, turned with the limb's parent.
fn pole_direction(limb: Limb, parent_rot: DQuat) -> DVec3 {
    let side = if matches!(limb, Limb::LeftArm | Limb::LeftLeg) {
        1.0
    } else {
        -1.0
    };
    let pole = if limb.is_arm() {
        DVec3::new(0.25 * side, -0.2, -1.0)
    } else {
        DVec3::new(0.15 * side, 0.0, 1.0)
    };
    parent_rot * pole
}

/// How far a limb of `ik`'s lengths is flexed (degrees, 0 straight) to span `reach`.
fn flexion_deg(ik: &TwoBone, reach: f64) -> f64 {
    let (l1, l2) = (ik.l1, ik.l2);
    ((reach * reach - l1 * l1 - l2 * l2) / (2.0 * l1 * l2))
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// Below this flexion (degrees) a hand sensor's elbow side is the pole's; the hand's own hint
/// takes over across `HAND_HINT_RAMP_DEG` above it.
const HAND_HINT_FROM_DEG: f64 = 40.0;
const HAND_HINT_RAMP_DEG: f64 = 40.0;

/// The elbow's bend direction with a sensor on the hand. The hand's frame, taken for the
/// forearm's at a straight wrist, puts the elbow `L2·sin(wrist angle)` off: a wrist bent 30°
/// moves it 12 cm, more than an elbow bent 30° stands off the shoulder-to-wrist line (5 cm), so
/// at small bends it names the wrong side as often as not (CMU 01_01, a walk: 100–200 frames a
/// draw with the right elbow 90–100° off). There the trunk's pole (elbows back) decides, and
/// the hand's hint takes over as the elbow bends far past anything the wrist can fake.
/// Measured (`bench accuracy --scenario "hands and feet" --draws 4 --no-sweeps`, arm flips /
/// elbows cm / mean cm): the hand alone 3 050 / 5.99 / 2.36; the pole alone 5 666 / 7.10 /
/// 2.51; the pole up to 30°, 40°, 50° (each ramped over 40°) 1 944 / 5.16 / 2.24, 2 037 / 4.93
/// / 2.20, 2 117 / 4.90 / 2.20.
fn hand_bend_hint(hand: DVec3, pole: DVec3, flexion_deg: f64) -> DVec3 {
    let w = ((flexion_deg - HAND_HINT_FROM_DEG) / HAND_HINT_RAMP_DEG).clamp(0.0, 1.0);
    hand.normalize_or_zero() * w + pole.normalize_or_zero() * (1.0 - w)
}

impl Solver {
    pub fn new(calib: &Calibration, planes: [LimbPlane; 4]) -> Solver {
        let skeleton = Skeleton::from_standing(&calib.actor.standing);
        let len = |j: Joint| skeleton.bone_length(j);
        let off = |j: Joint| skeleton.offsets[j.index()];
        let limb =
            |limb: Limb, site, root_parent, root, middle, end, max_flex_deg: f64, rest_bend| {
                LimbConsts {
                    limb,
                    site,
                    root_parent,
                    root,
                    middle,
                    end,
                    ik: TwoBone::new(len(middle), len(end), max_flex_deg.to_radians()).prepared(),
                    root_len: len(root),
                    rest_bend,
                    rest_upper: hinge_frame(off(middle), rest_bend),
                    rest_lower: hinge_frame(off(end), rest_bend),
                    lower_len_inv: 1.0 / len(end).max(1e-9),
                    blend_len_inv: 1.0 / (0.05 * len(middle)).max(1e-9),
                    rest_hinge: off(end).normalize_or(DVec3::NEG_Y).cross(rest_bend),
                    root_len_inv: 1.0 / len(root).max(1e-9),
                }
            };
        use Joint::*;
        let limbs = [
            limb(
                Limb::LeftArm,
                Site::LeftWrist,
                LeftClavicle,
                LeftShoulder,
                LeftElbow,
                LeftWrist,
                155.0,
                -DVec3::Z,
            ),
            limb(
                Limb::RightArm,
                Site::RightWrist,
                RightClavicle,
                RightShoulder,
                RightElbow,
                RightWrist,
                155.0,
                -DVec3::Z,
            ),
            limb(
                Limb::LeftLeg,
                Site::LeftAnkle,
                Pelvis,
                LeftHip,
                LeftKnee,
                LeftAnkle,
                160.0,
                DVec3::Z,
            ),
            limb(
                Limb::RightLeg,
                Site::RightAnkle,
                Pelvis,
                RightHip,
                RightKnee,
                RightAnkle,
                160.0,
                DVec3::Z,
            ),
        ];
        Solver {
            skeleton,
            mounts_inv: calib.mounts.map(|m| m.rotation.inverse()),
            mount_offsets: calib.mounts.map(|m| m.offset),
            mounts: Site::ALL.map(|s| calib.sensor_map.mount(s)),
            limbs,
            planes,
            previous_bend: [None; 4],
            device_rotation: calib.device_rotation,
            device_translation: calib.device_translation,
        }
    }

    /// Forget the previous frame (for continuity mode) — call when jumping in time.
    pub fn reset(&mut self) {
        self.previous_bend = [None; 4];
    }

    /// Device-frame sensor pose to world.
    pub fn to_world(&self, p: DVec3, q: DQuat) -> SensorPose {
        (
            self.device_rotation * p + self.device_translation,
            (self.device_rotation * q).normalize(),
        )
    }

    /// The segment a sensor rides: its joint's world position and the segment's rotation.
    fn segment(&self, site: Site, sensor: SensorPose) -> (DVec3, DQuat) {
        let r = sensor.1 * self.mounts_inv[site.index()];
        (sensor.0 - r * self.mount_offsets[site.index()], r)
    }

    /// The pelvis turned a little on its sensor toward the hips the shin sensors' knees ask
    /// for (at thigh length from each knee): the hips move on the pelvis, and a sacrum strap
    /// does not follow every turn. Unchanged unless both leg sensors ride the shins.
    fn pelvis_from_knees(
        &self,
        pelvis: DVec3,
        r_pelvis: DQuat,
        segments: &[(DVec3, DQuat); SITE_COUNT],
    ) -> DQuat {
        // Each knee holds its hip on a sphere of thigh length: to first order the turn ω
        // moves hip a along its thigh u by ω · (a × u), which should be the hip's distance
        // short of thigh length, s. Least squares over both hips with a prior against turning
        // ([`PELVIS_TURN_PRIOR`]): (Σ g gᵀ + λ I) ω = Σ g s, g = a × u, one 3 × 3 solve.
        let mut m = glam::DMat3::from_diagonal(DVec3::splat(PELVIS_TURN_PRIOR));
        let mut rhs = DVec3::ZERO;
        for (k, (site, hip)) in [
            (Site::LeftAnkle, Joint::LeftHip),
            (Site::RightAnkle, Joint::RightHip),
        ]
        .into_iter()
        .enumerate()
        {
            if self.mounts[site.index()] != Mount::Proximal {
                return r_pelvis;
            }
            let (knee_pos, _) = segments[site.index()];
            let a = r_pelvis * self.skeleton.offset(hip);
            let thigh = pelvis + a - knee_pos;
            let distance = thigh.length();
            // A knee on the hip, or not a number: the sensor's pelvis as it is.
            if !(distance >= 1e-9 && distance.is_finite()) {
                return r_pelvis;
            }
            let g = a.cross(thigh / distance);
            let s = self.limbs[2 + k].ik.l1 - distance;
            m += glam::DMat3::from_cols(g * g.x, g * g.y, g * g.z);
            rhs += g * s;
        }
        // λ I plus positive semi-definite: never singular.
        let w = m.inverse() * rhs;
        let c = DQuat::from_xyzw(0.5 * w.x, 0.5 * w.y, 0.5 * w.z, 1.0).normalize();
        // A pelvis does not turn more than this against its own sensor.
        let limit = 12f64.to_radians();
        // Unit times unit stays unit to rounding, and every frame starts from the sensors'.
        crate::math::limit_turn(c, limit) * r_pelvis
    }

    /// Each arm's shoulder and clavicle rotation: the clavicle turned from the chest so
    /// the shoulder lies at upper-arm length from the sensor's elbow, as near its
    /// chest-rigid place as can be, where the plane comes from the sensor on the forearm.
    fn arm_roots(
        &self,
        chest: DVec3,
        r_chest: DQuat,
        segments: &[(DVec3, DQuat); SITE_COUNT],
    ) -> [(DVec3, DQuat); 2] {
        let off = |j: Joint| self.skeleton.offsets[j.index()];
        let query = |k: usize| {
            let c = &self.limbs[k];
            let parent = chest + r_chest * off(c.root_parent);
            Clavicle {
                parent,
                r: c.root_len,
                rigid: parent + r_chest * off(c.root),
                elbow: segments[c.site.index()].0,
                l1: c.ik.l1,
            }
        };
        let queries = [query(0), query(1)];
        let shoulders = shoulders_on_clavicles(queries);
        std::array::from_fn(|k| {
            let (c, q) = (&self.limbs[k], queries[k]);
            let moves = self.planes[k].mode == PlaneMode::Sensor
                && self.mounts[c.site.index()] == Mount::Proximal;
            // Part of the way only, over the clavicle's sphere (see `CLAVICLE_SHARE`).
            let toward = (q.rigid.lerp(shoulders[k], CLAVICLE_SHARE) - q.parent).try_normalize();
            let (true, Some(toward)) = (moves, toward) else {
                return (q.rigid, r_chest);
            };
            let r_clav = unit_arc((q.rigid - q.parent) * c.root_len_inv, toward) * r_chest;
            (q.parent + r_clav * off(c.root), r_clav)
        })
    }

    /// Solves one frame from the seven sensors' world poses (in `Site::ALL` order).
    pub fn solve(&mut self, sensors: &[SensorPose; SITE_COUNT]) -> (Pose, FrameFlags) {
        let sk = &self.skeleton;
        let off = |j: Joint| sk.offsets[j.index()];
        let mut world = [DQuat::IDENTITY; JOINT_COUNT];
        let mut flags = FrameFlags::default();

        // Root from the hip sensor; the pelvis turned (a little) so the hip joints lie at thigh
        // length from the knees the shin sensors give — the hips move on the pelvis, and a
        // sacrum strap does not follow every turn.
        let segments: [(DVec3, DQuat); SITE_COUNT] =
            std::array::from_fn(|i| self.segment(Site::ALL[i], sensors[i]));
        let (pelvis, r_hip_sensor) = segments[Site::Hip.index()];
        let r_pelvis = self.pelvis_from_knees(pelvis, r_hip_sensor, &segments);
        world[Joint::Pelvis.index()] = r_pelvis;

        // Spine: halfway between pelvis and chest in twist, aimed at the chest sensor's chest.
        let (chest_target, r_chest) = segments[Site::Chest.index()];
        let spine = pelvis + r_pelvis * off(Joint::Spine);
        let r_spine = aim(
            halfway(r_pelvis, r_chest),
            off(Joint::Chest),
            chest_target - spine,
        );
        let chest = spine + r_spine * off(Joint::Chest);
        world[Joint::Spine.index()] = r_spine;
        world[Joint::Chest.index()] = r_chest;

        // Neck aimed at the head sensor's head.
        let (head_target, r_head) = segments[Site::Head.index()];
        let neck = chest + r_chest * off(Joint::Neck);
        let r_neck = aim(
            halfway(r_chest, r_head),
            off(Joint::Head),
            head_target - neck,
        );
        world[Joint::Neck.index()] = r_neck;
        world[Joint::Head.index()] = r_head;

        let arms = self.arm_roots(chest, r_chest, &segments);
        for k in 0..4 {
            let c = &self.limbs[k];
            let plane = self.planes[k];
            let (seg_pos, r_seg) = segments[c.site.index()];
            let proximal = self.mounts[c.site.index()] == Mount::Proximal;
            // Where the sensor puts the middle and end joints.
            let lower_bone = r_seg * off(c.end);
            let (middle_s, end_s) = if proximal {
                (Some(seg_pos), seg_pos + lower_bone)
            } else {
                (None, seg_pos)
            };
            let rest_rot = |r: DQuat| r * c.rest_bend;

            // The limb's root: for arms, the clavicle turned (above), for legs the pelvis's.
            let (parent_rot, root) = if c.limb.is_arm() {
                let (root, r_clav) = arms[c.limb.index()];
                world[c.root_parent.index()] = r_clav;
                (r_chest, root)
            } else {
                (r_pelvis, pelvis + r_pelvis * off(c.root))
            };

            // Bend direction by plane mode, then the swivel offset about the base axis.
            let to_end = end_s - root;
            let reach = to_end.length();
            let axis = match reach.recip() {
                r if r.is_finite() && r > 0.0 => to_end * r,
                _ => -DVec3::Y,
            };
            // A hand sensor's frame is the forearm's at a straight wrist, which puts the
            // elbow near enough to say which side it is on (the hand's own rest bend turns
            // with pronation, and crosses the shoulder-to-wrist line in a deep bend).
            let bend_point = middle_s.or(c.limb.is_arm().then(|| end_s - lower_bone));
            // The sensor's bend, and that as a unit vector across the axis where it is one
            // already (most frames: it saves normalising it again).
            let (sensor_bend, sensor_unit) = if let Some(bend_point) = bend_point {
                // Near the straight limb the sensor's own frame decides, blended in smoothly
                // so the plane never jumps.
                let perp = perpendicular(bend_point - root, axis);
                let length = perp.length();
                let w = (length * c.blend_len_inv).clamp(0.0, 1.0);
                if w >= 1.0 {
                    (perp, Some(perp / length))
                } else {
                    let blend = perp.normalize_or_zero() * w
                        + perpendicular(rest_rot(r_seg), axis).normalize_or_zero() * (1.0 - w);
                    (blend, None)
                }
            } else {
                // A foot sensor: the ankle flexes about (nearly) the knee's own hinge axis,
                // so the foot's view of that axis names the knee's side however far the foot
                // is pointed or pulled up (its forward runs down the shin when the toes
                // point, and then says the opposite side); across the base axis it is the
                // bend direction.
                ((r_seg * c.rest_hinge).cross(axis), None)
            };
            // A hand sensor names the elbow's side only once the elbow bends well past what the
            // wrist can: at a small bend the trunk's pole does (see `hand_bend_hint`).
            let hand = !proximal && c.limb.is_arm();
            let sensor_unit = if hand { None } else { sensor_unit };
            let sensor_bend = if hand {
                let pole = perpendicular(pole_direction(c.limb, parent_rot), axis);
                hand_bend_hint(sensor_bend, pole, flexion_deg(&c.ik, reach))
            } else {
                sensor_bend
            };
            let hint = match plane.mode {
                PlaneMode::Sensor => sensor_bend,
                PlaneMode::Pole => pole_direction(c.limb, parent_rot),
                PlaneMode::Continuity => self.previous_bend[k].unwrap_or(sensor_bend),
            };
            let mut bend = match (plane.mode, sensor_unit) {
                (PlaneMode::Sensor, Some(unit)) => unit,
                _ => perpendicular_direction(axis, hint, sensor_bend),
            };
            let swivel = DQuat::from_axis_angle(
                axis,
                (plane.swivel_deg * c.limb.swivel_sign()).to_radians(),
            );
            if plane.swivel_deg != 0.0 {
                bend = swivel * bend;
            }
            // How far the limb bends: where the sensor rides the forearm (shin), from the
            // angle between the upper segment's direction (root to the sensor's elbow) and the
            // sensor's own segment — not from the root-to-wrist distance, which near a
            // straight limb says almost nothing of the bend (a centimetre short reads as 20°:
            // a kick's straight knee came out bent, an elbow flipped side). The wrist (ankle)
            // then lies on the line to the sensor's, at the reach that bend gives.
            // (The sensor's segment, from its elbow to its wrist, is the bone itself.)
            let sol = match middle_s {
                Some(mid) => {
                    let cos_phi = (mid - root)
                        .normalize_or_zero()
                        .dot(lower_bone * c.lower_len_inv);
                    c.ik.solve_flexed(root, axis, bend, cos_phi)
                }
                None => c.ik.solve_in_plane(root, end_s, axis, bend),
            };
            // Continuity follows the plane before its swivel: kept after it, the swivel would
            // be added again every frame and turn the knee round (20° a frame at 120 Hz).
            self.previous_bend[k] = Some(if plane.swivel_deg != 0.0 {
                swivel.inverse() * sol.bend
            } else {
                sol.bend
            });
            // Out of reach: what the sensors asked for, beyond what the skeleton can reach.
            flags.clamped[k] = sol.clamped || reach > c.ik.l1 + c.ik.l2 + 1e-9;

            // Each segment from its hinge frame: the bone along the solved segment, the rest
            // bend direction onto the solved one across it (the lower's turned with the
            // flexion, so a deep bend never turns it half round).
            let from_axes =
                |(dir, across): (DVec3, DVec3)| DQuat::from_rotation_axes(dir, across, sol.normal);
            let r_upper = from_axes(sol.upper) * c.rest_upper.conjugate();
            // Lower segment: the sensor's own frame, turned minimally onto the solved bone.
            let r_lower = if proximal {
                unit_arc(lower_bone * c.lower_len_inv, sol.lower.0) * r_seg
            } else {
                from_axes(sol.lower) * c.rest_lower.conjugate()
            };
            world[c.root.index()] = r_upper;
            world[c.middle.index()] = r_lower;
            // The hand or foot: from its own sensor, else carried by the forearm; a foot with
            // no sensor stays level, turned with the shin.
            world[c.end.index()] = if !proximal {
                r_seg
            } else if c.limb.is_arm() {
                r_lower
            } else {
                let fwd = r_lower * DVec3::Z;
                let level = DVec3::new(fwd.x, 0.0, fwd.z);
                if level.length() > 1e-3 {
                    rotation_arc(DVec3::Z, level)
                } else {
                    r_lower
                }
            };
        }
        world[Joint::LeftToe.index()] = world[Joint::LeftAnkle.index()];
        world[Joint::RightToe.index()] = world[Joint::RightAnkle.index()];
        (Pose::from_world_rotations(pelvis, &world), flags)
    }
}

/// Per-limb counts of a solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveCounts {
    pub frames: usize,
    pub clamped: [usize; 4],
}

/// Frames per piece when a take is solved on several cores: enough that starting a solver
/// costs nothing beside it.
const SOLVE_PIECE: usize = 16_384;

/// Solves every frame of a set of cleaned tracks. Each frame is solved from its own sensors
/// alone unless a limb follows the previous frame's plane (`PlaneMode::Continuity`), so an
/// hour is solved in pieces on every core, each with its own solver; with continuity, in
/// one piece, in order.
pub fn solve_tracks(
    calib: &Calibration,
    tracks: &crate::filter::Tracks,
    planes: [LimbPlane; 4],
) -> (Skeleton, Vec<Pose>, SolveCounts) {
    solve_in_pieces(calib, tracks, planes, SOLVE_PIECE)
}

fn solve_in_pieces(
    calib: &Calibration,
    tracks: &crate::filter::Tracks,
    planes: [LimbPlane; 4],
    piece: usize,
) -> (Skeleton, Vec<Pose>, SolveCounts) {
    let n = tracks.len();
    let skeleton = Solver::new(calib, planes).skeleton;
    let in_order = planes.iter().any(|p| p.mode == PlaneMode::Continuity);
    let piece = if in_order { n.max(1) } else { piece.max(1) };
    // Solved in place, piece by piece: an hour's poses are held once.
    let mut poses = vec![Pose::rest(&skeleton); n];
    let pieces: Vec<(usize, &mut [Pose])> = poses
        .chunks_mut(piece)
        .enumerate()
        .map(|(i, out)| (i * piece, out))
        .collect();
    let clamped = crate::par::map(pieces, 8, |(first, out)| {
        let mut solver = Solver::new(calib, planes);
        let mut clamped = [0usize; 4];
        for (k, slot) in (first..).zip(out.iter_mut()) {
            let sensors: [SensorPose; SITE_COUNT] = std::array::from_fn(|s| {
                let (p, q) = tracks.pose(s, k);
                solver.to_world(p, q)
            });
            let (pose, flags) = solver.solve(&sensors);
            for (c, f) in clamped.iter_mut().zip(flags.clamped) {
                *c += f as usize;
            }
            *slot = pose;
        }
        clamped
    });
    let mut counts = SolveCounts {
        frames: n,
        ..Default::default()
    };
    for part in clamped {
        for (c, k) in counts.clamped.iter_mut().zip(part) {
            *c += k;
        }
    }
    (skeleton, poses, counts)
}

/// World positions of every joint for each pose.
pub fn positions(skeleton: &Skeleton, poses: &[Pose]) -> Vec<PerJoint<DVec3>> {
    poses
        .iter()
        .map(|p| p.forward(skeleton).positions)
        .collect()
}

/// Re-solves raw world sensor poses with plane edits over frame ranges, easing each edit's
/// swivel in and out over a fifth of a second so nothing pops.
pub fn resolve_with_planes(
    calib: &Calibration,
    skeleton: &Skeleton,
    raw: &[[SensorPose; SITE_COUNT]],
    edits: &[plane::PlaneEdit],
    fps: f64,
) -> Vec<Pose> {
    let mut frames = vec![Pose::rest(skeleton); raw.len()];
    let last = raw.len().saturating_sub(1);
    solve_with_planes(
        calib,
        skeleton,
        raw,
        edits,
        fps,
        (0, last),
        &mut |k, pose| frames[k] = pose,
    );
    frames
}

/// The same in place for each limb over its own stretch (`spans`, in `Limb::ALL` order; None:
/// the limb is left as it is): an edit on a stretch of an hour-long take re-solves that limb
/// there. Each stretch is first widened by [`with_continuity`], so what it gives is what the
/// whole clip's solve gives. The trunk does not depend on the planes and is left as it is.
pub fn resolve_limbs(
    calib: &Calibration,
    skeleton: &Skeleton,
    raw: &[[SensorPose; SITE_COUNT]],
    edits: &[plane::PlaneEdit],
    fps: f64,
    frames: &mut [Pose],
    spans: [Option<(usize, usize)>; 4],
) {
    let n = raw.len().min(frames.len());
    let spans: [Option<(usize, usize)>; 4] = std::array::from_fn(|i| {
        spans[i].map(|span| with_continuity(edits, fps, n, span, Limb::ALL[i]))
    });
    let Some(union) = span_of(&spans) else {
        return;
    };
    // One pass over all the stretches: a limb solved from before its own stretch starts is
    // exact again from there, where it follows no frame before it (`with_continuity`).
    solve_with_planes(calib, skeleton, raw, edits, fps, union, &mut |k, pose| {
        for limb in Limb::ALL {
            if spans[limb.index()].is_some_and(|(a, b)| (a..=b).contains(&k)) {
                for j in limb_joints(limb) {
                    frames[k].rotations[j.index()] = pose.rotations[j.index()];
                }
            }
        }
    });
}

/// Solves frames `from..=to` with the plane edits, handing each to `write`. A swivel eases in
/// and out by itself; a change of mode cannot be taken a fraction of the way, so where one
/// eases in the limb is the solve of what lies beneath turned toward the edited one (each of
/// its joints slerped), which means solving those frames once more for each layer beneath
/// (`layers`: the edits under it, each with its own ease). Each layer has its own solver, for
/// its continuity, which picks up the top solver's where its ease starts (until then that
/// layer was the top).
fn solve_with_planes(
    calib: &Calibration,
    skeleton: &Skeleton,
    raw: &[[SensorPose; SITE_COUNT]],
    edits: &[plane::PlaneEdit],
    fps: f64,
    (from, to): (usize, usize),
    write: &mut dyn FnMut(usize, Pose),
) {
    let ramp = (0.2 * fps).max(1.0);
    let new_solver = || {
        let mut s = Solver::new(calib, [LimbPlane::default(); 4]);
        s.skeleton = skeleton.clone();
        s
    };
    // The top layer's solver, then one per layer beneath, with the frame each last solved.
    let mut solvers: Vec<(Solver, Option<usize>)> =
        (0..MAX_LAYERS).map(|_| (new_solver(), None)).collect();
    if raw.is_empty() {
        return;
    }
    let to = to.min(raw.len() - 1);
    for (k, sensors) in raw.iter().enumerate().take(to + 1).skip(from) {
        let stages: [Vec<(LimbPlane, f64)>; 4] = Limb::ALL.map(|l| layers(edits, l, k, ramp));
        let depth = stages.iter().map(Vec::len).max().unwrap_or(1);
        let carried = solvers[0].0.previous_bend;
        // Depth d solves each limb's d-th stage from the top (its lowest, if it has fewer).
        let mut poses: Vec<Pose> = Vec::with_capacity(depth);
        for (d, (solver, last)) in solvers.iter_mut().enumerate().take(depth) {
            if d > 0 && *last != Some(k.wrapping_sub(1)) {
                solver.previous_bend = carried;
            }
            solver.planes = std::array::from_fn(|i| {
                let st = &stages[i];
                st[st.len().saturating_sub(1 + d)].0
            });
            poses.push(solver.solve(sensors).0);
            *last = Some(k);
        }
        // Each limb from its lowest stage up, each eased toward the one above it.
        let mut pose = poses[0];
        for limb in Limb::ALL {
            let st = &stages[limb.index()];
            if st.len() < 2 {
                continue;
            }
            let mut eased = poses[st.len() - 1];
            for (d, &(_, w)) in st.iter().enumerate().skip(1) {
                let mut up = poses[st.len() - 1 - d];
                ease_limb(&mut up, &eased, limb, w);
                eased = up;
            }
            for j in limb_joints(limb) {
                pose.rotations[j.index()] = eased.rotations[j.index()];
            }
        }
        write(k, pose);
    }
}

/// `from..=to` widened so that solving it alone gives `limb` what solving the whole clip
/// gives it: a frame in continuity follows the frame before it, so the stretch starts where
/// the limb is not in continuity (that frame's solve needs nothing before it) and runs on
/// while the frames after it follow it. Solved cold at a continuity frame, a stretch took the
/// sensor's plane there where the whole clip carried the plane in, and a reopened clip
/// (re-solved whole) came back up to a degree off what the session showed and saved.
pub fn with_continuity(
    edits: &[plane::PlaneEdit],
    fps: f64,
    frames: usize,
    (from, to): (usize, usize),
    limb: Limb,
) -> (usize, usize) {
    let ramp = (0.2 * fps).max(1.0);
    let follows = |k: usize| {
        layers(edits, limb, k, ramp)
            .iter()
            .any(|(p, _)| p.mode == PlaneMode::Continuity)
    };
    let last = frames.saturating_sub(1);
    let (mut from, mut to) = (from.min(last), to.min(last));
    while from > 0 && follows(from) {
        from -= 1;
    }
    while to < last && follows(to + 1) {
        to += 1;
    }
    (from, to)
}

/// The most layers of a limb's plane edits solved at one frame (the unedited plane and two
/// changes of mode easing over it; where ramps of more cross, the lowest are taken whole).
const MAX_LAYERS: usize = 3;

/// A limb's plane at one frame as stages, lowest first, each with how far it has eased in
/// over what is beneath it (1: whole, and nothing beneath counts). The edits covering the
/// frame, oldest first, each ease in and out over `ramp` frames: a swivel on the stage beneath
/// when the mode is the same, else as a stage of its own.
fn layers(edits: &[plane::PlaneEdit], limb: Limb, k: usize, ramp: f64) -> Vec<(LimbPlane, f64)> {
    let mut stages = vec![(LimbPlane::default(), 1.0)];
    for e in edits
        .iter()
        .filter(|e| e.limb == limb && (e.from..=e.to).contains(&k))
    {
        let edge = ((k - e.from) as f64 + 1.0).min((e.to - k) as f64 + 1.0);
        let w = (edge / ramp).min(1.0);
        let w = w * w * (3.0 - 2.0 * w);
        let top = stages.last_mut().expect("a stage");
        if e.plane.mode == top.0.mode {
            top.0.swivel_deg += (e.plane.swivel_deg - top.0.swivel_deg) * w;
        } else if w >= 1.0 {
            stages = vec![(e.plane, 1.0)];
        } else {
            stages.push((e.plane, w));
        }
    }
    if stages.len() > MAX_LAYERS {
        stages.drain(..stages.len() - MAX_LAYERS);
        stages[0].1 = 1.0;
    }
    stages
}

/// The joints whose rotations place a limb (local rotations: the trunk stays as it is).
fn limb_joints(limb: Limb) -> [Joint; 4] {
    use Joint as J;
    match limb {
        Limb::LeftArm => [J::LeftClavicle, J::LeftShoulder, J::LeftElbow, J::LeftWrist],
        Limb::RightArm => [
            J::RightClavicle,
            J::RightShoulder,
            J::RightElbow,
            J::RightWrist,
        ],
        Limb::LeftLeg => [J::LeftHip, J::LeftKnee, J::LeftAnkle, J::LeftToe],
        Limb::RightLeg => [J::RightHip, J::RightKnee, J::RightAnkle, J::RightToe],
    }
}

/// `pose`'s limb a share `w` of the way from `before`'s to its own.
fn ease_limb(pose: &mut Pose, before: &Pose, limb: Limb, w: f64) {
    for j in limb_joints(limb) {
        let i = j.index();
        let (a, b) = (before.rotations[i], pose.rotations[i]);
        pose.rotations[i] = a.slerp(crate::math::same_hemisphere(b, a), w).normalize();
    }
}

/// For each limb (`Limb::ALL` order), the frames whose plane choice for it differs between
/// two edit lists (None where none does).
pub fn changed_spans(
    a: &[plane::PlaneEdit],
    b: &[plane::PlaneEdit],
) -> [Option<(usize, usize)>; 4] {
    let mut spans: [Option<(usize, usize)>; 4] = [None; 4];
    let changed = a
        .iter()
        .filter(|e| !b.contains(e))
        .chain(b.iter().filter(|e| !a.contains(e)));
    for e in changed {
        let s = &mut spans[e.limb.index()];
        *s = span_of(&[*s, Some((e.from, e.to))]);
    }
    spans
}

/// The frames from the first span's start to the last one's end (None if there is none).
pub fn span_of(spans: &[Option<(usize, usize)>]) -> Option<(usize, usize)> {
    spans.iter().flatten().fold(None, |acc, &(a, b)| {
        Some(acc.map_or((a, b), |(x, y): (usize, usize)| (x.min(a), y.max(b))))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The demo's calibration with every sensor on its segment's joint, the one at `site` on
    /// the hand or foot, and the device frame the world's.
    fn distal_solver(site: Site) -> Solver {
        joint_solver(Some(site))
    }

    /// The demo's calibration with every sensor on its segment's joint (and `distal`'s on the
    /// hand or foot), the device frame the world's.
    fn joint_solver(distal: Option<Site>) -> Solver {
        let text = include_str!("../../sessions/demo/calib.json");
        let mut calib = Calibration::from_json(&serde_json::from_str(text).unwrap()).unwrap();
        if let Some(site) = distal {
            calib.sensor_map.mounts[site.index()] = Mount::Distal;
        }
        for m in calib.mounts.iter_mut() {
            m.rotation = DQuat::IDENTITY;
            m.offset = DVec3::ZERO;
        }
        calib.device_rotation = DQuat::IDENTITY;
        calib.device_translation = DVec3::ZERO;
        Solver::new(&calib, [LimbPlane::default(); 4])
    }

    /// A fast arm swing (a dancer at 30 Hz, the wrist 20 cm a frame) with the sensor's elbow a
    /// few centimetres off: the shoulder follows the clavicle only as far as a shoulder girdle
    /// turns. Let go to a whole radian, dance-short's right shoulder stepped 8 cm in one frame
    /// where the truth's stepped 2.3 (a 5.6 cm pop). The bench's draw 0 of the clip in the
    /// real world, run as the bench runs it.
    #[test]
    fn a_fast_arm_swing_does_not_throw_the_shoulder() {
        use crate::sim::{Conditions, Noise, SimOptions};
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../shared/mocap/bandai_namco/dataset-1_dance-short_normal_001.bvh");
        let clip = crate::formats::bvh_clip::BvhClip::open(&path, None).unwrap();
        let options = SimOptions {
            noise: Noise::Fob,
            conditions: Conditions::RealWorld,
            seed: 4050369089813048460,
            ..SimOptions::default()
        };
        let run = crate::bench::accuracy::run_sim(
            &clip,
            options,
            false,
            &Default::default(),
            Default::default(),
        )
        .unwrap();
        let pop = run.accuracy.pop_cm;
        assert!(
            pop < 4.5,
            "a joint stepped {pop:.1} cm beyond the truth in one frame"
        );
    }

    /// Solved in pieces on several cores, a take is the same to the bit as solved in one
    /// piece in order (no frame's solve depends on the one before unless a limb follows its
    /// plane, and then the take is solved in one piece).
    #[test]
    fn a_take_solved_in_pieces_is_the_take_solved_in_order() {
        let demo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo");
        let text = std::fs::read_to_string(demo.join("calib.json")).unwrap();
        let calib = Calibration::from_json(&serde_json::from_str(&text).unwrap()).unwrap();
        let rec = crate::formats::mocap_csv::Recording::read(&demo.join("takes/walk.csv")).unwrap();
        let tracks = crate::filter::clean(&rec, &calib.sensor_map, &Default::default()).unwrap();
        // One solver over every frame in order: what the pieces must equal.
        let in_order = |planes: [LimbPlane; 4]| -> Vec<Pose> {
            let mut solver = Solver::new(&calib, planes);
            (0..tracks.len())
                .map(|k| {
                    let sensors: [SensorPose; SITE_COUNT] = std::array::from_fn(|s| {
                        let (p, q) = tracks.pose(s, k);
                        solver.to_world(p, q)
                    });
                    solver.solve(&sensors).0
                })
                .collect()
        };
        let mut planes = [LimbPlane::default(); 4];
        planes[1].mode = PlaneMode::Pole;
        let pieces = solve_in_pieces(&calib, &tracks, planes, 37);
        assert_eq!(pieces.1.len(), tracks.len());
        assert!(pieces.1 == in_order(planes), "the poses differ");
        assert_eq!(
            pieces.2.clamped,
            solve_in_pieces(&calib, &tracks, planes, 1 << 20).2.clamped
        );
        // Continuity follows the frame before: solved in order whatever the piece.
        planes[2].mode = PlaneMode::Continuity;
        assert!(solve_in_pieces(&calib, &tracks, planes, 37).1 == in_order(planes));
    }

    #[test]
    fn a_hand_sensor_bends_the_elbow_all_the_way_without_a_flip() {
        // The elbow flexes from straight to 150°, the wrist straight. The elbow's side came
        // from the hand's rest bend direction alone, which crosses the shoulder-to-wrist line
        // past 130° and threw the whole arm half round. Below 80° the trunk's pole has its say
        // (`hand_bend_hint`), so the elbow is on the hand's side there, not exactly where it is.
        let mut solver = distal_solver(Site::LeftWrist);
        let sk = solver.skeleton.clone();
        let mut previous: Option<DQuat> = None;
        for step in 0..=150 {
            let mut pose = Pose::rest(&sk);
            let flex = (step as f64).to_radians();
            pose.rotations[Joint::LeftElbow.index()] = DQuat::from_rotation_x(-flex);
            let truth = pose.forward(&sk);
            let solved = solver.solve(&sensors_on(&solver, &pose)).0.forward(&sk);
            let forearm = solved.rotations[Joint::LeftElbow.index()];
            let wrist = solved.positions[Joint::LeftWrist.index()];
            assert!(
                (wrist - truth.positions[Joint::LeftWrist.index()]).length() < 1e-6,
                "the wrist is where its sensor is, at {step}°"
            );
            let elbow = solved.positions[Joint::LeftElbow.index()];
            let true_elbow = truth.positions[Joint::LeftElbow.index()];
            if step as f64 >= HAND_HINT_FROM_DEG + HAND_HINT_RAMP_DEG {
                assert!(
                    (elbow - true_elbow).length() < 1e-6,
                    "the elbow bends toward where the hand's frame puts it, at {step}°"
                );
            } else if step >= 10 {
                let shoulder = solved.positions[Joint::LeftShoulder.index()];
                let axis = (wrist - shoulder).normalize();
                let side = |e: DVec3| perpendicular(e - shoulder, axis);
                let off = crate::math::angle_deg(side(elbow), side(true_elbow));
                assert!(
                    off < 45.0,
                    "the elbow is {off:.0}° off the hand's side at {step}°"
                );
            }
            if let Some(p) = previous {
                let turn = crate::math::angle_between(p, forearm).to_degrees();
                assert!(
                    turn < 5.0,
                    "the forearm turned {turn:.0}° in a 1° step at {step}°"
                );
            }
            previous = Some(forearm);
        }
    }

    /// The sensors' world poses for a pose: each on the segment its mount says, at the joint.
    fn sensors_on(solver: &Solver, pose: &Pose) -> [SensorPose; SITE_COUNT] {
        let truth = pose.forward(&solver.skeleton);
        std::array::from_fn(|i| {
            let j = Site::ALL[i].segment(solver.mounts[i]).index();
            (truth.positions[j], truth.rotations[j])
        })
    }

    /// A walker's arm: the elbow bent 20–40°, the wrist bent back 20–45° (a hand swinging
    /// loose), or the elbow at 60° and the wrist back 20–30°. The hand's frame, taken for the
    /// forearm's at a straight wrist, puts the elbow past the shoulder-to-wrist line: alone it
    /// threw the elbow half round (180° off, in all but three of these). At such bends the
    /// trunk's pole keeps it on its side (14° off, the pole's own lean; 97° at 60° with the
    /// wrist back 45°, where the hand has half the say).
    #[test]
    fn a_hand_sensor_with_the_wrist_bent_back_keeps_a_small_bend_on_its_side() {
        let mut solver = distal_solver(Site::LeftWrist);
        let sk = solver.skeleton.clone();
        let bends = [20.0f64, 30.0, 40.0]
            .into_iter()
            .flat_map(|f| [20.0f64, 30.0, 45.0].map(|w| (f, w)))
            .chain([(60.0, 20.0), (60.0, 30.0)]);
        for (flex_deg, wrist_deg) in bends {
            solver.reset();
            let mut pose = Pose::rest(&sk);
            pose.rotations[Joint::LeftElbow.index()] =
                DQuat::from_rotation_x(-flex_deg.to_radians());
            pose.rotations[Joint::LeftWrist.index()] =
                DQuat::from_rotation_x(wrist_deg.to_radians());
            let truth = pose.forward(&sk);
            let solved = solver.solve(&sensors_on(&solver, &pose)).0.forward(&sk);
            let at = |p: &crate::skeleton::WorldPose, j: Joint| p.positions[j.index()];
            let shoulder = at(&solved, Joint::LeftShoulder);
            let axis = (at(&solved, Joint::LeftWrist) - shoulder).normalize();
            let side = |e: DVec3| perpendicular(e - shoulder, axis);
            let off = crate::math::angle_deg(
                side(at(&solved, Joint::LeftElbow)),
                side(at(&truth, Joint::LeftElbow)),
            );
            assert!(
                off < 45.0,
                "elbow bent {flex_deg}°, wrist back {wrist_deg}°: the elbow {off:.0}° off its side"
            );
        }
    }

    #[test]
    fn a_foot_sensor_bends_the_knee_to_its_side_with_the_toes_pointed() {
        // The knee flexes from 10° to 120° with the foot pointed 50° (a kick, a dancer's
        // foot): the foot's forward then runs down the shin and past it, and taken for the
        // knee's side it put the knee behind the leg. Each leg straight ahead, then turned
        // out 35° at the hip (the knee's hinge turns with the leg, and the foot's with it).
        for (site, hip, knee, ankle, out) in [
            (
                Site::LeftAnkle,
                Joint::LeftHip,
                Joint::LeftKnee,
                Joint::LeftAnkle,
                1.0,
            ),
            (
                Site::RightAnkle,
                Joint::RightHip,
                Joint::RightKnee,
                Joint::RightAnkle,
                -1.0,
            ),
        ] {
            let mut solver = distal_solver(site);
            let sk = solver.skeleton.clone();
            for turn_out in [0.0, 35f64.to_radians() * out] {
                for step in 10..=120 {
                    let mut pose = Pose::rest(&sk);
                    pose.rotations[hip.index()] = DQuat::from_rotation_y(turn_out);
                    pose.rotations[knee.index()] =
                        DQuat::from_rotation_x((step as f64).to_radians());
                    pose.rotations[ankle.index()] = DQuat::from_rotation_x(50f64.to_radians());
                    let truth = pose.forward(&sk);
                    let solved = solver.solve(&sensors_on(&solver, &pose)).0.forward(&sk);
                    let off =
                        (solved.positions[knee.index()] - truth.positions[knee.index()]).length();
                    assert!(
                        off < 1e-6,
                        "{knee:?} {:.1} cm off at {step}°, turned out {:.0}°",
                        off * 100.0,
                        turn_out.to_degrees()
                    );
                }
            }
        }
    }

    #[test]
    fn the_pelvis_turns_toward_the_knees_only_as_far_as_they_show() {
        // The demo's skeleton: its hips 4.7 cm in front of the pelvis joint, the only lever a
        // pitch has to move both hips along straight thighs.
        let solver = joint_solver(None);
        let truth = Pose::rest(&solver.skeleton).forward(&solver.skeleton);
        let pelvis = truth.positions[Joint::Pelvis.index()];
        // The pelvis's turn for knees placed by `place` from where the skeleton has them.
        let turn = |place: &dyn Fn(DVec3) -> DVec3| {
            let mut segments = [(pelvis, DQuat::IDENTITY); SITE_COUNT];
            for (site, knee) in [
                (Site::LeftAnkle, Joint::LeftKnee),
                (Site::RightAnkle, Joint::RightKnee),
            ] {
                segments[site.index()].0 = place(truth.positions[knee.index()]);
            }
            solver.pelvis_from_knees(pelvis, DQuat::IDENTITY, &segments)
        };
        let degrees = |q: DQuat| crate::math::angle_of(q).to_degrees();
        // The knees where the pelvis puts them: no turn.
        assert!(degrees(turn(&|k| k)) < 1e-6);
        // The knees a centimetre high: both hips a centimetre short of thigh length (a
        // calibration's error, not a turn). Fitted exactly, the pelvis pitched 10° to lift both
        // hips on that lever.
        let pitch = degrees(turn(&|k| k + DVec3::new(0.0, 0.01, 0.0)));
        assert!(pitch < 5.0, "pitched {pitch:.1}° for thighs 1 cm short");
        // The strap slipped: the pelvis is tilted 6° to the actor's right under it, one hip
        // up its thigh and the other down. The pelvis follows, about the forward axis.
        let tilt = DQuat::from_rotation_z(-6f64.to_radians());
        let q = turn(&|k| pelvis + tilt * (k - pelvis));
        let (axis, angle) = q.to_axis_angle();
        assert!(
            (2.0..=6.5).contains(&angle.to_degrees()) && axis.dot(-DVec3::Z) > 0.9,
            "turned {:.1}° about {axis} for a pelvis tilted 6° about -z",
            angle.to_degrees()
        );
    }

    /// One shoulder on its own.
    fn shoulder_on_clavicle(parent: DVec3, r: f64, rigid: DVec3, elbow: DVec3, l1: f64) -> DVec3 {
        let q = Clavicle {
            parent,
            r,
            rigid,
            elbow,
            l1,
        };
        shoulders_on_clavicles([q, q])[0]
    }

    /// The shoulder's steps as first written, in three dimensions: the reference the plane's
    /// two coordinates must agree with.
    fn shoulder_on_clavicle_3d(
        parent: DVec3,
        r: f64,
        rigid: DVec3,
        elbow: DVec3,
        l1: f64,
    ) -> DVec3 {
        let Some(rest) = (rigid - parent).try_normalize() else {
            return rigid;
        };
        let mut p = rigid;
        for _ in 0..4 {
            let to_elbow = elbow - p;
            let d = to_elbow.length();
            if d < 1e-9 {
                break;
            }
            let moved = p + to_elbow * ((d - l1) / d);
            let mut dir = (moved - parent).try_normalize().unwrap_or(rest);
            if dir.dot(rest) < CLAVICLE_LIMIT_COS {
                let across = perpendicular(dir, rest).normalize_or_zero();
                dir = rest * CLAVICLE_LIMIT_COS + across * CLAVICLE_LIMIT_SIN;
            }
            p = parent + dir * r;
        }
        p
    }

    #[test]
    fn the_shoulder_in_the_plane_is_the_shoulder_in_space() {
        let mut rng = crate::math::Rng::new(21);
        let mut clamped = 0;
        for _ in 0..20_000 {
            let parent = rng.gauss_vec(0.3);
            let r = rng.range(0.1, 0.22);
            let rigid = parent + rng.gauss_vec(1.0).normalize() * r;
            let l1 = rng.range(0.22, 0.34);
            // Elbows near and far, on every side, some a millimetre off the clavicle's line
            // (on it, the side the shoulder takes is rounding's).
            let elbow = match rng.range(0.0, 1.0) {
                x if x < 0.05 => {
                    parent + (rigid - parent) * rng.range(0.0, 4.0) + rng.gauss_vec(0.001)
                }
                _ => rigid + rng.gauss_vec(1.0).normalize() * rng.range(0.0, 0.7),
            };
            let fast = shoulder_on_clavicle(parent, r, rigid, elbow, l1);
            let slow = shoulder_on_clavicle_3d(parent, r, rigid, elbow, l1);
            assert!(
                (fast - slow).length() < 1e-9,
                "{fast} against {slow}: parent {parent} r {r} rigid {rigid} elbow {elbow} l1 {l1}"
            );
            clamped += ((fast - parent)
                .normalize()
                .dot((rigid - parent).normalize())
                < CLAVICLE_LIMIT_COS + 1e-6) as usize;
        }
        assert!(
            clamped > 100,
            "the cone's edge was reached {clamped} times only"
        );
    }

    #[test]
    fn the_shoulder_moves_smoothly_when_the_arm_points_along_the_clavicle() {
        // The arm held out sideways: the sensor's elbow crosses the clavicle's line 5 cm
        // nearer than upper-arm length, where the nearest point of the spheres' circle of
        // intersection jumps round the circle.
        let (parent, r, l1) = (DVec3::ZERO, 0.18, 0.28);
        let rigid = DVec3::new(r, 0.0, 0.0);
        let mut previous: Option<DVec3> = None;
        for k in -50..=50 {
            let elbow = DVec3::new(r + l1 - 0.05, k as f64 * 0.001, 0.002);
            let p = shoulder_on_clavicle(parent, r, rigid, elbow, l1);
            assert!(
                ((p - parent).length() - r).abs() < 1e-9,
                "on the clavicle's sphere"
            );
            assert!((p - parent).normalize().dot(DVec3::X) >= CLAVICLE_LIMIT_COS - 1e-9);
            if let Some(q) = previous {
                assert!(
                    (p - q).length() < 0.005,
                    "a 1 mm move of the elbow moved the shoulder {:.1} mm at step {k}",
                    (p - q).length() * 1000.0
                );
            }
            previous = Some(p);
        }
    }

    #[test]
    fn the_shoulder_reaches_upper_arm_length_when_the_clavicle_allows() {
        let (parent, r, l1) = (DVec3::ZERO, 0.18, 0.28);
        let rigid = DVec3::new(r, 0.0, 0.0);
        // The elbow 3 cm lower than a rigid shoulder allows: the shoulder drops a little.
        let elbow = rigid + DVec3::new(0.0, -(l1 + 0.03), 0.0);
        let p = shoulder_on_clavicle(parent, r, rigid, elbow, l1);
        assert!(((p - elbow).length() - l1).abs() < 0.002);
        assert!(p.y < -0.02 && (p - rigid).length() < 0.05);
    }
}
