//! BVH import: a clip from any BVH the mapping understands, on the canonical skeleton, so
//! clips from other tools can be previewed and edited. The rest pose is the standing posture:
//! the file's own rest pose when it already stands (septet's own BVH), else one built from the
//! first frame. Each canonical joint turns as the BVH joint that carries its segment; the
//! chains the canonical skeleton folds into one bone (spine, neck) are aimed at their ends.

use super::Clip;
use crate::error::Result;
use crate::formats::bvh_clip::{BvhClip, BvhPose};
use crate::math::rotation_arc;
use crate::skeleton::{JOINT_COUNT, Joint, PerJoint, Pose, Skeleton};
use glam::{DQuat, DVec3};
use std::path::Path;

/// How a BVH's units were read, in words: "read at 0.01 m a unit (cm)".
fn read_at(src: &BvhClip) -> String {
    format!(
        "read at {} m a unit ({})",
        src.scale,
        if src.unit_name == "given" {
            "--units"
        } else {
            src.unit_name
        }
    )
}

/// The end of a units refusal: what to do.
const OTHER_UNITS: &str =
    "so the file is in other units; give import --units (m, cm, mm, in, cmu or metres per unit)";

/// The shortest figure an import takes (m): a small child is twice as tall.
const LEAST_HEIGHT_M: f64 = 0.4;

/// Bones aimed at their (single) child's true place on import.
const AIMED: [(Joint, Joint); 10] = [
    (Joint::Spine, Joint::Chest),
    (Joint::Neck, Joint::Head),
    (Joint::LeftShoulder, Joint::LeftElbow),
    (Joint::LeftElbow, Joint::LeftWrist),
    (Joint::RightShoulder, Joint::RightElbow),
    (Joint::RightElbow, Joint::RightWrist),
    (Joint::LeftHip, Joint::LeftKnee),
    (Joint::LeftKnee, Joint::LeftAnkle),
    (Joint::RightHip, Joint::RightKnee),
    (Joint::RightKnee, Joint::RightAnkle),
];

/// How a BVH file is read in.
#[derive(Clone, Copy, Debug, Default)]
pub struct ImportOptions {
    /// Metres per file unit; None guesses from the figure's proportions (and says so).
    pub metres_per_unit: Option<f64>,
}

/// The actor's height from the joints the file gives: head over ankle, by the proportions
/// an actor file's missing joints are estimated with (1.7 m when the file lacks either).
fn height_of(given: &PerJoint<Option<DVec3>>) -> f64 {
    use crate::actor::proportions::{ANKLE_Y, HEAD_Y};
    let y = |j: Joint| given[j.index()].map(|p| p.y);
    match (y(Joint::Head), y(Joint::LeftAnkle).or(y(Joint::RightAnkle))) {
        (Some(head), Some(ankle)) if head > ankle => (head - ankle) / (HEAD_Y - ANKLE_Y),
        _ => 1.7,
    }
}

/// Every canonical joint of a pose: the file's, and the rest estimated as an actor file's are
/// for an actor of `height_m`.
fn canonical(src: &BvhClip, p: &BvhPose, height_m: f64) -> PerJoint<DVec3> {
    crate::actor::complete_standing(&src.mapped_joints(p), height_m)
}

fn stands(src: &BvhClip, p: &BvhPose, height_m: f64) -> bool {
    let c = canonical(src, p, height_m);
    let dir = |a: Joint, b: Joint| (c[b.index()] - c[a.index()]).normalize_or_zero();
    [
        (Joint::LeftShoulder, Joint::LeftWrist),
        (Joint::RightShoulder, Joint::RightWrist),
        (Joint::LeftHip, Joint::LeftAnkle),
        (Joint::RightHip, Joint::RightAnkle),
    ]
    .iter()
    .all(|&(a, b)| dir(a, b).dot(-DVec3::Y) > 0.985)
        && dir(Joint::Pelvis, Joint::Head).dot(DVec3::Y) > 0.985
}

/// What an import made, in words for stderr: the units it read the file in.
pub fn units_words(clip: &Clip) -> String {
    let units = clip
        .extra
        .get("imported_from")
        .and_then(|v| v.get("units"))
        .and_then(|v| v.as_str())
        .unwrap_or("given");
    if units == "given" {
        "in the units given".into()
    } else {
        format!(
            "read as {units} (guessed from the figure's proportions; give --units if it is in other units)"
        )
    }
}

