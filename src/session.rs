//! A session folder: the actor, its calibration, raw takes and edited clips.
//!
//! ```text
//! SESSION/session.json      {"format": "septet-session", "version": 1, "name": ...}
//! SESSION/actor.json        optional (septet-actor)
//! SESSION/calib.json        optional (septet-calibration)
//! SESSION/takes/NAME.csv    raw takes (mocap-csv v1)
//! SESSION/clips/NAME.json   clips (septet-clip v1)
//! SESSION/exports/          what the Export screen writes
//! ```

use crate::calibrate::Calibration;
use crate::error::{Error, Result};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

#[derive(Clone, Debug)]
pub struct Session {
    pub dir: PathBuf,
    pub name: String,
    pub calibration: Option<Calibration>,
    /// Why calib.json, which is there, could not be read (the calibration is then None).
    pub unreadable_calibration: Option<String>,
    pub takes: Vec<PathBuf>,
    pub clips: Vec<PathBuf>,
    /// The tracker this session records from (`"device"` in session.json).
    pub device: Option<String>,
    /// Which sensor id is on which site (`"sensors"` in session.json; the default map
    /// without it).
    pub sensor_map: crate::sensors::SensorMap,
    /// Why `sensor_map` may not be the one session.json means (its warning): the file was
    /// not read, its map did not parse, or a misspelt key stands where the map would.
    pub sensor_map_doubt: Option<String>,
    /// Whether the transmitter stands level (`"transmitter"` in session.json: auto, level or
    /// tilted; auto without it), for the calibrations the TUI makes.
    pub transmitter: crate::calibrate::TransmitterMode,
    /// Problems met while opening (a bad calibration file, …), for the status line.
    pub warnings: Vec<String>,
}

/// The files named `*.ext` in `dir`, sorted. One that is not a regular file (a FIFO, which
/// an open would wait on for ever; a folder) is left out and named in `warnings`.
fn list(dir: &Path, ext: &str, warnings: &mut Vec<String>) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == ext))
                .collect()
        })
        .unwrap_or_default();
    v.retain(|p| match not_regular(p) {
        Some(what) => {
            warnings.push(format!("{}: {what}; not opened", p.display()));
            false
        }
        None => true,
    });
    v.sort();
    v
}

/// What `path` is (symlinks followed) when it is there but not a regular file, in words.
fn not_regular(path: &Path) -> Option<&'static str> {
    let t = std::fs::metadata(path).ok()?.file_type();
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("is a FIFO (a named pipe), not a file");
        }
    }
    if t.is_dir() {
        Some("is a folder, not a file")
    } else if !t.is_file() {
        Some("is not a regular file")
    } else {
        None
    }
}

/// session.json's text: None when there is none; Err in words when it is there but cannot be
/// read (a folder, a FIFO, no permission), which the status line says.
fn read_meta(path: &Path) -> std::result::Result<Option<String>, String> {
    if let Some(what) = not_regular(path) {
        return Err(format!(
            "{}: {what}; its settings are not read",
            path.display()
        ));
    }
    match std::fs::read_to_string(path) {
        Ok(t) => Ok(Some(t)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!(
            "{}: cannot be read ({}); its settings are not read",
            path.display(),
            crate::error::describe_io(&e)
        )),
    }
}

/// The keys of session.json septet reads (DESIGN.md's, and the TUI's own `transmitter`).
const SESSION_KEYS: [&str; 6] = [
    "format",
    "version",
    "name",
    "device",
    "sensors",
    "transmitter",
];

