//! The seven sensor sites of DESIGN.md, which segment each rides, and the session's sensor
//! map (which device id is on which site, and whether a wrist/ankle sensor rides the hand/foot).

use crate::skeleton::Joint;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Site {
    Hip,
    Chest,
    Head,
    LeftWrist,
    RightWrist,
    LeftAnkle,
    RightAnkle,
}

pub const SITE_COUNT: usize = 7;

/// What a limb sensor is strapped to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mount {
    /// Forearm (wrist sensor) or shin (ankle sensor): the default.
    #[default]
    Proximal,
    /// Hand (wrist sensor) or foot (ankle sensor).
    Distal,
}

impl Site {
    pub const ALL: [Site; SITE_COUNT] = [
        Site::Hip,
        Site::Chest,
        Site::Head,
        Site::LeftWrist,
        Site::RightWrist,
        Site::LeftAnkle,
        Site::RightAnkle,
    ];

    pub fn index(self) -> usize {
        self as usize
    }

    /// The default device id (DESIGN.md table).
    pub fn default_id(self) -> u8 {
        self as u8 + 1
    }

    pub fn name(self) -> &'static str {
        match self {
            Site::Hip => "hip",
            Site::Chest => "chest",
            Site::Head => "head",
            Site::LeftWrist => "left wrist",
            Site::RightWrist => "right wrist",
            Site::LeftAnkle => "left ankle",
            Site::RightAnkle => "right ankle",
        }
    }

    /// The joint whose segment the sensor is rigid with, for a given mount: the segment of a
    /// joint is the bone that starts there (forearm = elbow's segment, shin = knee's).
    pub fn segment(self, mount: Mount) -> Joint {
        use Joint::*;
        match (self, mount) {
            (Site::Hip, _) => Pelvis,
            (Site::Chest, _) => Chest,
            (Site::Head, _) => Head,
            (Site::LeftWrist, Mount::Proximal) => LeftElbow,
            (Site::LeftWrist, Mount::Distal) => LeftWrist,
            (Site::RightWrist, Mount::Proximal) => RightElbow,
            (Site::RightWrist, Mount::Distal) => RightWrist,
            (Site::LeftAnkle, Mount::Proximal) => LeftKnee,
            (Site::LeftAnkle, Mount::Distal) => LeftAnkle,
            (Site::RightAnkle, Mount::Proximal) => RightKnee,
            (Site::RightAnkle, Mount::Distal) => RightAnkle,
        }
    }

    /// The joint the sensor sits next to (where an operator straps it).
    pub fn near_joint(self) -> Joint {
        use Joint::*;
        match self {
            Site::Hip => Pelvis,
            Site::Chest => Chest,
            Site::Head => Head,
            Site::LeftWrist => LeftWrist,
            Site::RightWrist => RightWrist,
            Site::LeftAnkle => LeftAnkle,
            Site::RightAnkle => RightAnkle,
        }
    }

    pub fn is_limb(self) -> bool {
        self.index() >= 3
    }
}

/// Which device sensor id is on which site, and how limb sensors are mounted.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SensorMap {
    /// Device id per site, in `Site::ALL` order.
    pub ids: [u8; SITE_COUNT],
    pub mounts: [Mount; SITE_COUNT],
}

impl Default for SensorMap {
    fn default() -> Self {
        SensorMap {
            ids: Site::ALL.map(Site::default_id),
            mounts: [Mount::Proximal; SITE_COUNT],
        }
    }
}

impl SensorMap {
    pub fn site_of(&self, id: u8) -> Option<Site> {
        Site::ALL.into_iter().find(|s| self.ids[s.index()] == id)
    }

    pub fn id(&self, site: Site) -> u8 {
        self.ids[site.index()]
    }

    pub fn mount(&self, site: Site) -> Mount {
        self.mounts[site.index()]
    }

    /// "sensor 5 (right wrist)".
    pub fn describe(&self, site: Site) -> String {
        format!("sensor {} ({})", self.id(site), site.name())
    }
}
