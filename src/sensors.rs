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

    /// The left wrist or ankle.
    pub fn is_left(self) -> bool {
        matches!(self, Site::LeftWrist | Site::LeftAnkle)
    }

    pub fn is_arm(self) -> bool {
        matches!(self, Site::LeftWrist | Site::RightWrist)
    }

    /// The site as files and the command line name it: `left_wrist`.
    pub fn key(self) -> &'static str {
        match self {
            Site::Hip => "hip",
            Site::Chest => "chest",
            Site::Head => "head",
            Site::LeftWrist => "left_wrist",
            Site::RightWrist => "right_wrist",
            Site::LeftAnkle => "left_ankle",
            Site::RightAnkle => "right_ankle",
        }
    }

    pub fn from_key(key: &str) -> Option<Site> {
        Site::ALL.into_iter().find(|s| s.key() == key)
    }
}

/// Which device sensor id is on which site, and how limb sensors are mounted.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SensorMap {
    /// Device id per site, in `Site::ALL` order.
    pub ids: [u8; SITE_COUNT],
    pub mounts: [Mount; SITE_COUNT],
}

/// Sensor ids in words: "sensor 9", "sensors 1, 2, 3".
pub fn ids_words(ids: &[u8]) -> String {
    let list: Vec<String> = ids.iter().map(u8::to_string).collect();
    format!(
        "sensor{} {}",
        if ids.len() == 1 { "" } else { "s" },
        list.join(", ")
    )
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
    /// The default ids with the limb sensors on the hands and feet.
    pub fn on_hands_and_feet() -> SensorMap {
        let mut map = SensorMap::default();
        for site in Site::ALL.into_iter().filter(|s| s.is_limb()) {
            map.mounts[site.index()] = Mount::Distal;
        }
        map
    }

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

    /// Parses `hip=1,chest=2,head=3,left_wrist=4,right_wrist=5,left_ankle=6,right_ankle=7`,
    /// each limb optionally `@hand` or `@foot` (or `@forearm`, `@shin`: the default); sites
    /// not named keep their default id.
    pub fn parse(spec: &str) -> Result<SensorMap, String> {
        let mut map = SensorMap::default();
        let mut named = [false; SITE_COUNT];
        for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (site, rest) = part.split_once('=').ok_or(format!(
                "'{part}': expected SITE=ID[@hand|@foot], e.g. left_wrist=4@hand"
            ))?;
            let site = Site::from_key(site).ok_or(format!(
                "'{site}': sites are {}",
                Site::ALL.map(Site::key).join(", ")
            ))?;
            let (id, on) = rest
                .split_once('@')
                .map_or((rest, None), |(i, o)| (i, Some(o)));
            let id: u8 = id
                .trim()
                .parse()
                .ok()
                .filter(|i| (1..=16).contains(i))
                .ok_or(format!("'{rest}': a sensor id is 1 to 16"))?;
            if named[site.index()] {
                // Said as it is, not as the clash the second id makes with the default map.
                return Err(format!(
                    "{} is given twice: give each site once",
                    site.key()
                ));
            }
            map.ids[site.index()] = id;
            named[site.index()] = true;
            if let Some(on) = on {
                map.mounts[site.index()] = Mount::parse(site, on)?;
            }
        }
        map.check()?;
        Ok(map)
    }

    /// The spec `parse` reads back.
    pub fn spec(&self) -> String {
        Site::ALL
            .iter()
            .map(|&s| {
                let on = match (s.is_limb(), self.mount(s)) {
                    (true, Mount::Distal) if s.is_arm() => "@hand",
                    (true, Mount::Distal) => "@foot",
                    _ => "",
                };
                format!("{}={}{on}", s.key(), self.id(s))
            })
            .collect::<Vec<_>>()
            .join(",")
    }

    /// Every site its own id.
    fn check(&self) -> Result<(), String> {
        for a in Site::ALL {
            for b in Site::ALL.iter().filter(|b| b.index() > a.index()) {
                if self.id(a) == self.id(*b) {
                    return Err(format!(
                        "sensor {} is given to both the {} and the {}",
                        self.id(a),
                        a.name(),
                        b.name()
                    ));
                }
            }
        }
        Ok(())
    }

    /// The map as a session's `"sensors"` gives it: a spec string, or an object of site →
    /// id or {"id": N, "on": "hand"}.
    pub fn from_json(v: &serde_json::Value) -> Result<SensorMap, String> {
        if let Some(spec) = v.as_str() {
            return SensorMap::parse(spec);
        }
        let obj = v
            .as_object()
            .ok_or("\"sensors\" must be a map of site to id, e.g. {\"left_wrist\": 4}")?;
        let mut parts = Vec::new();
        for (site, entry) in obj {
            let (id, on) = match entry {
                serde_json::Value::Number(n) => (n.as_u64(), None),
                serde_json::Value::Object(o) => (
                    o.get("id").and_then(serde_json::Value::as_u64),
                    o.get("on").and_then(serde_json::Value::as_str),
                ),
                _ => (None, None),
            };
            let id = id.ok_or(format!(
                "sensors.{site}: give an id, e.g. 4 or {{\"id\": 4, \"on\": \"hand\"}}"
            ))?;
            parts.push(match on {
                Some(on) => format!("{site}={id}@{on}"),
                None => format!("{site}={id}"),
            });
        }
        SensorMap::parse(&parts.join(","))
    }
}

impl Mount {
    fn parse(site: Site, on: &str) -> Result<Mount, String> {
        match (site.is_limb(), site.is_arm(), on) {
            (true, true, "forearm") | (true, false, "shin") => Ok(Mount::Proximal),
            (true, true, "hand") | (true, false, "foot") => Ok(Mount::Distal),
            _ => Err(format!(
                "'@{on}': the {} sensor rides {}",
                site.name(),
                if !site.is_limb() {
                    "its own segment only"
                } else if site.is_arm() {
                    "the forearm (default) or the hand"
                } else {
                    "the shin (default) or the foot"
                }
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sensor_map_reads_back_and_names_what_is_wrong() {
        let m = SensorMap::parse("left_wrist=5,right_wrist=4@hand").unwrap();
        assert_eq!(m.id(Site::LeftWrist), 5);
        assert_eq!(m.id(Site::RightWrist), 4);
        assert_eq!(m.mount(Site::RightWrist), Mount::Distal);
        assert_eq!(SensorMap::parse(&m.spec()).unwrap(), m);
        let v = serde_json::json!({"left_ankle": {"id": 7, "on": "foot"}, "right_ankle": 6});
        let j = SensorMap::from_json(&v).unwrap();
        assert_eq!(
            (j.id(Site::LeftAnkle), j.mount(Site::LeftAnkle)),
            (7, Mount::Distal)
        );
        assert!(
            SensorMap::parse("left_wrist=5")
                .unwrap_err()
                .contains("both")
        );
        assert_eq!(
            SensorMap::parse("hip=1,hip=2").unwrap_err(),
            "hip is given twice: give each site once"
        );
        assert!(
            SensorMap::parse("hip=1@hand")
                .unwrap_err()
                .contains("own segment")
        );
        assert!(
            SensorMap::parse("elbow=3")
                .unwrap_err()
                .contains("sites are")
        );
        assert!(SensorMap::parse("hip=17").unwrap_err().contains("1 to 16"));
    }
}
