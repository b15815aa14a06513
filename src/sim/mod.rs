//! The tracker simulator's sensor model: seven sensors strapped rigidly to the segments of a
//! real clip (with the offsets and arbitrary rotations of real straps), seen from a transmitter
//! whose frame is Z-down and turned away from the room, with optional tracker noise and faults.
//! It yields device-frame samples; encoding them (mocap-csv file, pty protocols) is elsewhere.

pub mod clip_source;

use crate::actor::Actor;
use crate::formats::mocap_csv::{Frame, Recording, Sample};
use crate::math::Rng;
use crate::sensors::{Mount, SITE_COUNT, SensorMap, Site};
use crate::skeleton::{Joint, PerJoint};
use clip_source::{BvhPose, ClipSource};
use glam::{DMat3, DQuat, DVec3};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Noise {
    None,
    /// Flock of Birds class: position σ 1 mm per axis, orientation σ 0.3°.
    Fob,
    /// Fob noise plus position spikes, magnetic hemisphere flips and dropped samples.
    Spiky,
}

impl Noise {
    pub fn parse(s: &str) -> Option<Noise> {
        Some(match s {
            "none" => Noise::None,
            "fob" => Noise::Fob,
            "spiky" => Noise::Spiky,
            _ => return None,
        })
    }
}

#[derive(Clone, Debug)]
pub struct SimOptions {
    pub rate: Option<f64>,
    pub noise: Noise,
    pub seed: u64,
    pub standing_seconds: f64,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            rate: None,
            noise: Noise::None,
            seed: 1,
            standing_seconds: 3.0,
        }
    }
}

/// One sensor's strap: rigid with a BVH joint's frame.
#[derive(Clone, Debug)]
struct Strap {
    bvh_joint: usize,
    offset: DVec3,
    rotation: DQuat,
}

/// Where the transmitter is: device frame → world.
#[derive(Clone, Copy, Debug)]
pub struct Transmitter {
    pub rotation: DQuat,
    pub origin: DVec3,
}

impl Transmitter {
    /// A transmitter on a stand beside the capture area, Z down, X turned away from the
    /// room (about 200° from the actor's facing), tilted a little as real stands are.
    pub fn typical() -> Transmitter {
        let heading = 200f64.to_radians();
        let x = DVec3::new(heading.sin(), 0.0, heading.cos());
        let z = -DVec3::Y;
        let y = z.cross(x);
        let tilt = DQuat::from_axis_angle(DVec3::new(1.0, 0.0, 1.0).normalize(), 2f64.to_radians());
        let rotation = tilt * DQuat::from_mat3(&DMat3::from_cols(x, y, z));
        Transmitter {
            rotation,
            origin: DVec3::new(0.45, 1.1, -0.6),
        }
    }

    pub fn to_device(&self, p_world: DVec3, q_world: DQuat) -> (DVec3, DQuat) {
        let inv = self.rotation.inverse();
        (inv * (p_world - self.origin), (inv * q_world).normalize())
    }
}

/// The ground truth of a take: canonical joint positions (septet world frame) per sample time.
#[derive(Clone, Debug)]
pub struct Truth {
    pub fps: f64,
    pub frames: Vec<PerJoint<DVec3>>,
    /// Joints the clip really has (others are estimated and not scored).
    pub mapped: Vec<Joint>,
}

pub struct Simulation {
    pub src: ClipSource,
    pub options: SimOptions,
    pub transmitter: Transmitter,
    pub sensor_map: SensorMap,
    straps: [Strap; SITE_COUNT],
    standing: BvhPose,
    /// BVH world (metres) minus this = septet world (origin on the floor under the pelvis).
    shift: DVec3,
}

/// A uniformly random orientation (Shoemake): a strap can put a sensor any way round.
fn random_rotation(rng: &mut Rng) -> DQuat {
    let (u1, u2, u3) = (
        rng.uniform(),
        rng.uniform() * std::f64::consts::TAU,
        rng.uniform() * std::f64::consts::TAU,
    );
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    DQuat::from_xyzw(a * u2.sin(), a * u2.cos(), b * u3.sin(), b * u3.cos()).normalize()
}

impl Simulation {
    pub fn new(src: ClipSource, options: SimOptions) -> Simulation {
        let mut rng = Rng::new(options.seed.wrapping_mul(7919).wrapping_add(17));
        let standing = src.standing_pose(0);
        let pelvis = standing.joint(&src.map, Joint::Pelvis).unwrap();
        let shift = DVec3::new(pelvis.x, src.floor_y, pelvis.z);
        let canon = src.canonical(&standing);
        let at = |j: Joint| canon[j.index()];
        let height = (at(Joint::Head).y - src.floor_y) / crate::actor::proportions::HEAD_Y;
        let s = height / 1.75;
        let sensor_map = SensorMap::default();
        let straps = Site::ALL.map(|site| {
            let near = at(site.near_joint());
            // Where a strap puts each sensor on the skin, standing, facing +Z, left +X.
            let lateral = if matches!(site, Site::LeftWrist | Site::LeftAnkle) {
                1.0
            } else {
                -1.0
            };
            let nominal = match site {
                Site::Hip => DVec3::new(0.0, -0.03, -0.11),
                Site::Chest => DVec3::new(0.0, 0.0, 0.11),
                Site::Head => DVec3::new(0.0, 0.07, -0.10),
                Site::LeftWrist | Site::RightWrist => DVec3::new(0.035 * lateral, 0.05, 0.0),
                Site::LeftAnkle | Site::RightAnkle => DVec3::new(0.0, 0.09, 0.055),
            } * s;
            let place = near + nominal + rng.gauss_vec(0.008);
            let rot_world = random_rotation(&mut rng);
            let seg = src.map.get(site.segment(Mount::Proximal)).unwrap();
            let w = standing.rot[seg.rotation];
            let origin = standing.pos[seg.rotation];
            Strap {
                bvh_joint: seg.rotation,
                offset: w.inverse() * (place - origin),
                rotation: (w.inverse() * rot_world).normalize(),
            }
        });
        Simulation {
            src,
            options,
            transmitter: Transmitter::typical(),
            sensor_map,
            straps,
            standing,
            shift,
        }
    }

