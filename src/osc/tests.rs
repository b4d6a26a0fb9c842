//! Unit tests of the OSC parser (the listener is tested in tests/cpu/osc.rs).

use super::*;
use crate::render::DomeSettings;
use crate::render::settings::DomeNumber;

fn msg(addr: &str, args: Vec<OscType>) -> OscMessage {
    OscMessage {
        addr: addr.into(),
        args,
    }
}

#[test]
fn the_address_space_parses_typed() {
    use OscType::*;
    let ok = |a: &str, args: Vec<OscType>| parse_message(&msg(a, args)).unwrap();
    assert_eq!(ok("/vplanet/pause", vec![]), OscCommand::Pause);
    assert_eq!(ok("/vplanet/resume", vec![]), OscCommand::Resume);
    assert_eq!(ok("/vplanet/restart", vec![]), OscCommand::Restart);
    assert_eq!(
        ok("/vplanet/preset", vec![String("paper-delta-0.8".into())]),
        OscCommand::Preset("paper-delta-0.8".into())
    );
    // A 32-bit float is read as its shortest decimal: δ = 0.3, as typed.
    assert_eq!(
        ok("/vplanet/delta", vec![Float(0.3)]),
        OscCommand::Delta(0.3)
    );
    assert_eq!(
        ok("/vplanet/temperature", vec![Int(2)]),
        OscCommand::Temperature(2.0)
    );
    assert_eq!(
        ok("/vplanet/speed", vec![Float(0.5)]),
        OscCommand::Speed(0.5)
    );
    assert_eq!(
        ok("/vplanet/fade", vec![Float(0.25), Float(3.0)]),
        OscCommand::Fade {
            level: 0.25,
            seconds: 3.0
        }
    );
    assert_eq!(
        ok("/vplanet/fade", vec![Float(1.0)]),
        OscCommand::Fade {
            level: 1.0,
            seconds: 0.0
        }
    );
    assert_eq!(ok("/vplanet/blackout", vec![]), OscCommand::Blackout);
    assert_eq!(ok("/vplanet/show/go", vec![]), OscCommand::ShowGo);
    assert_eq!(ok("/vplanet/show/pause", vec![]), OscCommand::ShowPause);
    assert_eq!(
        ok("/vplanet/show/cue", vec![Int(3)]),
        OscCommand::ShowCue(3)
    );
    assert_eq!(
        ok("/vplanet/dome/tilt_deg", vec![Float(30.0)]),
        OscCommand::Dome(DomeNumber::TiltDeg, 30.0)
    );
    assert_eq!(ok("/vplanet/quit", vec![]), OscCommand::Quit);
    for &f in DomeNumber::ALL {
        let address = format!("/vplanet/dome/{}", f.name());
        let v = f.get(&DomeSettings::default());
        assert_eq!(ok(&address, vec![Float(v)]), OscCommand::Dome(f, v));
    }
}

#[test]
fn refusals_are_typed_and_ranges_are_the_consoles() {
    use OscType::*;
    let err = |a: &str, args: Vec<OscType>| parse_message(&msg(a, args)).unwrap_err();
    assert!(matches!(
        err("/other/pause", vec![]),
        OscRejection::UnknownAddress(_)
    ));
    assert!(matches!(
        err("/vplanet/jump", vec![]),
        OscRejection::UnknownAddress(_)
    ));
    assert!(matches!(
        err("/vplanet/dome/colour", vec![Float(1.0)]),
        OscRejection::UnknownAddress(_)
    ));
    assert!(matches!(
        err("/vplanet/speed", vec![]),
        OscRejection::Arguments { .. }
    ));
    assert!(matches!(
        err("/vplanet/pause", vec![Int(1), Int(0)]),
        OscRejection::Arguments { .. }
    ));
    assert!(matches!(
        err("/vplanet/resume", vec![Int(1)]),
        OscRejection::Arguments { .. }
    ));
    assert!(matches!(
        err("/vplanet/speed", vec![String("x".into())]),
        OscRejection::WrongType { .. }
    ));
    assert!(matches!(
        err("/vplanet/preset", vec![Float(1.0)]),
        OscRejection::WrongType { .. }
    ));
    assert!(matches!(
        err("/vplanet/show/cue", vec![Float(1.5)]),
        OscRejection::WrongType { .. }
    ));
    // Ranges: the preset's validation (temperature 0..=1e6, dispersion 0..=10), the
    // dome settings' validation (fade 0..=1, tilt -90..=90), the console's speed.
    for (a, v) in [
        ("/vplanet/temperature", -1.0),
        ("/vplanet/delta", 11.0),
        ("/vplanet/speed", 6.0),
        ("/vplanet/speed", f32::NAN),
        ("/vplanet/fade", 1.5),
        ("/vplanet/dome/tilt_deg", 95.0),
        ("/vplanet/dome/exposure", 0.0),
    ] {
        let e = err(a, vec![Float(v)]);
        assert!(matches!(e, OscRejection::OutOfRange { .. }), "{a} {v}: {e}");
    }
    let e = err("/vplanet/dome/tilt_deg", vec![Float(95.0)]).to_string();
    assert!(e.contains("tilt_deg") && e.contains("-90..=90"), "{e}");
    let e = err("/vplanet/temperature", vec![Float(-1.0)]).to_string();
    assert!(e.contains("simulation.temperature"), "{e}");
    assert!(matches!(
        err("/vplanet/fade", vec![Float(0.5), Float(-2.0)]),
        OscRejection::OutOfRange { .. }
    ));
    assert!(matches!(
        err("/vplanet/show/cue", vec![Int(-1)]),
        OscRejection::OutOfRange { .. }
    ));
    assert!(matches!(
        err("/vplanet/preset", vec![String("/etc/passwd".into())]),
        OscRejection::OutOfRange { .. }
    ));
}

#[test]
fn bind_addresses() {
    assert_eq!(
        parse_bind_address("9000").unwrap(),
        "127.0.0.1:9000".parse().unwrap()
    );
    assert_eq!(
        parse_bind_address("0.0.0.0:9001").unwrap(),
        "0.0.0.0:9001".parse().unwrap()
    );
    assert_eq!(
        parse_bind_address("[::1]:9002").unwrap(),
        "[::1]:9002".parse().unwrap()
    );
    assert!(parse_bind_address("nine").is_err());
    assert!(parse_bind_address("70000").is_err());
}
