//! The transmitter and its magnetic field: where the transmitter stands and how it is turned
//! (level or tilted, any heading, drawn per draw), the tracker's noise growing with distance
//! from it, and a piece of metal nearby bending the field (real-world conditions).

use crate::math::Rng;
use glam::{DQuat, DVec3};

/// Where the transmitter is: device frame → world.
#[derive(Clone, Copy, Debug)]
pub struct Transmitter {
    pub rotation: DQuat,
    pub origin: DVec3,
}

impl Transmitter {
    /// On a stand or a table beside the capture area, where an operator puts it to keep the
    /// take in range: 0.4–1.0 m from the middle of where the take goes (`path`: the pelvis's
    /// places; the middle of their extent, which for a take that stays put is where the actor
    /// stands to calibrate), aiming for 0.6 m clear of all of it (the best of 100 places
    /// otherwise), Z down (as Ascension mounts it) or up, turned so one of its level axes
    /// faces the take ([`facing_heading`]); half the time level (within a spirit level's
    /// 0.2°), otherwise tilted 2–10°. Placed beside the calibration spot instead, a 3.5 m walk
    /// ended 4.5 m away, beyond an Extended Range Transmitter's 3.66 m full scale.
    pub fn draw(rng: &mut Rng, path: &[DVec3]) -> Transmitter {
        // The draw a free heading took, kept so each seed keeps the tilt and the place it had
        // (tests and the bench's worst draws name seeds); the heading now faces the take.
        let _free_heading = rng.range(0.0, std::f64::consts::TAU);
        let z = if rng.uniform() < 0.7 {
            -DVec3::Y
        } else {
            DVec3::Y
        };
        let tilt_deg = if rng.uniform() < 0.5 {
            rng.range(0.0, 0.2)
        } else {
            rng.range(2.0, 10.0)
        };
        let a = rng.range(0.0, std::f64::consts::TAU);
        let tilt = DQuat::from_axis_angle(DVec3::new(a.sin(), 0.0, a.cos()), tilt_deg.to_radians());
        let height = rng.range(0.7, 1.4);
        let clearance = |o: DVec3| {
            path.iter()
                .map(|p| DVec3::new(p.x - o.x, 0.0, p.z - o.z).length())
                .fold(f64::MAX, f64::min)
        };
        let middle = middle_of(path);
        let mut origin = DVec3::ZERO;
        let mut best = -1.0;
        for _ in 0..100 {
            let b = rng.range(0.0, std::f64::consts::TAU);
            let r = rng.range(0.4, 1.0);
            let o = DVec3::new(middle.x + r * b.sin(), height, middle.z + r * b.cos());
            let c = clearance(o);
            if c > best {
                (origin, best) = (o, c);
            }
            if c >= 0.6 {
                break;
            }
        }
        let heading = facing_heading(rng, path, origin);
        let x = DVec3::new(heading.sin(), 0.0, heading.cos());
        let level = glam::DMat3::from_cols(x, z.cross(x), z);
        Transmitter {
            rotation: (tilt * DQuat::from_mat3(&level)).normalize(),
            origin,
        }
    }

    pub fn to_device(&self, p_world: DVec3, q_world: DQuat) -> (DVec3, DQuat) {
        let inv = self.rotation.inverse();
        (inv * (p_world - self.origin), (inv * q_world).normalize())
    }

    /// Noise of a Flock-class tracker at `p_world`: σ position (m per axis) and orientation
    /// (rad per axis), 0.8 mm and 0.25° within 0.9 m, growing with the square of distance
    /// beyond (the field falls with its cube), capped at 4 mm and 1° (an Extended Range
    /// Transmitter's working range).
    pub fn noise_at(&self, p_world: DVec3) -> (f64, f64) {
        let r = (p_world - self.origin).length();
        let grow = (r / 0.9).powi(2).max(1.0);
        (
            (0.0008 * grow).min(0.004),
            (0.25f64 * grow).min(1.0).to_radians(),
        )
    }
}

