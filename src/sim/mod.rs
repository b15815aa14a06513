//! The tracker simulator's sensor model: seven sensors strapped to a real clip's body, seen
//! from a transmitter, with the tracker's noise and faults if asked. It yields device-frame
//! samples, the actor file an operator would have written and the ground truth; encoding the
//! samples (mocap-csv file, pty protocols) is elsewhere.
//!
//! Every draw (seed) differs in what a calibration cannot know: the body's build
//! (`body.rs`), where each strap sits and how it is turned (`straps.rs`), where the
//! transmitter stands and how it is turned (`field.rs`). Real-world conditions add the standing
//! posture as performed, sway and breathing (`posture.rs`), soft tissue (`tissue.rs`), metal
//! bending the field and a tape-measured actor file. Nothing here is shared with the
//! calibration: its numbers are this simulator's own.

pub mod body;
pub mod faults;
pub mod field;
pub mod files;
pub mod posture;
pub mod straps;
pub mod tissue;

use crate::actor::Actor;
use crate::formats::bvh_clip::{BvhClip, BvhPose};
use crate::formats::mocap_csv::{Frame, Recording, Sample};
use crate::math::Rng;
use crate::sensors::{SITE_COUNT, SensorMap, Site};
use crate::skeleton::{Joint, PerJoint};
use field::{Metal, Transmitter};
use glam::{DQuat, DVec3};
use straps::{Placement, Strap};
use tissue::Tissue;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Noise {
    None,
    /// Flock of Birds class: position σ 0.8 mm and orientation σ 0.25° per axis near the
    /// transmitter, growing with distance.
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

/// What the world adds beyond the tracker's noise.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Conditions {
    /// The standing posture exactly as DESIGN.md says, an exact actor file, sensors rigid
    /// on their bones, an undistorted field.
    Ideal,
    /// The posture as performed, sway and breathing, soft tissue, metal nearby, an actor
    /// file measured with a tape (about 1 cm per joint).
    RealWorld,
}

#[derive(Clone, Debug)]
pub struct SimOptions {
    pub rate: Option<f64>,
    pub noise: Noise,
    pub seed: u64,
    pub standing_seconds: f64,
    pub conditions: Conditions,
    pub placement: Placement,
    /// σ per axis of the actor file's joints (m); None: 0 in ideal conditions, 6 mm in real.
    pub actor_error_m: Option<f64>,
    /// Vary the body's build per seed (on by default; off plays the clip's own body).
    pub vary_build: bool,
    /// Real-world factors left out (to measure each one's share of the error).
    pub without: Factors,
    /// Which sensor id is on which site, and whether the limb sensors are on the hands and
    /// feet instead of the forearms and shins.
    pub sensors: SensorMap,
}

/// The real-world factors, each of which can be left out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Factors {
    pub tape: bool,
    pub posture: bool,
    pub tissue: bool,
    pub metal: bool,
    pub sway: bool,
}

impl Factors {
    /// Each factor by its name, the one table that parsing and listing read.
    fn named(&mut self) -> [(&'static str, &mut bool); 5] {
        [
            ("tape", &mut self.tape),
            ("posture", &mut self.posture),
            ("tissue", &mut self.tissue),
            ("metal", &mut self.metal),
            ("sway", &mut self.sway),
        ]
    }

    /// A comma-separated list of factor names.
    pub fn parse(s: &str) -> Result<Factors, String> {
        let mut f = Factors::default();
        for name in s.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            match f.named().into_iter().find(|(n, _)| *n == name) {
                Some((_, off)) => *off = true,
                None => {
                    let known = Factors::default().named().map(|(n, _)| n).join(", ");
                    return Err(format!("unknown factor {name:?} (known: {known})"));
                }
            }
        }
        Ok(f)
    }

    /// The names of the factors left out.
    pub fn left_out(mut self) -> Vec<&'static str> {
        self.named()
            .into_iter()
            .filter_map(|(n, off)| off.then_some(n))
            .collect()
    }
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            rate: None,
            noise: Noise::None,
            seed: 1,
            standing_seconds: 3.0,
            conditions: Conditions::Ideal,
            placement: Placement::Wide,
            actor_error_m: None,
            vary_build: true,
            without: Factors::default(),
            sensors: SensorMap::default(),
        }
    }
}

