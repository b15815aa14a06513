//! An elbow never hyperextends: where a take straightens an arm further than the fit's
//! forearm allows, the forearm is turned (in its sensor's frame) until it does not.
//!
//! No sensor sees which way the forearm runs from the elbow in the forearm sensor's frame:
//! only the standing posture says it, through an elbow assumed relaxed (`RELAXED_ELBOW`). An
//! actor whose elbows hang bent 10–15° leaves the fitted forearm that much too straight, and
//! the wrist a few centimetres off. The take shows it where the arm straightens: the upper
//! arm (shoulder to the sensor's elbow) then lies past the fitted forearm's line, the elbow
//! bent backwards, which no elbow does.

use super::body_fit::{NP, POINTS, TakeCues, point};
use crate::sensors::{SITE_COUNT, Site};
use crate::skeleton::Joint;
use glam::{DQuat, DVec3};

/// The share of the take's frames that may show the elbow bent backwards (noise, soft tissue,
/// a shoulder that moved with its clavicle): the bound holds the rest. Measured (`bench
/// accuracy --no-sweeps --draws 4`, real world, wrists): 2 % 3.39 cm, 5 % 3.35, 10 % 3.46,
/// 20 % 3.61 (3.66 without the bound).
const SHARE: f64 = 0.05;
/// How far (degrees) an elbow may seem to bend backwards: the upper arm's direction is itself
/// fitted (a shoulder and an elbow a centimetre or so off each), and some elbows do
/// hyperextend a little. 0° and 4° measured the same to 0.05 cm at the wrists.
const ALLOWANCE_DEG: f64 = 2.0;
/// The most a forearm is turned (degrees): a relaxed elbow hangs bent 15° at most, and more
/// would be a shoulder the chest sensor does not carry (an arm raised overhead lifts it).
/// The bench's turns reach 13°.
const MOST_TURN_DEG: f64 = 15.0;

/// Turns each forearm's wrist about its elbow, in its sensor's frame, so that no more than
/// `SHARE` of the take's frames bend the elbow backwards. `rotation`: device → world;
/// `standing`: each sensor's standing pose (device frame). Returns the turn (rad) per arm.
pub fn bound(
    points: &mut [DVec3; NP],
    rotation: DQuat,
    standing: &[(DVec3, DQuat); SITE_COUNT],
    cues: &TakeCues,
    rigid: impl Fn(Site) -> bool,
) -> [f64; 2] {
    let arms = [
        (
            Site::LeftWrist,
            Joint::LeftShoulder,
            Joint::LeftElbow,
            Joint::LeftWrist,
        ),
        (
            Site::RightWrist,
            Joint::RightShoulder,
            Joint::RightElbow,
            Joint::RightWrist,
        ),
    ];
    arms.map(|(site, shoulder, elbow, wrist)| {
        if !rigid(site) {
            return 0.0;
        }
        let (s, e, w) = (point(shoulder), point(elbow), point(wrist));
        let Some(along) = (points[w] - points[e]).try_normalize() else {
            return 0.0;
        };
        // The way the forearm flexes, in its sensor's frame: the actor's forward, standing
        // (the elbow bends the hand forward, palms in or forward).
        let q = standing[site.index()].1;
        let forward = q.inverse() * (rotation.inverse() * DVec3::Z);
        let Some(front) = (forward - along * forward.dot(along)).try_normalize() else {
            return 0.0;
        };
        let chest = POINTS[s].0.index();
        // Each frame's flexion (rad) in the forearm's plane: the upper arm's direction seen
        // from the forearm sensor is cos θ·along − sin θ·front.
        let mut flexion: Vec<f64> = cues
            .frames
            .iter()
            .filter_map(|f| {
                let (pc, qc) = f[chest];
                let (pf, qf) = f[site.index()];
                let upper = qf.inverse() * ((pf + qf * points[e]) - (pc + qc * points[s]));
                let upper = upper.try_normalize()?;
                Some((-upper.dot(front)).atan2(upper.dot(along)))
            })
            .collect();
        if flexion.len() < 20 {
            return 0.0;
        }
        let k = ((flexion.len() as f64 * SHARE) as usize).min(flexion.len() - 1);
        let (_, low, _) = flexion.select_nth_unstable_by(k, f64::total_cmp);
        let turn = (-*low - ALLOWANCE_DEG.to_radians()).min(MOST_TURN_DEG.to_radians());
        if turn <= 0.0 {
            return 0.0;
        }
        let spin = DQuat::from_axis_angle(along.cross(front).normalize(), turn);
        points[w] = points[e] + spin * (points[w] - points[e]);
        turn
    })
}
