//! The actor: joint centres in the standing posture (DESIGN.md `actor.json`), read from a file
//! or built from the actor's height.

use crate::error::Result;
use crate::skeleton::{JOINT_COUNT, Joint, PerJoint};
use glam::DVec3;
use serde_json::{Value, json};
use std::path::Path;

#[derive(Clone, Debug, PartialEq)]
pub struct Actor {
    pub name: String,
    pub height_m: f64,
    /// Every canonical joint, world frame of the standing posture (Y up, facing +Z, floor y=0).
    pub standing: PerJoint<DVec3>,
}

/// Joint-centre heights of an adult standing, as fractions of height H. Landmark heights are
/// from Drillis & Contini (1966) as tabulated in D. A. Winter, *Biomechanics and Motor
/// Control of Human Movement*, 4th ed., Fig. 4.1 (acromion 0.818 H, elbow 0.630 H, wrist
/// 0.485 H, greater trochanter 0.530 H, knee 0.285 H, ankle 0.039 H, shoulder width 0.259 H,
/// foot 0.152 H). Joint centres lie a little off those landmarks, and skeletons are scaled here
/// by where their head joint is (H = head-joint height / 0.895), so the table is the landmark
/// table moved to joint centres on that scale (about ×1.06 below the shoulders), as two
/// independent motion-capture skeleton families (CMU, Bandai Namco) agree to ±1–2 % H. Where
/// they disagree — the pelvis joint above the hip centres (1.4 % vs 6.4 % H) and the neck —
/// the table takes the middle.
pub mod proportions {
    pub const SHOULDER_Y: f64 = 0.825;
    pub const SHOULDER_X: f64 = 0.259 / 2.0 - 0.02;
    pub const ELBOW_Y: f64 = 0.665;
    pub const WRIST_Y: f64 = 0.517;
    pub const HIP_Y: f64 = 0.565;
    pub const HIP_X: f64 = 0.045;
    pub const PELVIS_Y: f64 = 0.600;
    pub const KNEE_Y: f64 = 0.306;
    pub const ANKLE_Y: f64 = 0.043;
    pub const TOE_Z: f64 = 0.152 * 0.7;
    pub const SPINE_Y: f64 = 0.66;
    pub const CHEST_Y: f64 = 0.755;
    pub const NECK_Y: f64 = 0.81;
    pub const HEAD_Y: f64 = 0.895;
    pub const CLAVICLE_X: f64 = 0.02;
    pub const CLAVICLE_Y: f64 = 0.79;
}

impl Actor {
    /// The standard adult of `height_m`, standing, from the proportions table.
    pub fn from_height(height_m: f64) -> Actor {
        use proportions::*;
        let h = height_m;
        let mut s = [DVec3::ZERO; JOINT_COUNT];
        let mut put = |j: Joint, x: f64, y: f64, z: f64| s[j.index()] = DVec3::new(x, y, z) * h;
        put(Joint::Pelvis, 0.0, PELVIS_Y, 0.0);
        put(Joint::Spine, 0.0, SPINE_Y, -0.01);
        put(Joint::Chest, 0.0, CHEST_Y, -0.01);
        put(Joint::Neck, 0.0, NECK_Y, -0.01);
        put(Joint::Head, 0.0, HEAD_Y, 0.0);
        for (sign, clav, sh, el, wr, hip, knee, ankle, toe) in [
            (
                1.0,
                Joint::LeftClavicle,
                Joint::LeftShoulder,
                Joint::LeftElbow,
                Joint::LeftWrist,
                Joint::LeftHip,
                Joint::LeftKnee,
                Joint::LeftAnkle,
                Joint::LeftToe,
            ),
            (
                -1.0,
                Joint::RightClavicle,
                Joint::RightShoulder,
                Joint::RightElbow,
                Joint::RightWrist,
                Joint::RightHip,
                Joint::RightKnee,
                Joint::RightAnkle,
                Joint::RightToe,
            ),
        ] {
            put(clav, sign * CLAVICLE_X, CLAVICLE_Y, 0.0);
            put(sh, sign * SHOULDER_X, SHOULDER_Y, -0.01);
            put(el, sign * SHOULDER_X, ELBOW_Y, -0.01);
            put(wr, sign * SHOULDER_X, WRIST_Y, -0.01);
            put(hip, sign * HIP_X, HIP_Y, 0.0);
            put(knee, sign * HIP_X, KNEE_Y, 0.0);
            put(ankle, sign * HIP_X, ANKLE_Y, 0.0);
            put(toe, sign * HIP_X, 0.012, TOE_Z);
        }
        Actor {
            name: format!("standard adult {height_m:.2} m"),
            height_m,
            standing: s,
        }
    }