    /// A sensor's world pose (septet world) in a BVH pose.
    pub fn sensor_world(&self, pose: &BvhPose, site: Site) -> (DVec3, DQuat) {
        let strap = &self.straps[site.index()];
        let w = pose.rot[strap.bvh_joint];
        let p = pose.pos[strap.bvh_joint] + w * strap.offset - self.shift;
        (p, (w * strap.rotation).normalize())
    }

    fn sample_time(&self) -> f64 {
        1.0 / self.options.rate.unwrap_or(self.src.fps())
    }

    /// The actor file an operator would have measured for this actor.
    pub fn actor(&self) -> Actor {
        let mut standing = self.src.canonical(&self.standing);
        for p in standing.iter_mut() {
            *p -= self.shift;
        }
        let head = standing[Joint::Head.index()].y;
        Actor {
            name: "simulated actor".into(),
            height_m: head / crate::actor::proportions::HEAD_Y,
            standing,
        }
    }

    /// `seconds` of the actor standing still in the standing posture, from `t0_us`.
    pub fn standing_recording(&self, t0_us: i64) -> Recording {
        let n = (self.options.standing_seconds / self.sample_time())
            .round()
            .max(1.0) as usize;
        let poses = vec![self.standing.clone(); n];
        self.record(&poses, t0_us, self.options.seed ^ 0x5151)
    }

    /// The clip as a take, with its ground truth.
    pub fn take(&self, t0_us: i64) -> (Recording, Truth) {
        let dt = self.sample_time();
        let n = (self.src.duration() / dt).floor() as usize + 1;
        let poses: Vec<BvhPose> = (0..n).map(|k| self.src.pose_at(k as f64 * dt)).collect();
        let frames = poses
            .iter()
            .map(|p| {
                let mut c = self.src.canonical(p);
                for v in c.iter_mut() {
                    *v -= self.shift;
                }
                c
            })
            .collect();
        let mapped = Joint::ALL
            .into_iter()
            .filter(|j| self.src.map.get(*j).is_some())
            .collect();
        let truth = Truth {
            fps: 1.0 / dt,
            frames,
            mapped,
        };
        (self.record(&poses, t0_us, self.options.seed), truth)
    }

    fn record(&self, poses: &[BvhPose], t0_us: i64, seed: u64) -> Recording {
        let mut rng = Rng::new(seed);
        let dt_us = (self.sample_time() * 1e6).round() as i64;
        let mut faults = FaultState::default();
        let frames = poses
            .iter()
            .enumerate()
            .map(|(k, pose)| {
                let samples = Site::ALL
                    .iter()
                    .filter_map(|&site| {
                        let (p, q) = self.sensor_world(pose, site);
                        let (mut p, mut q) = self.transmitter.to_device(p, q);
                        if self.options.noise != Noise::None {
                            p += rng.gauss_vec(0.001);
                            q = (q * rng.small_rotation(0.3f64.to_radians())).normalize();
                        }
                        if self.options.noise == Noise::Spiky {
                            p = faults.apply(site, p, &mut rng)?;
                        }
                        Some(Sample {
                            sensor: self.sensor_map.id(site),
                            pos: p,
                            rot: q,
                        })
                    })
                    .collect();
                Frame {
                    t_us: t0_us + k as i64 * dt_us,
                    samples,
                }
            })
            .collect();
        let mut rec = Recording::new(frames);
        rec.meta.insert(
            "fps".into(),
            format!("{}", (1.0 / self.sample_time() * 1000.0).round() / 1000.0),
        );
        rec.meta.insert("device".into(), "sim".into());
        rec
    }
}

/// Tracker faults of the spiky noise model, per sensor.
#[derive(Default)]
struct FaultState {
    flip_left: [u32; SITE_COUNT],
}

impl FaultState {
    /// The faulty reading of a true device position, or None for a dropped sample.
    fn apply(&mut self, site: Site, p: DVec3, rng: &mut Rng) -> Option<DVec3> {
        let i = site.index();
        if self.flip_left[i] > 0 {
            self.flip_left[i] -= 1;
            // A magnetic hemisphere flip: the position comes out mirrored through the transmitter.
            return Some(-p);
        }
        let r = rng.uniform();
        if r < 0.004 {
            None
        } else if r < 0.007 {
            let dir = rng.gauss_vec(1.0).normalize_or(DVec3::X);
            Some(p + dir * rng.range(0.08, 0.4))
        } else if r < 0.0085 {
            self.flip_left[i] = 2 + (rng.next_u64() % 12) as u32;
            Some(-p)
        } else {
            Some(p)
        }
    }
}
