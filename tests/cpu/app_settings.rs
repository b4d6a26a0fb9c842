//! The show's settings file: round trip, atomic writes, malformed files replaced by
//! defaults (reported, set aside), old files with missing keys still load.

use vplanet::protocol::settings::{SettingsError, ShowSettings};

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("vplanet-settings-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn settings_round_trip_and_leave_no_temporary_file() {
    let dir = temp_dir("roundtrip");
    let path = dir.join("nested").join("show.toml");
    let mut s = ShowSettings::default();
    s.dome.tilt_deg = 55.0;
    s.dome.fade = 0.25;
    s.console.particle_budget = 123_456;
    s.console.sim_seconds_per_second = 0.8;
    s.save(&path).expect("save creates the directory");
    let (back, err) = ShowSettings::load(&path);
    assert!(err.is_none(), "{err:?}");
    assert_eq!(back, s);
    let entries: Vec<_> = std::fs::read_dir(path.parent().expect("dir"))
        .expect("list")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(entries, ["show.toml"], "only the file itself remains");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn malformed_settings_are_reported_set_aside_and_replaced_by_defaults() {
    let dir = temp_dir("malformed");
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("show.toml");
    for bad in [
        "this is [not toml",
        "[dome]\ntilt_deg = \"steep\"\n",
        // Valid TOML, value out of the renderer's range.
        "[dome]\naperture_deg = 10.0\n",
    ] {
        std::fs::write(&path, bad).expect("write");
        let (s, err) = ShowSettings::load(&path);
        assert_eq!(s, ShowSettings::default(), "defaults for {bad:?}");
        match err {
            Some(SettingsError::Malformed { message, .. }) => assert!(!message.is_empty()),
            other => panic!("expected a Malformed report for {bad:?}, got {other:?}"),
        }
        assert!(!path.exists(), "the bad file is moved aside");
        assert_eq!(
            std::fs::read_to_string(path.with_extension("toml.bad")).expect("kept as .bad"),
            bad
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn missing_file_gives_defaults_and_partial_file_keeps_other_defaults() {
    let dir = temp_dir("partial");
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("show.toml");
    let (s, err) = ShowSettings::load(&path);
    assert!(err.is_none());
    assert_eq!(s, ShowSettings::default());
    std::fs::write(&path, "[dome]\nexposure = 2.5\n").expect("write");
    let (s, err) = ShowSettings::load(&path);
    assert!(err.is_none(), "{err:?}");
    assert_eq!(s.dome.exposure, 2.5);
    assert_eq!(s.dome.aperture_deg, 180.0);
    assert_eq!(s.console, ShowSettings::default().console);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `console.speed` was renamed `sim_seconds_per_second` (a unit in the name); a file
/// saved before the rename still loads its value, and is written back under the new name.
#[test]
fn settings_saved_with_the_old_speed_name_still_load() {
    let dir = temp_dir("oldspeed");
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("show.toml");
    std::fs::write(&path, "[console]\nspeed = 0.8\n").expect("write");
    let (s, err) = ShowSettings::load(&path);
    assert!(err.is_none(), "{err:?}");
    assert_eq!(s.console.sim_seconds_per_second, 0.8);
    s.save(&path).expect("save");
    let text = std::fs::read_to_string(&path).expect("read");
    assert!(text.contains("sim_seconds_per_second = 0.8"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A saved settings file with a dome key this version does not know (another version's)
/// still loads, its known keys kept, and the unknown key is named for the warning.
#[test]
fn settings_with_an_unknown_dome_key_load_and_name_it() {
    let dir = temp_dir("unknown-dome-key");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("show.toml");
    std::fs::write(&path, "[dome]\ntilt_deg = 10.0\ntilt_degg = 30.0\n").unwrap();
    let (s, err) = ShowSettings::load(&path);
    assert!(err.is_none(), "{err:?}");
    assert_eq!(s.dome.tilt_deg, 10.0);
    assert_eq!(
        ShowSettings::unknown_dome_keys(&path),
        vec!["tilt_degg".to_string()]
    );
    assert!(path.exists(), "the file was set aside");
}