    pub fn joint(&self, j: Joint) -> DVec3 {
        self.standing[j.index()]
    }

    pub fn read(path: &Path) -> Result<Actor> {
        crate::formats::json::read_document(path, Actor::from_json)
    }

    /// [`Actor::read`], with the names in the file it does not read ([`Actor::unknown_names`]).
    pub fn read_noting_unknown(path: &Path) -> Result<(Actor, Vec<String>)> {
        crate::formats::json::read_document(path, |v| {
            Actor::from_json(v).map(|a| (a, Actor::unknown_names(v)))
        })
    }

    pub fn from_json(v: &Value) -> std::result::Result<Actor, String> {
        Actor::parse(v, true)
    }

    /// An actor a calibration carries: the skeleton a fit made, read back as it was written.
    /// Not held to an actor file's standing posture (a fit of a poor standing can give one
    /// thigh 0.38 m and the other 0.52): a clip solved with it must re-solve with it, and a
    /// calibration file septet wrote must read.
    pub fn from_calibration_json(v: &Value) -> std::result::Result<Actor, String> {
        Actor::parse(v, false)
    }

    fn parse(v: &Value, as_designed: bool) -> std::result::Result<Actor, String> {
        if v.get("format").and_then(Value::as_str) != Some("septet-actor") {
            return Err("not a septet-actor file (\"format\" must be \"septet-actor\")".into());
        }
        crate::formats::json::version_one(v, "septet-actor")?;
        let joints = v
            .get("standing_joints")
            .and_then(Value::as_object)
            .ok_or("no \"standing_joints\" object")?;
        let mut given: PerJoint<Option<DVec3>> = [None; JOINT_COUNT];
        for (name, p) in joints {
            let Some(j) = Joint::from_name(name) else {
                continue;
            };
            let c = crate::formats::json::numbers::<3>(
                Some(p),
                &format!("standing_joints.{name}"),
                "[x, y, z]",
            )?;
            given[j.index()] = Some(DVec3::from_array(c));
        }
        let missing: Vec<&str> = Joint::REQUIRED_IN_ACTOR
            .iter()
            .filter(|j| given[j.index()].is_none())
            .map(|j| j.name())
            .collect();
        if !missing.is_empty() {
            let unknown: Vec<&str> = joints
                .keys()
                .filter(|n| Joint::from_name(n).is_none())
                .map(String::as_str)
                .collect();
            return Err(format!(
                "standing_joints lacks {}{}",
                missing.join(", "),
                match unknown.as_slice() {
                    [] => String::new(),
                    names => format!(
                        " (it has {}, which septet does not know: a misspelling?)",
                        names.join(", ")
                    ),
                }
            ));
        }
        let head_y = given[Joint::Head.index()].unwrap().y;
        let height_m = v
            .get("height_m")
            .and_then(Value::as_f64)
            .unwrap_or(head_y / proportions::HEAD_Y);
        if !(0.5..=2.6).contains(&height_m) {
            return Err(format!(
                "height_m {height_m} is not a human height in metres"
            ));
        }
        if !(0.5 * height_m..=1.5 * height_m).contains(&(head_y / proportions::HEAD_Y)) {
            return Err(format!(
                "the head stands {head_y} above the floor for a height of {height_m} m: are standing_joints in metres?"
            ));
        }
        let required = |j: Joint| given[j.index()].expect("required joints are there");
        if as_designed {
            standing_as_designed(&required, height_m)?;
        }
        let name = v
            .get("name")
            .and_then(Value::as_str)
            .unwrap_or("actor")
            .to_string();
        Ok(Actor {
            name,
            height_m,
            standing: complete_standing(&given, height_m),
        })
    }

    /// Names in an actor file septet does not read: top-level keys and joints it does not
    /// know (a misspelt optional joint or `height_m` is otherwise dropped without a word, and
    /// the calibration comes out different), as "standing_joints.chset".
    pub fn unknown_names(v: &Value) -> Vec<String> {
        const KEYS: [&str; 5] = ["format", "version", "name", "height_m", "standing_joints"];
        let mut names: Vec<String> = v
            .as_object()
            .into_iter()
            .flat_map(|o| o.keys())
            .filter(|k| !KEYS.contains(&k.as_str()))
            .cloned()
            .collect();
        if let Some(joints) = v.get("standing_joints").and_then(Value::as_object) {
            names.extend(
                joints
                    .keys()
                    .filter(|n| Joint::from_name(n).is_none())
                    .map(|n| format!("standing_joints.{n}")),
            );
        }
        names
    }