impl Session {
    pub fn open(dir: &Path) -> Result<Session> {
        if !dir.is_dir() {
            return Err(Error::file(dir, "no such session folder"));
        }
        let mut warnings = Vec::new();
        let meta_path = dir.join("session.json");
        let meta_text = read_meta(&meta_path).unwrap_or_else(|e| {
            warnings.push(e);
            None
        });
        // Settings that were not read (the file unreadable, not JSON, not an object) leave
        // the default map standing in for one that may be there.
        let mut map_doubt = warnings.last().cloned();
        let name = match &meta_text {
            Some(text) => match serde_json::from_str::<Value>(text) {
                Ok(v) if !v.is_object() => {
                    warnings.push(format!(
                        "{}: must be a JSON object such as {{\"name\": \"…\"}}, not {}; its settings are not read",
                        meta_path.display(),
                        crate::error::json_kind(&v)
                    ));
                    map_doubt = warnings.last().cloned();
                    dir_name(dir)
                }
                Ok(v) => v
                    .get("name")
                    .and_then(Value::as_str)
                    .unwrap_or("session")
                    .to_string(),
                Err(e) => {
                    warnings.push(format!(
                        "{}:{}: not valid JSON: {e}",
                        meta_path.display(),
                        e.line()
                    ));
                    map_doubt = warnings.last().cloned();
                    dir_name(dir)
                }
            },
            None => dir_name(dir),
        };
        let calib_path = dir.join("calib.json");
        let mut unreadable_calibration = None;
        let calibration = if calib_path.exists() {
            match Calibration::read(&calib_path) {
                Ok(c) => Some(c),
                Err(e) => {
                    warnings.push(e.to_string());
                    unreadable_calibration = Some(e.to_string());
                    None
                }
            }
        } else {
            None
        };
        let mut takes = list(&dir.join("takes"), "csv", &mut warnings);
        takes.extend(take_dirs(&dir.join("takes")));
        takes.sort();
        let meta = meta_text
            .as_deref()
            .and_then(|t| serde_json::from_str::<Value>(t).ok());
        // A device the session names is checked now, not when R is first pressed.
        let device = match meta.as_ref().and_then(|v| v.get("device")) {
            None | Some(Value::Null) => None,
            Some(Value::String(d)) => {
                if let Err(e) = crate::device::spec::DeviceSpec::parse(d) {
                    warnings.push(format!("{}: \"device\": {e}", meta_path.display()));
                }
                Some(d.clone())
            }
            Some(v) => {
                warnings.push(format!(
                    "{}: \"device\" must be a device string such as \"flock:/dev/ttyUSB0@115200,birds=7\", not {v}; no device",
                    meta_path.display()
                ));
                None
            }
        };
        if let Some(v) = meta.as_ref().and_then(|m| m.get("version"))
            && v.as_u64() != Some(1)
        {
            warnings.push(format!(
                "{}: \"version\" {v}: this septet reads session version 1; read as that",
                meta_path.display()
            ));
        }
        // A misspelt key ("devcie") was dropped without a word: the session ran with no
        // device or the default map, which looked like a bug elsewhere.
        for key in meta
            .iter()
            .filter_map(Value::as_object)
            .flat_map(|o| o.keys())
        {
            if !SESSION_KEYS.contains(&key.as_str()) {
                let meant = crate::suggest::did_you_mean(key, SESSION_KEYS);
                warnings.push(format!(
                    "{}: \"{key}\" is not a setting septet reads{meant}; it is left as it is (settings: {})",
                    meta_path.display(),
                    SESSION_KEYS.join(", ")
                ));
                // A misspelt map beside no real one: the map meant is not known.
                let no_map = meta.as_ref().is_some_and(|v| v.get("sensors").is_none());
                if no_map && meant == crate::suggest::did_you_mean("sensors", ["sensors"]) {
                    map_doubt = warnings.last().cloned();
                }
            }
        }
        let sensor_map = match meta.as_ref().and_then(|v| v.get("sensors")) {
            None => crate::sensors::SensorMap::default(),
            Some(v) => crate::sensors::SensorMap::from_json(v).unwrap_or_else(|e| {
                warnings.push(format!(
                    "{}: \"sensors\": {e}; using the default map",
                    meta_path.display()
                ));
                map_doubt = warnings.last().cloned();
                crate::sensors::SensorMap::default()
            }),
        };
        let transmitter = match meta.as_ref().and_then(|v| v.get("transmitter")) {
            None => crate::calibrate::TransmitterMode::Auto,
            Some(v) => v
                .as_str()
                .and_then(crate::calibrate::TransmitterMode::parse)
                .unwrap_or_else(|| {
                    warnings.push(format!(
                        "{}: \"transmitter\" must be \"auto\", \"level\" or \"tilted\", not {v}; taking it as auto",
                        meta_path.display()
                    ));
                    crate::calibrate::TransmitterMode::Auto
                }),
        };
        Ok(Session {
            dir: dir.to_path_buf(),
            name,
            calibration,
            unreadable_calibration,
            takes,
            clips: list(&dir.join("clips"), "json", &mut warnings),
            device,
            sensor_map,
            sensor_map_doubt: map_doubt,
            transmitter,
            warnings,
        })
    }

