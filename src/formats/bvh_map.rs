//! Which BVH joint is which canonical joint. Skeletons disagree on names ("LeftShoulder" is
//! the clavicle in one CMU release and the gleno-humeral joint in another) and on rest poses,
//! so the mapping is structural: names only say which side and which limb a chain is, and
//! within a limb the two longest consecutive bones are the upper and lower segments.

use super::bvh::Bvh;
use crate::skeleton::{JOINT_COUNT, Joint, PerJoint};

/// For one canonical joint: the BVH joint at its position, and the BVH joint whose world
/// rotation carries the segment that starts there (the last of a run of coincident joints).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mapped {
    pub position: usize,
    pub rotation: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct BvhMap {
    pub joints: PerJoint<Option<Mapped>>,
    /// BVH joints (by index) on the way from pelvis to chest, exclusive at both ends.
    pub spine_path: Vec<usize>,
    /// BVH joints from chest (exclusive) to head (inclusive).
    pub neck_path: Vec<usize>,
    /// The head chain's end site, if any: gives the head's up direction.
    pub head_end: Option<usize>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Limb {
    Arm,
    Leg,
    Head,
}

const ARM_WORDS: [&str; 14] = [
    "arm", "shoulder", "collar", "clavicle", "elbow", "hand", "wrist", "finger", "thumb", "index",
    "middle", "ring", "pinky", "clav",
];
const LEG_WORDS: [&str; 11] = [
    "leg", "thigh", "knee", "foot", "ankle", "toe", "hip", "shin", "calf", "upleg", "ball",
];
const HEAD_WORDS: [&str; 3] = ["head", "neck", "skull"];

fn side_of(name: &str) -> Option<Side> {
    let lower = name.to_ascii_lowercase();
    let bare = lower
        .rsplit([':', '|'])
        .next()
        .unwrap_or(&lower)
        .to_string();
    let original = name.rsplit([':', '|']).next().unwrap_or(name);
    let has_word_after = |rest: &str| {
        ARM_WORDS
            .iter()
            .chain(LEG_WORDS.iter())
            .any(|w| rest.starts_with(w))
    };
    let starts_upper_after = |c: char| {
        let mut it = original.chars();
        it.next() == Some(c)
            && it
                .next()
                .is_some_and(|n| n.is_ascii_uppercase() || n == '_' || n == '.')
    };
    let check = |word: &str, letter: char| {
        let l = letter.to_ascii_lowercase();
        bare.contains(word)
            || starts_upper_after(letter)
            || bare.ends_with(&format!("_{l}"))
            || bare.ends_with(&format!(".{l}"))
            || bare.starts_with(&format!("{l}_"))
            || bare.contains(&format!("_{l}_"))
            || (bare.starts_with(l) && has_word_after(&bare[1..]))
    };
    match (check("left", 'L'), check("right", 'R')) {
        (true, false) => Some(Side::Left),
        (false, true) => Some(Side::Right),
        _ => None,
    }
}

fn limb_of(name: &str) -> Option<Limb> {
    let lower = name.to_ascii_lowercase();
    if lower.ends_with("hips") || lower == "pelvis" || lower.ends_with("root") {
        return None;
    }
    if ARM_WORDS.iter().any(|w| lower.contains(w)) {
        return Some(Limb::Arm);
    }
    if LEG_WORDS.iter().any(|w| lower.contains(w)) {
        return Some(Limb::Leg);
    }
    if HEAD_WORDS.iter().any(|w| lower.contains(w)) {
        return Some(Limb::Head);
    }
    None
}

fn path_to_root(bvh: &Bvh, mut j: usize) -> Vec<usize> {
    let mut path = vec![j];
    while let Some(p) = bvh.joints[j].parent {
        path.push(p);
        j = p;
    }
    path.reverse();
    path
}

/// Deepest joint shared by two root paths.
fn common_ancestor(a: &[usize], b: &[usize]) -> Option<usize> {
    a.iter()
        .zip(b)
        .take_while(|(x, y)| x == y)
        .last()
        .map(|(x, _)| *x)
}

impl BvhMap {
    /// Maps `bvh`'s joints onto the canonical ones, or says why it cannot.
    pub fn build(bvh: &Bvh) -> Result<BvhMap, String> {
        let leaves: Vec<usize> = (0..bvh.joints.len())
            .filter(|&j| bvh.children(j).next().is_none())
            .collect();
        // Classify every leaf by the nearest joint on its path that names a limb.
        let mut chains: Vec<(Option<Side>, Limb, Vec<usize>)> = Vec::new();
        for &leaf in &leaves {
            let path = path_to_root(bvh, leaf);
            let mut class = None;
            for &j in path.iter().rev() {
                let name = &bvh.joints[j].name;
                let name = name.strip_suffix("_end").unwrap_or(name);
                if let Some(limb) = limb_of(name) {
                    class = Some((
                        if limb == Limb::Head {
                            None
                        } else {
                            side_of(name)
                        },
                        limb,
                    ));
                    break;
                }
            }
            if let Some((side, limb)) = class {
                chains.push((side, limb, path));
            }
        }
        let pick = |side: Option<Side>, limb: Limb| -> Result<Vec<usize>, String> {
            // Of several leaves (fingers, thumb), the one whose chain is longest in space.
            chains
                .iter()
                .filter(|(s, l, _)| *s == side && *l == limb)
                .max_by(|a, b| chain_length(bvh, &a.2).total_cmp(&chain_length(bvh, &b.2)))
                .map(|c| c.2.clone())
                .ok_or_else(|| {
                    let what = match (side, limb) {
                        (Some(Side::Left), Limb::Arm) => "left arm",
                        (Some(Side::Right), Limb::Arm) => "right arm",
                        (Some(Side::Left), Limb::Leg) => "left leg",
                        (Some(Side::Right), Limb::Leg) => "right leg",
                        _ => "head",
                    };
                    format!("cannot find the {what} in the BVH hierarchy (joint names give no side or limb)")
                })
        };
        let left_arm = pick(Some(Side::Left), Limb::Arm)?;
        let right_arm = pick(Some(Side::Right), Limb::Arm)?;
        let left_leg = pick(Some(Side::Left), Limb::Leg)?;
        let right_leg = pick(Some(Side::Right), Limb::Leg)?;
        let head = pick(None, Limb::Head)?;

        let pelvis = common_ancestor(&left_leg, &right_leg).ok_or("the legs share no joint")?;
        let chest = common_ancestor(&left_arm, &right_arm).ok_or("the arms share no joint")?;
        let pelvis_at = |path: &[usize]| path.iter().position(|&j| j == pelvis);
        let chest_at = |path: &[usize]| path.iter().position(|&j| j == chest);
        let (Some(pc), Some(cc)) = (pelvis_at(&left_arm), chest_at(&left_arm)) else {
            return Err("the arms do not hang from the spine above the pelvis".into());
        };
        if pc >= cc {
            return Err("the arms branch below the pelvis".into());
        }
        let mut joints: PerJoint<Option<Mapped>> = [None; JOINT_COUNT];
        let mut set = |j: Joint, m: Mapped| joints[j.index()] = Some(m);
        set(
            Joint::Pelvis,
            Mapped {
                position: pelvis,
                rotation: pelvis,
            },
        );
        set(
            Joint::Chest,
            Mapped {
                position: chest,
                rotation: chest,
            },
        );

        // Spine: the first joint of the chain from the pelvis to the chest. Like the neck, it
        // may sit on the pelvis (CMU's LowerBack on Hips): then it is rigid with the pelvis, as
        // in the canonical skeleton, and the joints above it bend the back.
        let spine_path: Vec<usize> = left_arm[pc + 1..cc].to_vec();
        if let Some(&j) = spine_path.first() {
            set(
                Joint::Spine,
                Mapped {
                    position: j,
                    rotation: j,
                },
            );
        }

        // Neck and head along the head chain above the chest.
        let hc = head
            .iter()
            .position(|&j| j == chest)
            .ok_or("the head does not hang from the chest")?;
        let above: Vec<usize> = head[hc + 1..]
            .iter()
            .copied()
            .filter(|&j| !bvh.joints[j].is_end_site)
            .collect();
        let head_end = head.last().copied().filter(|&j| bvh.joints[j].is_end_site);
        let head_joint = above
            .iter()
            .rposition(|&j| bvh.joints[j].name.to_ascii_lowercase().contains("head"))
            .or(above.len().checked_sub(1))
            .ok_or("no head joint above the chest")?;
        // The neck is where the neck chain leaves the chest, even where that joint sits on the
        // chest (CMU's Neck on Spine1): it is then rigid with the chest, as the canonical
        // skeleton has it, and the joints above it turn the whole neck.
        let neck_joint = 0;
        let head_path_start = hc + 1;
        let head_k = head_path_start + index_in(&head[head_path_start..], above[head_joint]);
        let neck_k = head_path_start + index_in(&head[head_path_start..], above[neck_joint]);
        // The neck segment is moved by the parent of the head joint; the head by itself.
        set(
            Joint::Neck,
            Mapped {
                position: head[neck_k],
                rotation: head[head_k - 1].max(head[neck_k]),
            },
        );
        set(
            Joint::Head,
            Mapped {
                position: head[head_k],
                rotation: head[head_k],
            },
        );
        let neck_path = head
            [hc + 1..=head_path_start + index_in(&head[head_path_start..], above[head_joint])]
            .to_vec();

        for (path, [clav, sh, el, wr]) in [
            (
                &left_arm,
                [
                    Joint::LeftClavicle,
                    Joint::LeftShoulder,
                    Joint::LeftElbow,
                    Joint::LeftWrist,
                ],
            ),
            (
                &right_arm,
                [
                    Joint::RightClavicle,
                    Joint::RightShoulder,
                    Joint::RightElbow,
                    Joint::RightWrist,
                ],
            ),
        ] {
            let start = path.iter().position(|&j| j == chest).unwrap();
            let limb = map_limb(bvh, path, start).ok_or("an arm has fewer than two bones")?;
            set(sh, limb.root);
            set(el, limb.middle);
            set(wr, limb.end);
            if let Some(c) = limb.before_root {
                set(clav, c);
            }
        }
        for (path, [hip, knee, ankle, toe]) in [
            (
                &left_leg,
                [
                    Joint::LeftHip,
                    Joint::LeftKnee,
                    Joint::LeftAnkle,
                    Joint::LeftToe,
                ],
            ),
            (
                &right_leg,
                [
                    Joint::RightHip,
                    Joint::RightKnee,
                    Joint::RightAnkle,
                    Joint::RightToe,
                ],
            ),
        ] {
            let start = path.iter().position(|&j| j == pelvis).unwrap();
            let limb = map_limb(bvh, path, start).ok_or("a leg has fewer than two bones")?;
            set(hip, limb.root);
            set(knee, limb.middle);
            set(ankle, limb.end);
            if let Some(t) = limb.after_end {
                set(toe, t);
            }
        }
        Ok(BvhMap {
            joints,
            spine_path,
            neck_path,
            head_end,
        })
    }

    pub fn get(&self, j: Joint) -> Option<Mapped> {
        self.joints[j.index()]
    }
}

fn index_in(path: &[usize], j: usize) -> usize {
    path.iter().position(|&x| x == j).unwrap_or(0)
}

fn chain_length(bvh: &Bvh, path: &[usize]) -> f64 {
    path.iter()
        .skip(1)
        .map(|&j| bvh.joints[j].offset.length())
        .sum()
}

/// The joint at `path[places[i]]`, with the joint whose rotation moves the bone from that
/// place to the next one: the parent of the next place's joint (zero-offset joints in between
/// all sit at this place). The last place rotates as itself.
fn place(path: &[usize], places: &[usize], i: usize) -> Mapped {
    let position = path[places[i]];
    let rotation = places.get(i + 1).map_or(position, |&next| path[next - 1]);
    Mapped { position, rotation }
}

struct LimbMap {
    before_root: Option<Mapped>,
    root: Mapped,
    middle: Mapped,
    end: Mapped,
    after_end: Option<Mapped>,
}

/// Within a limb path (from the trunk joint at `start` to a leaf), the upper and lower segments
/// are the two longest consecutive bones.
/// Names of middle joints (elbow, knee) in the skeletons people export.
const MIDDLE_WORDS: [&str; 10] = [
    "elbow",
    "forearm",
    "lowerarm",
    "lower_arm",
    "lowarm",
    "knee",
    "lowerleg",
    "lower_leg",
    "shin",
    "calf",
];

fn is_middle_name(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    MIDDLE_WORDS.iter().any(|w| lower.contains(w))
        || (lower.ends_with("leg")
            && !lower.ends_with("upleg")
            && !lower.ends_with("upperleg")
            && !lower.ends_with("thighleg"))
}

fn map_limb(bvh: &Bvh, path: &[usize], start: usize) -> Option<LimbMap> {
    // Distinct places along the path: indices into `path` where a new position begins.
    let mut places = vec![start];
    for (k, &j) in path.iter().enumerate().skip(start + 1) {
        if bvh.joints[j].offset.length() > 1e-9 {
            places.push(k);
        }
    }
    let len = |a: usize| bvh.joints[path[places[a + 1]]].offset.length();
    let pairs = places.len().saturating_sub(2);
    // First choice: a middle joint named as such, with a place before and after it.
    let named = (1..=pairs).find(|&m| {
        let k = places[m];
        (k..path.len())
            .take_while(|&i| i == k || bvh.joints[path[i]].offset.length() < 1e-9)
            .any(|i| is_middle_name(&bvh.joints[path[i]].name))
    });
    // Otherwise: the last pair of consecutive bones nearly as long as the longest pair (a
    // clavicle plus upper arm can outdo the upper arm plus forearm by a little, never by much).
    let longest = (0..pairs).map(|a| len(a) + len(a + 1)).fold(0.0, f64::max);
    let a = match named {
        Some(m) => m - 1,
        None => (0..pairs)
            .rev()
            .find(|&a| len(a) + len(a + 1) >= 0.85 * longest && longest > 0.0)?,
    };
    let at = |i: usize| place(path, &places, i);
    Some(LimbMap {
        before_root: (a >= 1).then(|| at(a - 1)),
        root: at(a),
        middle: at(a + 1),
        end: at(a + 2),
        after_end: (a + 3 < places.len()).then(|| at(a + 3)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sides_from_common_naming_schemes() {
        for n in [
            "LeftArm",
            "LHipJoint",
            "Hand_L",
            "lhand",
            "mixamorig:LeftForeArm",
            "l_elbow",
            "UpperArm.L",
        ] {
            assert_eq!(side_of(n), Some(Side::Left), "{n}");
        }
        for n in ["RightUpLeg", "RThumb", "Foot_R", "rhand", "r_knee"] {
            assert_eq!(side_of(n), Some(Side::Right), "{n}");
        }
        for n in ["Hips", "Spine1", "LowerBack", "Neck", "Head", "lowerneck"] {
            assert_eq!(side_of(n), None, "{n}");
        }
    }

    fn map_of(file: &str) -> (Bvh, BvhMap) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../shared/mocap")
            .join(file);
        let bvh = Bvh::read(&path).unwrap();
        let map = BvhMap::build(&bvh).unwrap();
        (bvh, map)
    }

    fn name(b: &Bvh, m: &BvhMap, j: Joint) -> String {
        b.joints[m.get(j).unwrap().position].name.clone()
    }

    #[test]
    fn maps_three_real_skeletons() {
        let (b, m) = map_of("cmu_mb/02_01.bvh");
        assert_eq!(name(&b, &m, Joint::LeftShoulder), "LeftArm");
        // LeftShoulder sits on Spine1 (zero offset): same place, and it carries the clavicle.
        assert_eq!(
            b.joints[m.get(Joint::LeftClavicle).unwrap().rotation].name,
            "LeftShoulder"
        );
        assert_eq!(name(&b, &m, Joint::RightWrist), "RightHand");
        assert_eq!(name(&b, &m, Joint::LeftHip), "LeftUpLeg");
        assert_eq!(name(&b, &m, Joint::RightAnkle), "RightFoot");
        assert_eq!(name(&b, &m, Joint::Head), "Head");

        let (b, m) = map_of("cmu_max/131_01.bvh");
        assert_eq!(name(&b, &m, Joint::LeftShoulder), "LeftShoulder");
        assert_eq!(name(&b, &m, Joint::LeftElbow), "LeftElbow");
        assert_eq!(name(&b, &m, Joint::LeftHip), "LeftHip");
        assert_eq!(name(&b, &m, Joint::Neck), "lowerneck"); // sits on Chest2

        let (b, m) = map_of("bandai_namco/dataset-1_walk_normal_001.bvh");
        assert_eq!(name(&b, &m, Joint::Pelvis), "Hips");
        assert_eq!(name(&b, &m, Joint::LeftShoulder), "UpperArm_L");
        assert_eq!(name(&b, &m, Joint::LeftClavicle), "Shoulder_L");
        assert_eq!(name(&b, &m, Joint::RightKnee), "LowerLeg_R");
        assert_eq!(name(&b, &m, Joint::RightToe), "Toes_R");
    }
}