/// The ground truth of a take: canonical joint positions (septet world frame) per sample time.
#[derive(Clone, Debug)]
pub struct Truth {
    pub fps: f64,
    /// Positions of the joints the clip has (others are zero and not scored).
    pub frames: Vec<PerJoint<DVec3>>,
    /// Joints the clip really has.
    pub mapped: Vec<Joint>,
    /// The true device → world rotation (what calibration should find).
    pub device_rotation: DQuat,
}

/// BVH world (metres) → septet world: origin on the floor under the standing pelvis, the
/// standing actor facing +Z.
#[derive(Clone, Copy, Debug)]
struct WorldFrame {
    turn: DQuat,
    anchor: DVec3,
}

impl WorldFrame {
    fn of(src: &BvhClip, standing: &BvhPose) -> WorldFrame {
        let at = |j: Joint| standing.joint(&src.map, j).expect("mapped joint");
        let facing = (at(Joint::LeftHip) - at(Joint::RightHip)).cross(DVec3::Y);
        let heading = facing.x.atan2(facing.z);
        let pelvis = at(Joint::Pelvis);
        WorldFrame {
            turn: DQuat::from_rotation_y(-heading),
            anchor: DVec3::new(pelvis.x, src.floor_y, pelvis.z),
        }
    }

    fn point(&self, p: DVec3) -> DVec3 {
        self.turn * (p - self.anchor)
    }
}

/// Whether `src`'s first frame is a reference pose, not a performed one: its pose is more
/// than 10 cm from the next frame's (some joint, relative to the pelvis) and five times
/// farther than any step of the four frames after. The CMU conversions begin so (their
/// frame 0 is the skeleton's reference pose in whole degrees, a leg 18 cm from frame 1): no
/// body moves so in one frame, and no tracker on a body reports it.
fn starts_with_reference_pose(src: &BvhClip) -> bool {
    if src.frame_count() < 6 {
        return false;
    }
    let relative = |f: usize| -> Vec<DVec3> {
        let joints = src.mapped_joints(&src.pose(f));
        let root = joints[Joint::Pelvis.index()].unwrap_or_default();
        joints.iter().flatten().map(|p| *p - root).collect()
    };
    let poses: Vec<Vec<DVec3>> = (0..6).map(relative).collect();
    let step = |f: usize| {
        poses[f]
            .iter()
            .zip(&poses[f + 1])
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0, f64::max)
    };
    let after = (1..5).map(step).fold(0.0, f64::max);
    step(0) > 0.10 && step(0) > 5.0 * after
}

/// Where the pelvis goes over the clip (septet world), a few places a second.
fn pelvis_path(src: &BvhClip, world: &WorldFrame) -> Vec<DVec3> {
    let step = ((src.fps() / 4.0) as usize).max(1);
    (0..src.frame_count())
        .step_by(step)
        .filter_map(|f| src.pose(f).joint(&src.map, Joint::Pelvis))
        .map(|p| world.point(p))
        .collect()
}

pub struct Simulation {
    pub src: BvhClip,
    /// The source's first frame was a reference pose and is not simulated
    /// ([`starts_with_reference_pose`]).
    pub left_out_reference_pose: bool,
    pub options: SimOptions,
    pub transmitter: Transmitter,
    straps: [Strap; SITE_COUNT],
    ideal: BvhPose,
    standing: BvhPose,
    world: WorldFrame,
    sway: Option<posture::Sway>,
    tissue: Option<Tissue>,
    metal: Option<Metal>,
}

impl Simulation {
    pub fn new(src: BvhClip, options: SimOptions) -> Simulation {
        // One random stream per part, so a draw's straps and transmitter are the same in
        // ideal and real-world conditions.
        let stream = |salt: u64| Rng::new(options.seed.wrapping_mul(7919).wrapping_add(salt));
        let mut src = src;
        if options.vary_build {
            body::Build::draw(&mut stream(1)).apply(&mut src);
        }
        let ideal = src.standing_pose(0);
        // The standing posture is built from the first frame whatever it is; the take starts
        // at the first one performed.
        let left_out_reference_pose = starts_with_reference_pose(&src);
        if left_out_reference_pose {
            let channels = src.bvh.channel_count;
            src.bvh.values.drain(..channels);
        }
        let mut rng = stream(2);
        let straps = Site::ALL.map(|site| {
            straps::draw(
                &src,
                &ideal,
                site,
                options.sensors.mount(site),
                options.placement,
                &mut rng,
            )
        });
        let real = options.conditions == Conditions::RealWorld;
        let off = options.without;
        let standing = if real && !off.posture {
            posture::performed(&src, &ideal, &mut stream(4))
        } else {
            ideal.clone()
        };
        let world = WorldFrame::of(&src, &standing);
        let path = pelvis_path(&src, &world);
        let transmitter = Transmitter::draw(&mut stream(3), &path);
        Simulation {
            left_out_reference_pose,
            world,
            sway: (real && !off.sway).then(|| posture::Sway::draw(&mut stream(5))),
            tissue: (real && !off.tissue).then(|| Tissue::draw(&src, &ideal, &mut stream(6))),
            metal: (real && !off.metal).then(|| Metal::draw(&mut stream(7), &path)),
            src,
            options,
            transmitter,
            straps,
            ideal,
            standing,
        }
    }