    /// Takes `map` as the session's sensor map, written into session.json's `"sensors"`
    /// (the file's other keys as they were), so calibrations, solves and the next start
    /// all use it.
    pub fn set_sensor_map(&mut self, map: crate::sensors::SensorMap) -> Result<()> {
        let path = self.dir.join("session.json");
        let mut meta = match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str::<Value>(&text).map_err(|e| {
                Error::file(
                    &path,
                    format!("not valid JSON ({e}): the sensor map was not saved"),
                )
            })?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                json!({ "format": "septet-session", "version": 1, "name": self.name })
            }
            Err(e) => return Err(Error::io(&path, e)),
        };
        let Some(obj) = meta.as_object_mut() else {
            return Err(Error::file(
                &path,
                "is not a JSON object: the sensor map was not saved",
            ));
        };
        obj.insert("sensors".into(), Value::String(map.spec()));
        crate::atomic::write_json_atomic(&path, &meta)?;
        self.sensor_map = map;
        Ok(())
    }

    /// Creates an empty session folder.
    pub fn create(dir: &Path, name: &str) -> Result<Session> {
        for sub in ["takes", "clips", "exports"] {
            std::fs::create_dir_all(dir.join(sub)).map_err(|e| Error::io(dir, e))?;
        }
        crate::atomic::write_json_atomic(
            &dir.join("session.json"),
            &json!({ "format": "septet-session", "version": 1, "name": name }),
        )?;
        Session::open(dir)
    }

    /// The raw take a clip was solved from, if the session has it.
    /// The session's take a clip was solved from: the one its `solve.source` names, else the
    /// one named like the clip.
    pub fn take_for(&self, clip: &crate::clip::Clip) -> Option<PathBuf> {
        let source = clip
            .extra
            .get("solve")
            .and_then(|s| s.get("source"))
            .and_then(|v| v.as_str())
            .map(PathBuf::from);
        let by_source = source.and_then(|src| {
            let name = src.file_name()?.to_owned();
            self.takes
                .iter()
                .find(|t| t.file_name() == Some(&name))
                .cloned()
        });
        by_source.or_else(|| {
            self.takes
                .iter()
                .find(|t| t.file_stem().is_some_and(|s| s == clip.name.as_str()))
                .cloned()
        })
    }

    /// A fresh take folder name under takes/.
    pub fn new_take_dir(&self) -> PathBuf {
        let base = self.dir.join("takes");
        (1..)
            .map(|k| base.join(format!("take_{k:03}")))
            .find(|p| !p.exists() && !p.with_extension("csv").exists())
            .unwrap()
    }

    pub fn exports_dir(&self) -> PathBuf {
        self.dir.join("exports")
    }
}

/// Recorded take folders (journals) under `dir`.
fn take_dirs(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .filter(|p| crate::journal::is_take(p))
                .collect()
        })
        .unwrap_or_default()
}

fn dir_name(dir: &Path) -> String {
    dir.file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "session".into())
}

/// The bundled demo session, as shipped: beside the binary (`sessions/demo`, or
/// `../share/septet/sessions/demo` for an installed one), else in the source tree it was
/// built from, else in the current folder. The TUI never opens it in place (see
/// [`demo_session`]).
pub fn demo_dir() -> PathBuf {
    let exe_dir = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf));
    let candidates = exe_dir
        .iter()
        .flat_map(|d| {
            [
                d.join("sessions/demo"),
                d.join("../share/septet/sessions/demo"),
            ]
        })
        .chain([Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo")]);
    for c in candidates {
        if c.join("session.json").is_file() {
            return c;
        }
    }
    PathBuf::from("sessions/demo")
}

/// Where the user's copy of the demo lives: `$XDG_DATA_HOME/septet/demo`, else
/// `~/.local/share/septet/demo`.
pub fn demo_copy_dir() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_DATA_HOME")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".local/share")))?;
    Some(base.join("septet/demo"))
}