/// A heading for a transmitter at `origin` that keeps the whole `path` at least 0.55 m on
/// the side of one of its level axes (±x or ±y): an operator points the hemisphere the
/// tracker is told of at the capture area, since a sensor that crosses the hemisphere's
/// plane is reported mirrored (a demo walk across it came out mirrored from halfway). The
/// first of 100 drawn headings that does, else the best of them.
fn facing_heading(rng: &mut Rng, path: &[DVec3], origin: DVec3) -> f64 {
    // How far the path keeps on the side of whichever level axis it keeps best to.
    let margin = |heading: f64| {
        let x = DVec3::new(heading.sin(), 0.0, heading.cos());
        let axes = [x, -x, DVec3::Y.cross(x), -DVec3::Y.cross(x)];
        axes.iter()
            .map(|axis| {
                path.iter()
                    .map(|p| DVec3::new(p.x - origin.x, 0.0, p.z - origin.z).dot(*axis))
                    .fold(f64::MAX, f64::min)
            })
            .fold(f64::MIN, f64::max)
    };
    let mut best = (f64::MIN, 0.0);
    for _ in 0..100 {
        let heading = rng.range(0.0, std::f64::consts::TAU);
        let m = margin(heading);
        if m > best.0 {
            best = (m, heading);
        }
        if m >= 0.55 {
            break;
        }
    }
    best.1
}

/// The middle of the floor `path` covers (its horizontal extent's centre); the origin for
/// none.
fn middle_of(path: &[DVec3]) -> DVec3 {
    let Some(first) = path.first() else {
        return DVec3::ZERO;
    };
    let (lo, hi) = path
        .iter()
        .fold((*first, *first), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    DVec3::new((lo.x + hi.x) / 2.0, 0.0, (lo.z + hi.z) / 2.0)
}

/// Steel near the capture area: a dipole-shaped, static distortion of the measured field.
#[derive(Clone, Copy, Debug)]
pub struct Metal {
    at: DVec3,
    direction: DVec3,
    /// Displacement (m) and turn (rad) 1 m from the metal.
    shift_1m: f64,
    turn_1m: f64,
}

impl Metal {
    /// A steel object at floor to table height, 1–2 m beyond where the actor goes (`path`:
    /// the pelvis's places on the floor); 4–12 mm and 0.3–1° of error 1 m from it.
    pub fn draw(rng: &mut Rng, path: &[DVec3]) -> Metal {
        let mut at = DVec3::ZERO;
        for _ in 0..50 {
            let a = rng.range(0.0, std::f64::consts::TAU);
            let r = rng.range(1.0, 4.0);
            at = DVec3::new(r * a.sin(), rng.range(0.0, 0.8), r * a.cos());
            let nearest = path
                .iter()
                .map(|p| DVec3::new(p.x - at.x, 0.0, p.z - at.z).length())
                .fold(f64::MAX, f64::min);
            if nearest > 1.0 {
                break;
            }
        }
        Metal {
            at,
            direction: rng.gauss_vec(1.0).normalize_or(DVec3::Y),
            shift_1m: rng.range(0.004, 0.012),
            turn_1m: rng.range(0.3, 1.0).to_radians(),
        }
    }

    /// What the tracker reports for a true world pose near the metal.
    pub fn distort(&self, p: DVec3, q: DQuat) -> (DVec3, DQuat) {
        let d = p - self.at;
        // Near the metal the error saturates (a tracker there reports nonsense, and operators
        // keep clear).
        let r = d.length().max(0.7);
        let u = d / d.length().max(1e-9);
        let fall = r.powi(-3);
        let k = self.direction;
        let shift = (3.0 * u.dot(k) * u - k) * self.shift_1m * fall;
        let turn = DQuat::from_scaled_axis(u.cross(k) * self.turn_1m * fall);
        (p + shift, (turn * q).normalize())
    }
}