    /// Which sensor id is on which site, and on which segment (the options' map).
    pub fn sensor_map(&self) -> &SensorMap {
        &self.options.sensors
    }

    fn sample_time(&self) -> f64 {
        1.0 / self.options.rate.unwrap_or(self.src.fps())
    }

    /// A sensor's world pose (septet world) in a BVH pose.
    fn sensor_world(
        &self,
        pose: &BvhPose,
        site: Site,
        angles: Option<&tissue::Angles>,
        breath: f64,
    ) -> (DVec3, DQuat) {
        let strap = &self.straps[site.index()];
        let (offset, rotation) = match (&self.tissue, angles) {
            (Some(t), Some(a)) => t.displace(site, strap, a, breath),
            _ => (strap.offset, strap.rotation),
        };
        let w = pose.rot[strap.bvh_joint];
        let p = pose.pos[strap.bvh_joint] + w * offset;
        (
            self.world.point(p),
            (self.world.turn * w * rotation).normalize(),
        )
    }

    /// The actor's stature as a tape gives it: the top of the head (the head's end site, or
    /// a head's length above the head joint).
    fn stature(&self) -> f64 {
        let head = self.ideal.joint(&self.src.map, Joint::Head).unwrap();
        let top = self
            .src
            .map
            .head_end
            .map(|e| self.ideal.pos[e])
            .filter(|t| t.y > head.y + 0.05)
            .map_or(head.y + 0.12 * (head.y - self.src.floor_y) / 1.5, |t| {
                t.y + 0.01
            });
        top - self.src.floor_y
    }

    /// The actor file an operator would have written: the actor's joints in the standing
    /// posture DESIGN.md describes (not as performed), measured with a tape in real-world
    /// conditions.
    pub fn actor(&self) -> Actor {
        let real = self.options.conditions == Conditions::RealWorld && !self.options.without.tape;
        let sigma = self
            .options
            .actor_error_m
            .unwrap_or(if real { 0.006 } else { 0.0 });
        let mut rng = Rng::new(self.options.seed.wrapping_mul(7919).wrapping_add(8));
        let frame = WorldFrame::of(&self.src, &self.ideal);
        let mut joints = serde_json::Map::new();
        for j in Joint::ALL {
            if let Some(p) = self.ideal.joint(&self.src.map, j) {
                let p = frame.point(p) + rng.gauss_vec(sigma);
                joints.insert(j.name().into(), serde_json::json!(p.to_array()));
            }
        }
        let height = self.stature() + if real { rng.gauss() * 0.01 } else { 0.0 };
        let doc = serde_json::json!({
            "format": "septet-actor", "version": 1, "name": "simulated actor",
            "height_m": height, "standing_joints": joints,
        });
        Actor::from_json(&doc).expect("the simulated actor is a valid actor file")
    }

    /// Where every joint the clip has really is in the standing posture as performed (septet
    /// world): what a perfect calibration would find.
    pub fn true_standing(&self) -> PerJoint<Option<DVec3>> {
        std::array::from_fn(|i| {
            self.standing
                .joint(&self.src.map, Joint::ALL[i])
                .map(|p| self.world.point(p))
        })
    }

    /// `seconds` of the actor standing in the standing posture (as performed, swaying and
    /// breathing in real-world conditions), from `t0_us`.
    pub fn standing_recording(&self, t0_us: i64) -> Recording {
        let dt = self.sample_time();
        let n = (self.options.standing_seconds / dt).round().max(1.0) as usize;
        let poses: Vec<BvhPose> = (0..n)
            .map(|k| match &self.sway {
                Some(s) => s.at(&self.src, &self.standing, k as f64 * dt),
                None => self.standing.clone(),
            })
            .collect();
        self.record(&poses, t0_us, self.options.seed ^ 0x5151)
    }