/// What the BVH reader warned of (a `Frames:` count that disagrees with the rows).
pub fn warnings(clip: &Clip) -> Vec<String> {
    clip.extra
        .get("imported_from")
        .and_then(|v| v.get("warnings"))
        .and_then(|v| v.as_array())
        .into_iter()
        .flatten()
        .filter_map(|w| w.as_str().map(String::from))
        .collect()
}

/// Reads a BVH clip onto the canonical skeleton (the file's own world frame and timing).
pub fn import_bvh(path: &Path, opt: &ImportOptions) -> Result<Clip> {
    let src = BvhClip::open(path, opt.metres_per_unit)?;
    let rest = {
        let (pos, rot) = src.bvh.world_with(|j| {
            let (t, _) = src.bvh.local(j, 0);
            let off = if src.bvh.joints[j].parent.is_none() {
                t
            } else {
                src.bvh.joints[j].offset
            };
            (off * src.scale, DQuat::IDENTITY)
        });
        BvhPose { pos, rot }
    };
    let height_m = height_of(&src.mapped_joints(&rest));
    let standing = if stands(&src, &rest, height_m) {
        rest
    } else {
        src.standing_pose(0)
    };
    let height_m = height_of(&src.mapped_joints(&standing));
    // Canonical standing joints; the clip keeps the file's own world frame.
    let st = canonical(&src, &standing, height_m);
    let skeleton = Skeleton::from_standing(&st);
    // Bones no body has: the file's units are not the ones it was read in. Said of the BVH,
    // before every frame is converted (the clip writer refused it, naming the clip).
    let longest = Joint::ALL
        .into_iter()
        .map(|j| (j, skeleton.offset(j).abs().max_element()))
        .max_by(|a, b| a.1.total_cmp(&b.1));
    if let Some((joint, reach)) =
        longest.filter(|(_, r)| !r.is_finite() || *r > super::MOST_OFFSET_M)
    {
        return Err(crate::error::Error::file(
            path,
            format!(
                "{}, its {} joint lies {reach:.1} m from where it hangs: no body is that size, {OTHER_UNITS}",
                read_at(&src),
                joint.name()
            ),
        ));
    }
    // A figure no taller than a cat: read in units too small (millimetres given for
    // centimetres made a walker 2 cm tall, imported in silence).
    if height_m.is_finite() && height_m < LEAST_HEIGHT_M {
        return Err(crate::error::Error::file(
            path,
            format!(
                "{}, the figure stands {:.1} cm tall: no body is that small, {OTHER_UNITS}",
                read_at(&src),
                height_m * 100.0
            ),
        ));
    }
    let map = &src.map;
    let frames = (0..src.frame_count())
        .map(|f| {
            let pose = src.pose(f);
            let pos = canonical(&src, &pose, height_m);
            let mut world = [DQuat::IDENTITY; JOINT_COUNT];
            for j in Joint::ALL {
                if let Some(m) = map.get(j) {
                    world[j.index()] =
                        (pose.rot[m.rotation] * standing.rot[m.rotation].conjugate()).normalize();
                } else if let Some(p) = j.parent() {
                    world[j.index()] = world[p.index()];
                }
            }
            // Where the canonical skeleton folds several file joints into one bone (spine, neck,
            // a hip that moves on the pelvis), aim each bone from where forward kinematics puts
            // it at its child's true place, top down, so errors do not add up along a limb.
            let mut fk = [DVec3::ZERO; JOINT_COUNT];
            fk[0] = pos[0];
            for j in Joint::ALL.into_iter().skip(1) {
                let p = j.parent().unwrap();
                fk[j.index()] = fk[p.index()] + world[p.index()] * skeleton.offset(j);
                if let Some(child) = AIMED.iter().find(|(a, _)| *a == j).map(|(_, c)| *c) {
                    let from = world[j.index()] * skeleton.offset(child);
                    let to = pos[child.index()] - fk[j.index()];
                    if to.length() > 1e-6 && from.length() > 1e-6 {
                        let turn = rotation_arc(from, to);
                        // The turn carries the joint's subtree; its children keep their own.
                        world[j.index()] = (turn * world[j.index()]).normalize();
                    }
                }
            }
            Pose::from_world_rotations(pos[Joint::Pelvis.index()], &world)
        })
        .collect();
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "imported".into());
    let mut clip = Clip::new(&name, src.fps(), skeleton, frames);
    clip.extra.insert(
        "imported_from".into(),
        serde_json::json!({ "bvh": path.display().to_string(), "units": src.unit_name, "warnings": src.bvh.warnings }),
    );
    Ok(clip)
}