/// The demo session the TUI opens: the user's copy, made from the bundled one on first run,
/// so trying the demo (saving, exporting, recording) never changes the files septet ships.
/// A copy that is already there is opened as it is: it holds the user's work.
pub fn demo_session() -> Result<PathBuf> {
    let bundled = demo_dir();
    let copy = demo_copy_dir().ok_or_else(|| {
        Error::failed("neither XDG_DATA_HOME nor HOME is set: give a session folder to open")
    })?;
    if copy.join("session.json").is_file() {
        return Ok(copy);
    }
    let parent = copy.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    // Copied beside, then renamed into place: a copy cut short is never taken for the demo.
    let staging = tempfile::Builder::new()
        .prefix(".demo-")
        .tempdir_in(parent)
        .map_err(|e| Error::io(parent, e))?;
    copy_tree(&bundled, staging.path())?;
    let staged = staging.keep();
    std::fs::rename(&staged, &copy).map_err(|e| Error::io(&copy, e))?;
    Ok(copy)
}

/// Copies the folder tree `from` into `to` (files and folders; links as the files they name).
/// Each copy is a new file with the mode the umask gives, not the original's: a demo
/// installed read-only (a package's 0444 files) made a copy septet refuses to replace.
pub fn copy_tree(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to).map_err(|e| Error::io(to, e))?;
    for e in std::fs::read_dir(from).map_err(|e| Error::io(from, e))? {
        let e = e.map_err(|e| Error::io(from, e))?;
        let (src, dst) = (e.path(), to.join(e.file_name()));
        if src.is_dir() {
            copy_tree(&src, &dst)?;
        } else {
            let mut input = std::fs::File::open(&src).map_err(|e| Error::io(&src, e))?;
            let mut output = std::fs::File::create(&dst).map_err(|e| Error::io(&dst, e))?;
            std::io::copy(&mut input, &mut output).map_err(|e| Error::io(&dst, e))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::TransmitterMode;

    fn session_with(meta: &str) -> Session {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("session.json"), meta).unwrap();
        // Everything is read at open: the folder may go with `d`.
        Session::open(d.path()).unwrap()
    }

    /// A misspelt setting is named with the one it was likely meant to be (it was dropped
    /// without a word: no device, the default map); the settings septet reads are not.
    #[test]
    fn misspelt_settings_are_named() {
        let s = session_with(
            r#"{"format": "septet-session", "version": 1, "devcie": "flock:/dev/null@9600", "sensros": "left_wrist=5", "sensors": "left_wrist=5,right_wrist=4"}"#,
        );
        let about = |key: &str| {
            s.warnings
                .iter()
                .find(|w| w.contains(&format!("\"{key}\"")))
        };
        let w = about("devcie").expect("devcie named");
        assert!(w.contains("did you mean device?"), "{w}");
        assert!(about("sensros").unwrap().contains("did you mean sensors?"));
        assert_eq!(s.warnings.len(), 2, "{:?}", s.warnings);
        assert_eq!(s.sensor_map.id(crate::sensors::Site::LeftWrist), 5);
        // The real map beside the misspelt one is what counts; alone, the map is in doubt.
        assert_eq!(s.sensor_map_doubt, None);
        let alone = session_with(r#"{"sensros": "left_wrist=5"}"#);
        assert!(
            alone
                .sensor_map_doubt
                .unwrap()
                .contains("did you mean sensors?")
        );
        let broken = session_with(r#"{"sensors": "left_wrist=5","#);
        assert!(broken.sensor_map_doubt.unwrap().contains("not valid JSON"));
        assert_eq!(session_with(r#"{"name": "x"}"#).sensor_map_doubt, None);
    }

    /// A tree installed read-only (a package's 0444 files) is copied into files septet can
    /// save over: the copies have the umask's mode, not the originals'.
    #[cfg(unix)]
    #[test]
    fn a_read_only_tree_is_copied_into_files_that_can_be_saved() {
        use std::os::unix::fs::PermissionsExt;
        let d = tempfile::tempdir().unwrap();
        let (from, to) = (d.path().join("installed"), d.path().join("copy"));
        std::fs::create_dir_all(from.join("clips")).unwrap();
        let clip = from.join("clips/walk.json");
        std::fs::write(&clip, "{}").unwrap();
        std::fs::set_permissions(&clip, std::fs::Permissions::from_mode(0o444)).unwrap();
        copy_tree(&from, &to).unwrap();
        let copied = to.join("clips/walk.json");
        assert_eq!(std::fs::read_to_string(&copied).unwrap(), "{}");
        assert!(!std::fs::metadata(&copied).unwrap().permissions().readonly());
        crate::atomic::write_atomic(&copied, |w| w.write_all(b"[]")).unwrap();
    }

    /// A session.json that is JSON but no object, or a folder in its place, is named at
    /// open (both were passed over in silence); a FIFO among the clips (an open of it waits
    /// for a writer for ever, and the TUI hung on a blank screen) is left out and named.
    #[cfg(unix)]
    #[test]
    fn a_session_json_that_is_no_object_and_a_fifo_clip_are_named() {
        let s = session_with("[1, 2]");
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains("session.json") && w.contains("not an array")),
            "{:?}",
            s.warnings
        );
        let d = tempfile::tempdir().unwrap();
        std::fs::create_dir(d.path().join("session.json")).unwrap();
        std::fs::create_dir(d.path().join("clips")).unwrap();
        std::fs::write(d.path().join("clips/a.json"), "{}").unwrap();
        let fifo = d.path().join("clips/walk.json");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.is_ok_and(|s| s.success()), "mkfifo makes a FIFO");
        let s = Session::open(d.path()).unwrap();
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains("session.json") && w.contains("is a folder")),
            "{:?}",
            s.warnings
        );
        assert_eq!(s.clips, vec![d.path().join("clips/a.json")]);
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains("walk.json") && w.contains("FIFO")),
            "{:?}",
            s.warnings
        );
    }

    /// session.json's device and version are checked when the session opens (a bad device
    /// string showed only when R was pressed; a number was taken as no device in silence).
    #[test]
    fn a_bad_device_or_version_is_named_at_open() {
        let s = session_with(r#"{"name":"x","device":"flock:/dev/ttyUSB0@115200,birds=x"}"#);
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains("\"device\"") && w.contains("birds=x")),
            "{:?}",
            s.warnings
        );
        let s = session_with(r#"{"name":"x","device":42}"#);
        assert!(s.device.is_none());
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains("must be a device string")),
            "{:?}",
            s.warnings
        );
        let s = session_with(r#"{"name":"x","version":7}"#);
        assert!(
            s.warnings.iter().any(|w| w.contains("\"version\" 7")),
            "{:?}",
            s.warnings
        );
        let s = session_with(
            r#"{"format":"septet-session","version":1,"name":"x","device":"flock:/dev/ttyUSB0@115200,birds=7"}"#,
        );
        assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    }

    #[test]
    fn the_transmitter_mode_is_read_from_session_json_and_a_bad_one_is_named() {
        let base = r#""format": "septet-session", "version": 1, "name": "s""#;
        assert_eq!(
            session_with(&format!("{{{base}}}")).transmitter,
            TransmitterMode::Auto
        );
        let level = session_with(&format!("{{{base}, \"transmitter\": \"level\"}}"));
        assert_eq!(level.transmitter, TransmitterMode::Level);
        assert!(level.warnings.is_empty(), "{:?}", level.warnings);
        let bad = session_with(&format!("{{{base}, \"transmitter\": \"flat\"}}"));
        assert_eq!(bad.transmitter, TransmitterMode::Auto);
        assert!(
            bad.warnings
                .iter()
                .any(|w| w.contains("session.json") && w.contains("\"flat\"")),
            "{:?}",
            bad.warnings
        );
    }

    /// A sensor map taken in the TUI is written into session.json beside what was there, and
    /// the session opened again has it.
    #[test]
    fn a_sensor_map_set_is_saved_in_session_json() {
        let d = tempfile::tempdir().unwrap();
        let meta = r#"{"format":"septet-session","version":1,"name":"x","device":"csv:-","transmitter":"level"}"#;
        std::fs::write(d.path().join("session.json"), meta).unwrap();
        let mut s = Session::open(d.path()).unwrap();
        let map = crate::sensors::SensorMap::parse("left_wrist=5,right_wrist=4@hand").unwrap();
        s.set_sensor_map(map.clone()).unwrap();
        let again = Session::open(d.path()).unwrap();
        assert_eq!(again.sensor_map, map);
        assert_eq!(again.device.as_deref(), Some("csv:-"));
        assert_eq!(again.transmitter, TransmitterMode::Level);
        assert!(again.warnings.is_empty(), "{:?}", again.warnings);
    }
}
