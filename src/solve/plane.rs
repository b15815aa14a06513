//! How each elbow and knee plane is chosen: from the sensor (default), from a pole vector, or
//! as close as possible to the previous frame — each with a swivel offset in degrees.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaneMode {
    /// The end effector's sensor orientation (eq 4): the forearm/shin direction.
    #[default]
    Sensor,
    /// A pole-vector heuristic: elbows point back, knees forward, relative to the trunk.
    Pole,
    /// The plane nearest to the previous frame's.
    Continuity,
}

impl PlaneMode {
    pub fn parse(s: &str) -> Option<PlaneMode> {
        Some(match s {
            "sensor" => PlaneMode::Sensor,
            "pole" => PlaneMode::Pole,
            "continuity" => PlaneMode::Continuity,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            PlaneMode::Sensor => "sensor",
            PlaneMode::Pole => "pole",
            PlaneMode::Continuity => "continuity",
        }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LimbPlane {
    pub mode: PlaneMode,
    /// Turn of the plane about the root–target line; positive moves the middle joint away
    /// from the body's midline.
    pub swivel_deg: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Limb {
    LeftArm,
    RightArm,
    LeftLeg,
    RightLeg,
}

impl Limb {
    pub const ALL: [Limb; 4] = [Limb::LeftArm, Limb::RightArm, Limb::LeftLeg, Limb::RightLeg];

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn name(self) -> &'static str {
        match self {
            Limb::LeftArm => "left_arm",
            Limb::RightArm => "right_arm",
            Limb::LeftLeg => "left_leg",
            Limb::RightLeg => "right_leg",
        }
    }

    pub fn parse(s: &str) -> Option<Limb> {
        Limb::ALL.into_iter().find(|l| l.name() == s)
    }

    /// +1 when a positive angle about the root→target axis moves the middle joint outward.
    pub fn swivel_sign(self) -> f64 {
        match self {
            Limb::LeftArm | Limb::RightLeg => 1.0,
            Limb::RightArm | Limb::LeftLeg => -1.0,
        }
    }

    pub fn is_arm(self) -> bool {
        matches!(self, Limb::LeftArm | Limb::RightArm)
    }
}

/// Parses `left_arm=pole:15` (mode, optional swivel degrees) as given on the command line.
pub fn parse_plane_arg(s: &str) -> Result<(Limb, LimbPlane), String> {
    let (limb, rest) = s.split_once('=').ok_or(format!(
        "'{s}': expected LIMB=MODE[:SWIVEL_DEG], e.g. left_arm=pole:15"
    ))?;
    let limb = Limb::parse(limb).ok_or(format!(
        "'{limb}': limbs are left_arm, right_arm, left_leg, right_leg"
    ))?;
    let (mode, swivel) = rest
        .split_once(':')
        .map_or((rest, None), |(m, d)| (m, Some(d)));
    let mode = PlaneMode::parse(mode).ok_or(format!(
        "'{mode}': plane modes are sensor, pole, continuity"
    ))?;
    let swivel_deg = match swivel {
        None => 0.0,
        Some(d) => d
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or(format!("'{d}': swivel must be degrees"))?,
    };
    // A swivel past a half turn is the same plane the other way round (and a typo more
    // likely than meant).
    if swivel_deg.abs() > 180.0 {
        return Err(format!(
            "'{s}': a swivel of {swivel_deg}° is past a half turn; give -180 to 180"
        ));
    }
    Ok((limb, LimbPlane { mode, swivel_deg }))
}

/// A limb's plane choice over frames `from..=to` of a clip (an edit the clip carries).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaneEdit {
    pub limb: Limb,
    pub plane: LimbPlane,
    pub from: usize,
    pub to: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_plane_arguments() {
        assert_eq!(
            parse_plane_arg("left_arm=pole:15").unwrap(),
            (
                Limb::LeftArm,
                LimbPlane {
                    mode: PlaneMode::Pole,
                    swivel_deg: 15.0
                }
            )
        );
        assert_eq!(
            parse_plane_arg("right_leg=continuity").unwrap().1.mode,
            PlaneMode::Continuity
        );
        assert!(parse_plane_arg("left_elbow=pole").is_err());
        assert!(parse_plane_arg("left_arm=magic").is_err());
        assert!(parse_plane_arg("left_arm=pole:x").is_err());
    }
}