    /// The clip as a take, with its ground truth.
    pub fn take(&self, t0_us: i64) -> (Recording, Truth) {
        let dt = self.sample_time();
        let n = (self.src.duration() / dt).floor() as usize + 1;
        let poses: Vec<BvhPose> = (0..n).map(|k| self.src.pose_at(k as f64 * dt)).collect();
        let mapped: Vec<Joint> = Joint::ALL
            .into_iter()
            .filter(|j| self.src.map.get(*j).is_some())
            .collect();
        let frames = poses
            .iter()
            .map(|p| {
                let mut c = [DVec3::ZERO; crate::skeleton::JOINT_COUNT];
                for j in &mapped {
                    c[j.index()] = self.world.point(p.joint(&self.src.map, *j).unwrap());
                }
                c
            })
            .collect();
        let truth = Truth {
            fps: 1.0 / dt,
            frames,
            mapped,
            device_rotation: self.transmitter.rotation,
        };
        (self.record(&poses, t0_us, self.options.seed), truth)
    }

    fn record(&self, poses: &[BvhPose], t0_us: i64, seed: u64) -> Recording {
        let mut rng = Rng::new(seed);
        let dt = self.sample_time();
        let dt_us = (dt * 1e6).round() as i64;
        let mut faults = faults::FaultState::default();
        let frames = poses
            .iter()
            .enumerate()
            .map(|(k, pose)| {
                let t = (t0_us as f64) * 1e-6 + k as f64 * dt;
                let angles = self.tissue.as_ref().map(|t| t.angles(&self.src, pose));
                let breath = self.sway.map_or(0.0, |s| s.breath_phase(t));
                let samples = Site::ALL
                    .iter()
                    .filter_map(|&site| {
                        let (p, q) = self.sensor_world(pose, site, angles.as_ref(), breath);
                        let (p, q) = match &self.metal {
                            Some(m) => m.distort(p, q),
                            None => (p, q),
                        };
                        let (sigma_p, sigma_q) = self.transmitter.noise_at(p);
                        let (mut p, mut q) = self.transmitter.to_device(p, q);
                        if self.options.noise != Noise::None {
                            p += rng.gauss_vec(sigma_p);
                            q = (q * rng.small_rotation(sigma_q)).normalize();
                        }
                        if self.options.noise == Noise::Spiky {
                            p = faults.apply(site, p, &mut rng)?;
                        }
                        Some(Sample {
                            sensor: self.sensor_map().id(site),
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
            format!("{}", (1.0 / dt * 1000.0).round() / 1000.0),
        );
        rec.meta.insert("device".into(), "sim".into());
        rec
    }
}

#[cfg(test)]
mod tests {
    use super::Factors;

    #[test]
    fn factors_parse_list_and_refuse_unknown_names() {
        let f = Factors::parse(" sway,tape ,").unwrap();
        assert!(f.tape && f.sway && !f.posture && !f.tissue && !f.metal);
        assert_eq!(f.left_out(), ["tape", "sway"]);
        assert_eq!(Factors::parse("").unwrap(), Factors::default());
        let e = Factors::parse("tape,bogus").unwrap_err();
        assert!(e.contains("\"bogus\"") && e.contains("posture"), "{e}");
    }

    /// CMU's conversions that begin with the skeleton's reference pose are found, a clip
    /// that begins performing is not, and the take of one found starts a frame later.
    #[test]
    fn a_reference_pose_first_frame_is_found_and_left_out() {
        use crate::formats::bvh_clip::BvhClip;
        let clip = |name: &str| {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../shared/mocap/cmu_mb")
                .join(name);
            BvhClip::open(&path, None).unwrap()
        };
        assert!(super::starts_with_reference_pose(&clip("12_01.bvh")));
        assert!(!super::starts_with_reference_pose(&clip("02_01.bvh")));
        let source = clip("12_01.bvh");
        let frames = source.frame_count();
        let sim = super::Simulation::new(source, super::SimOptions::default());
        assert!(sim.left_out_reference_pose);
        assert_eq!(sim.src.frame_count(), frames - 1);
    }
}