    pub fn to_json(&self) -> Value {
        let joints: serde_json::Map<String, Value> = Joint::ALL
            .iter()
            .map(|j| (j.name().to_string(), json!(round_mm(self.joint(*j)))))
            .collect();
        json!({ "format": "septet-actor", "version": 1, "name": self.name, "height_m": self.height_m, "standing_joints": joints })
    }

    pub fn write(&self, path: &Path) -> Result<()> {
        crate::atomic::write_json_atomic(path, &self.to_json())
    }
}

/// How far (m) one limb bone of an actor file may be from its other side's: a tape a couple
/// of centimetres off at each end makes a few centimetres (the bench's sweep puts joints 2 cm
/// RMS off: 7 cm at worst); a joint typed wrong makes tens.
const SIDES_APART_M: f64 = 0.12;

/// Whether an actor file's required joints stand as DESIGN.md's standing posture has them:
/// upright and facing +Z, arms hanging, each joint on its side and above the next one down,
/// left and right bones alike. A joint typed wrong (a wrist 5 m up, a knee half a metre out)
/// is named here: the calibration would blame the standing recording for it.
fn standing_as_designed(
    at: &dyn Fn(Joint) -> DVec3,
    height_m: f64,
) -> std::result::Result<(), String> {
    use Joint::*;
    let name = |j: Joint| format!("standing_joints.{}", j.name());
    for j in Joint::REQUIRED_IN_ACTOR {
        let p = at(j);
        if p.y < -0.1
            || p.y > 1.1 * height_m
            || p.x.abs() > 0.4 * height_m
            || p.z.abs() > 0.3 * height_m
        {
            return Err(format!(
                "{} is at [{:.2}, {:.2}, {:.2}] m, off a person {height_m:.2} m tall standing over the origin \
                 (metres, Y up, facing +Z)",
                name(j),
                p.x,
                p.y,
                p.z
            ));
        }
    }
    // Each chain from the top down: arms hang, legs stand.
    let chains: [&[Joint]; 5] = [
        &[Head, Neck, Pelvis],
        &[LeftShoulder, LeftElbow, LeftWrist],
        &[RightShoulder, RightElbow, RightWrist],
        &[LeftHip, LeftKnee, LeftAnkle],
        &[RightHip, RightKnee, RightAnkle],
    ];
    for chain in chains {
        for w in chain.windows(2) {
            if at(w[1]).y >= at(w[0]).y {
                return Err(format!(
                    "{} ({:.2} m up) is not below {} ({:.2} m): the standing posture has the \
                     arms hanging and the legs straight",
                    name(w[1]),
                    at(w[1]).y,
                    name(w[0]),
                    at(w[0]).y
                ));
            }
        }
    }
    for (l, r) in [(LeftShoulder, RightShoulder), (LeftHip, RightHip)] {
        if at(l).x <= at(r).x {
            return Err(format!(
                "{} is not to the left of {} (+X is the actor's left, facing +Z)",
                name(l),
                name(r)
            ));
        }
    }
    let bones = [
        (LeftShoulder, LeftElbow, RightShoulder, RightElbow),
        (LeftElbow, LeftWrist, RightElbow, RightWrist),
        (LeftHip, LeftKnee, RightHip, RightKnee),
        (LeftKnee, LeftAnkle, RightKnee, RightAnkle),
    ];
    for (a, b, c, d) in bones {
        let (left, right) = ((at(b) - at(a)).length(), (at(d) - at(c)).length());
        if (left - right).abs() > SIDES_APART_M {
            return Err(format!(
                "{} is {:.2} m from {}, {} {:.2} m from {}: no person's two sides \
                 differ by that much; check the one that is off",
                name(b),
                left,
                a.name(),
                name(d),
                right,
                c.name()
            ));
        }
    }
    Ok(())
}

fn round_mm(v: DVec3) -> [f64; 3] {
    [v.x, v.y, v.z].map(|c| (c * 1e5).round() / 1e5)
}

