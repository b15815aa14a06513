//! Device strings: `flock:/dev/ttyUSB0@115200[,birds=7][,ert][,conjugate][,scale=36|72]
//! [,hemisphere=+x|-x|+y|-y|+z|-z]`, `fastrak:/dev/ttyS0@115200[,binary][,stations=N]
//! [,hemisphere=…]`, `liberty:…` (the same options),
//! `csv:/dev/ttyACM0@115200`, `csv:-` (stdin).

#[derive(Clone, Debug, PartialEq)]
pub enum Protocol {
    Flock(FlockOptions),
    Fastrak(PolhemusOptions),
    Liberty(PolhemusOptions),
    Csv,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolhemusOptions {
    pub binary: bool,
    /// How many stations the host enables and configures (1, 2, …).
    pub stations: u8,
    /// Hemisphere axis (0 x, 1 y, 2 z) and sign.
    pub hemisphere: (usize, bool),
}

impl Default for PolhemusOptions {
    fn default() -> Self {
        PolhemusOptions {
            binary: false,
            stations: 7,
            hemisphere: (0, true),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlockOptions {
    pub birds: u8,
    pub ert: bool,
    pub conjugate: bool,
    /// Position full scale, inches: 36 or 72 (144 with an ERT).
    pub scale_in: f64,
    /// Hemisphere axis (0 x, 1 y, 2 z) and sign.
    pub hemisphere: (usize, bool),
}

impl Default for FlockOptions {
    fn default() -> Self {
        FlockOptions {
            birds: 7,
            ert: false,
            conjugate: false,
            scale_in: 36.0,
            hemisphere: (0, true),
        }
    }
}

impl FlockOptions {
    pub fn full_scale(&self) -> f64 {
        if self.ert { 144.0 } else { self.scale_in }
    }

    /// FBB address of bird k (0-based): 1.. or, with an ERT at 1, 2..
    pub fn address(&self, k: u8) -> u8 {
        k + 1 + self.ert as u8
    }

    /// Sensor id of an FBB address (the first bird is sensor 1).
    pub fn sensor(&self, address: u8) -> Option<u8> {
        let first = 1 + self.ert as u8;
        (address >= first && address < first + self.birds).then(|| address - first + 1)
    }

    /// HEMISPHERE command bytes (axis, sign) as the manual's table lists them, in the bird's
    /// frame (x forward, y right, z down): forward 00 00, aft 00 01, right 06 00, left 06 01,
    /// lower 0C 00, upper 0C 01.
    pub fn hemisphere_bytes(&self) -> [u8; 2] {
        let (axis, positive) = self.hemisphere;
        let axis_byte = [0x00, 0x06, 0x0C][axis.min(2)];
        [axis_byte, if positive { 0x00 } else { 0x01 }]
    }

    pub fn hemisphere_from_bytes(b: [u8; 2]) -> (usize, bool) {
        let axis = match b[0] {
            0x06 => 1,
            0x0C => 2,
            _ => 0,
        };
        (axis, b[1] == 0x00)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct DeviceSpec {
    pub protocol: Protocol,
    /// Serial port path, or "-" for stdin (csv only).
    pub path: String,
    pub baud: u32,
}

impl DeviceSpec {
    pub fn parse(s: &str) -> Result<DeviceSpec, String> {
        let usage = "expected e.g. flock:/dev/ttyUSB0@115200,birds=7 or csv:-";
        let (kind, rest) = s.split_once(':').ok_or(format!("device '{s}': {usage}"))?;
        let mut parts = rest.split(',');
        let port = parts.next().unwrap_or("");
        let (path, baud) = match port.rsplit_once('@') {
            Some((p, b)) => (
                p.to_string(),
                b.parse::<u32>()
                    .map_err(|_| format!("device '{s}': baud rate '{b}' is not a number"))?,
            ),
            None => (port.to_string(), 115_200),
        };
        if path.is_empty() {
            return Err(format!("device '{s}': no port path ({usage})"));
        }
        if ![
            9600, 19_200, 38_400, 57_600, 115_200, 230_400, 460_800, 921_600,
        ]
        .contains(&baud)
        {
            return Err(format!("device '{s}': {baud} is not a serial baud rate"));
        }
        let opts: Vec<&str> = parts.collect();
        let protocol = match kind {
            "flock" => {
                let mut f = FlockOptions::default();
                for o in opts {
                    let (k, v) = o.split_once('=').map_or((o, None), |(k, v)| (k, Some(v)));
                    match (k, v) {
                        ("birds", Some(n)) => {
                            f.birds = n
                                .parse()
                                .ok()
                                .filter(|n| (1..=13).contains(n))
                                .ok_or(format!("device '{s}': birds={n}: 1 to 13"))?
                        }
                        ("ert", None) => f.ert = true,
                        ("conjugate", None) => f.conjugate = true,
                        ("scale", Some("36")) => f.scale_in = 36.0,
                        ("scale", Some("72")) => f.scale_in = 72.0,
                        ("hemisphere", Some(h)) => f.hemisphere = parse_hemisphere(s, h)?,
                        _ => {
                            return Err(format!(
                                "device '{s}': unknown option '{o}' (birds=N, ert, conjugate, scale=36|72, hemisphere=±x|±y|±z)"
                            ));
                        }
                    }
                }
                Protocol::Flock(f)
            }
            "fastrak" | "liberty" => {
                let mut p = PolhemusOptions::default();
                for o in opts {
                    match o.split_once('=') {
                        None if o == "binary" => p.binary = true,
                        Some(("stations", n)) => {
                            p.stations = n
                                .parse()
                                .ok()
                                .filter(|n| (1..=16).contains(n))
                                .ok_or(format!("device '{s}': stations={n}: 1 to 16"))?
                        }
                        Some(("hemisphere", h)) => p.hemisphere = parse_hemisphere(s, h)?,
                        _ => {
                            return Err(format!(
                                "device '{s}': unknown option '{o}' (binary, stations=N, hemisphere=±x|±y|±z)"
                            ));
                        }
                    }
                }
                if kind == "fastrak" {
                    Protocol::Fastrak(p)
                } else {
                    Protocol::Liberty(p)
                }
            }
            "csv" => {
                if let Some(o) = opts.first() {
                    return Err(format!("device '{s}': csv takes no option '{o}'"));
                }
                Protocol::Csv
            }
            _ => {
                return Err(format!(
                    "device '{s}': unknown kind '{kind}' (flock, fastrak, liberty, csv)"
                ));
            }
        };
        if path == "-" && protocol != Protocol::Csv {
            return Err(format!("device '{s}': only csv can read stdin"));
        }
        Ok(DeviceSpec {
            protocol,
            path,
            baud,
        })
    }
}

/// `+x`, `-x`, `+y`, `-y`, `+z` or `-z`: axis (0 x, 1 y, 2 z) and sign.
fn parse_hemisphere(device: &str, h: &str) -> Result<(usize, bool), String> {
    let axis = match h.trim_start_matches(['+', '-']) {
        "x" => 0,
        "y" => 1,
        "z" => 2,
        _ => {
            return Err(format!(
                "device '{device}': hemisphere={h}: use +x, -x, +y, -y, +z or -z"
            ));
        }
    };
    if !h.starts_with(['+', '-']) {
        return Err(format!(
            "device '{device}': hemisphere={h}: give a sign, e.g. -x"
        ));
    }
    Ok((axis, h.starts_with('+')))
}

/// The hemisphere (axis, positive side, as device options hold it) that keeps the given
/// positions (device frame) farthest on its side (where none keeps them all, the one the
/// fewest lie across), and how far the nearest one is inside it
/// (m; negative when some lie on the other side, where a Flock or a Polhemus reports them
/// mirrored through the transmitter). None for no positions.
pub fn hemisphere_holding(positions: &[glam::DVec3]) -> Option<((usize, bool), f64)> {
    if positions.is_empty() {
        return None;
    }
    // One pass a hemisphere: the nearest sample's depth (negative across the plane), how
    // many lie across, and how deep the nearest of the rest is.
    let split = |(axis, positive): (usize, bool)| {
        let sign = if positive { 1.0 } else { -1.0 };
        positions.iter().map(|p| p[axis] * sign).fold(
            (f64::INFINITY, 0usize, f64::INFINITY),
            |(margin, across, held), d| {
                if d < 0.0 {
                    (margin.min(d), across + 1, held)
                } else {
                    (margin.min(d), across, held.min(d))
                }
            },
        )
    };
    // Where none holds every sample, the one the fewest lie across: judged by its worst
    // sample alone, a take with a few hemisphere flips (mirrored readings) was told a
    // hemisphere half of it lies across.
    (0..3)
        .flat_map(|axis| [(axis, true), (axis, false)])
        .map(|h| (h, split(h)))
        .min_by(|(_, a), (_, b)| a.1.cmp(&b.1).then(b.2.total_cmp(&a.2)))
        .map(|(h, (margin, _, _))| (h, margin))
}

/// A hemisphere as device strings name it (`+x` … `-z`): what `hemisphere=` reads back.
pub fn hemisphere_name((axis, positive): (usize, bool)) -> String {
    format!(
        "{}{}",
        if positive { "+" } else { "-" },
        ["x", "y", "z"][axis.min(2)]
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A take in the +x hemisphere with a few mirrored samples (hemisphere flips) is told
    /// +x: judged by its worst sample alone it was told +z, which half the take lies across.
    #[test]
    fn a_few_mirrored_samples_do_not_choose_the_hemisphere() {
        use glam::DVec3;
        let mut positions: Vec<DVec3> = (0..100)
            .map(|k| DVec3::new(0.5 + 0.01 * k as f64, 0.3, -0.4 + 0.008 * k as f64))
            .collect();
        assert_eq!(hemisphere_holding(&positions).unwrap().0, (0, true));
        positions.extend([-positions[3], -positions[40]]);
        let ((axis, positive), margin) = hemisphere_holding(&positions).unwrap();
        assert_eq!((axis, positive), (0, true), "+x, two samples across");
        assert!(margin < 0.0);
    }

    #[test]
    fn hemisphere_bytes_follow_the_manuals_table() {
        let bytes = |h: &str| {
            let Protocol::Flock(f) = DeviceSpec::parse(&format!("flock:/dev/x,hemisphere={h}"))
                .unwrap()
                .protocol
            else {
                panic!()
            };
            f.hemisphere_bytes()
        };
        // Forward, aft, right, left, lower, upper (the bird's z points down).
        assert_eq!(bytes("+x"), [0x00, 0x00]);
        assert_eq!(bytes("-x"), [0x00, 0x01]);
        assert_eq!(bytes("+y"), [0x06, 0x00]);
        assert_eq!(bytes("-y"), [0x06, 0x01]);
        assert_eq!(bytes("+z"), [0x0C, 0x00]);
        assert_eq!(bytes("-z"), [0x0C, 0x01]);
        for b in [
            [0x00, 0x00],
            [0x00, 0x01],
            [0x06, 0x00],
            [0x06, 0x01],
            [0x0C, 0x00],
            [0x0C, 0x01],
        ] {
            let f = FlockOptions {
                hemisphere: FlockOptions::hemisphere_from_bytes(b),
                ..FlockOptions::default()
            };
            assert_eq!(f.hemisphere_bytes(), b);
        }
    }

    #[test]
    fn parses_the_documented_forms() {
        let d = DeviceSpec::parse(
            "flock:/dev/ttyUSB0@115200,birds=7,ert,conjugate,scale=72,hemisphere=-x",
        )
        .unwrap();
        assert_eq!(d.path, "/dev/ttyUSB0");
        let Protocol::Flock(f) = d.protocol else {
            panic!()
        };
        assert!(f.ert && f.conjugate);
        assert_eq!(f.full_scale(), 144.0);
        assert_eq!(f.hemisphere, (0, false));
        assert_eq!(
            f.sensor(2),
            Some(1),
            "with an ERT the bird at address 2 is sensor 1"
        );
        assert_eq!(
            DeviceSpec::parse("fastrak:/dev/ttyS0@115200,binary")
                .unwrap()
                .protocol,
            Protocol::Fastrak(PolhemusOptions {
                binary: true,
                ..PolhemusOptions::default()
            })
        );
        assert_eq!(
            DeviceSpec::parse("liberty:/dev/ttyS0@115200,stations=8")
                .unwrap()
                .protocol,
            Protocol::Liberty(PolhemusOptions {
                stations: 8,
                ..PolhemusOptions::default()
            })
        );
        assert_eq!(DeviceSpec::parse("csv:-").unwrap().path, "-");
        for bad in [
            "flock",
            "flock:/dev/x@12345",
            "flock:/dev/x,birds=99",
            "flock:/dev/x,hemisphere=x",
            "serial:/dev/x",
            "fastrak:-",
        ] {
            assert!(DeviceSpec::parse(bad).is_err(), "{bad}");
        }
    }
}