/// Fills the optional joints (spine, chest, clavicles, toes) the way the proportions table
/// places them relative to the required ones.
pub fn complete_standing(given: &PerJoint<Option<DVec3>>, height_m: f64) -> PerJoint<DVec3> {
    let g = |j: Joint| given[j.index()];
    let mut s = [DVec3::ZERO; JOINT_COUNT];
    for j in Joint::ALL {
        s[j.index()] = g(j).unwrap_or(DVec3::ZERO);
    }
    let pelvis = s[Joint::Pelvis.index()];
    let neck = s[Joint::Neck.index()];
    let chest = g(Joint::Chest).unwrap_or_else(|| pelvis.lerp(neck, 0.6));
    s[Joint::Chest.index()] = chest;
    s[Joint::Spine.index()] = g(Joint::Spine).unwrap_or_else(|| pelvis.lerp(chest, 0.5));
    for (clav, sh) in [
        (Joint::LeftClavicle, Joint::LeftShoulder),
        (Joint::RightClavicle, Joint::RightShoulder),
    ] {
        let shoulder = s[sh.index()];
        s[clav.index()] = g(clav).unwrap_or_else(|| {
            let mid = DVec3::new(neck.x, shoulder.y - 0.01 * height_m, neck.z);
            mid.lerp(shoulder, 0.15)
        });
    }
    for (toe, ankle) in [
        (Joint::LeftToe, Joint::LeftAnkle),
        (Joint::RightToe, Joint::RightAnkle),
    ] {
        let a = s[ankle.index()];
        s[toe.index()] = g(toe).unwrap_or_else(|| {
            DVec3::new(a.x, 0.012 * height_m, a.z + proportions::TOE_Z * height_m)
        });
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A misspelt optional joint or height is named, so it is not dropped without a word.
    #[test]
    fn names_it_does_not_read_are_listed() {
        let v = json!({"format": "septet-actor", "version": 1, "hieght_m": 1.7,
            "standing_joints": {"pelvis": [0, 1, 0], "chset": [0, 1.3, 0]}});
        assert_eq!(
            Actor::unknown_names(&v),
            vec!["hieght_m".to_string(), "standing_joints.chset".to_string()]
        );
        let text = include_str!("../sessions/demo/actor.json");
        let demo: Value = serde_json::from_str(text).unwrap();
        assert!(Actor::unknown_names(&demo).is_empty());
    }

    #[test]
    fn height_actor_has_human_proportions() {
        let a = Actor::from_height(1.75);
        let arm = (a.joint(Joint::LeftShoulder) - a.joint(Joint::LeftWrist)).length();
        assert!((0.5..0.65).contains(&arm), "arm {arm}");
        assert!(a.joint(Joint::LeftShoulder).x > 0.0, "left is +X");
        assert!(a.joint(Joint::Head).y > a.joint(Joint::Pelvis).y);
    }

    #[test]
    fn json_round_trip_and_missing_joints() {
        let a = Actor::from_height(1.6);
        let back = Actor::from_json(&a.to_json()).unwrap();
        for j in Joint::ALL {
            assert!((back.joint(j) - a.joint(j)).length() < 1e-4);
        }
        let mut v = a.to_json();
        v["standing_joints"]
            .as_object_mut()
            .unwrap()
            .remove("left_knee");
        assert!(Actor::from_json(&v).unwrap_err().contains("left_knee"));
    }

    /// A joint typed wrong is named in the actor file (the calibration blamed the standing
    /// recording: "the left arm is 174° from vertical"), and a misspelt name is shown.
    #[test]
    fn a_joint_typed_wrong_is_named() {
        let base = Actor::from_height(1.7).to_json();
        let with = |joint: &str, p: [f64; 3]| {
            let mut v = base.clone();
            v["standing_joints"][joint] = serde_json::json!(p);
            Actor::from_json(&v).unwrap_err()
        };
        let e = with("left_wrist", [0.17, 5.0, 0.0]);
        assert!(
            e.contains("standing_joints.left_wrist is at [0.17, 5.00"),
            "{e}"
        );
        let e = with("left_knee", [0.5, 0.53, 0.0]);
        assert!(e.contains("standing_joints.left_knee is 0.6"), "{e}");
        let e = with("left_elbow", [0.2, 1.5, 0.0]);
        assert!(e.contains("left_elbow (1.50 m up) is not below"), "{e}");
        let e = with("left_shoulder", [-0.3, 1.4, 0.0]);
        assert!(e.contains("left_shoulder is not to the left"), "{e}");
        let mut v = base.clone();
        let joints = v["standing_joints"].as_object_mut().unwrap();
        let knee = joints.remove("left_knee").unwrap();
        joints.insert("left_kneee".into(), knee);
        let e = Actor::from_json(&v).unwrap_err();
        assert!(e.contains("lacks left_knee (it has left_kneee"), "{e}");
        // As it is, and as a tape measures it (a couple of centimetres off), it stands.
        assert!(Actor::from_json(&base).is_ok());
    }

    #[test]
    fn centimetres_are_caught() {
        let mut v = Actor::from_height(1.7).to_json();
        for (_, p) in v["standing_joints"].as_object_mut().unwrap() {
            for c in p.as_array_mut().unwrap() {
                *c = json!(c.as_f64().unwrap() * 100.0);
            }
        }
        let e = Actor::from_json(&v).unwrap_err();
        assert!(e.contains("metres"), "{e}");
    }
}
