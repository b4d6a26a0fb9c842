use super::*;
use crate::osc::OscCommand;
use crate::render::settings::{DomeNumber, ViewAxis};

fn parse(action: &str, body: &str) -> Result<OscCommand, ApiError> {
    parse_action(action, body.as_bytes())
}

#[test]
fn every_action_parses_to_its_osc_command() {
    assert_eq!(parse("pause", ""), Ok(OscCommand::Pause));
    assert_eq!(
        parse("pause", r#"{"paused": false}"#),
        Ok(OscCommand::Resume)
    );
    assert_eq!(parse("resume", "{}"), Ok(OscCommand::Resume));
    assert_eq!(parse("restart", "{}"), Ok(OscCommand::Restart));
    assert_eq!(
        parse("preset", r#"{"name": "paper-delta-0.5"}"#),
        Ok(OscCommand::Preset("paper-delta-0.5".into()))
    );
    assert_eq!(
        parse("delta", r#"{"value": 0.7}"#),
        Ok(OscCommand::Delta(0.7))
    );
    assert_eq!(
        parse("temperature", r#"{"value": 0.2}"#),
        Ok(OscCommand::Temperature(0.2))
    );
    assert_eq!(
        parse("speed", r#"{"value": 2}"#),
        Ok(OscCommand::Speed(2.0))
    );
    assert_eq!(
        parse("fade", r#"{"level": 0.5, "seconds": 3}"#),
        Ok(OscCommand::Fade {
            level: 0.5,
            seconds: 3.0
        })
    );
    assert_eq!(parse("blackout", "{}"), Ok(OscCommand::Blackout));
    assert_eq!(
        parse("freeze_range", r#"{"on": true}"#),
        Ok(OscCommand::FreezeRange(true))
    );
    assert_eq!(
        parse("view", r#"{"name": "edge-on"}"#),
        Ok(OscCommand::View(ViewAxis::EdgeOn))
    );
    assert_eq!(parse("show/go", ""), Ok(OscCommand::ShowGo));
    assert_eq!(
        parse("show/cue", r#"{"cue": 2}"#),
        Ok(OscCommand::ShowCue(2))
    );
    assert_eq!(
        parse("dome/exposure", r#"{"value": 1.5}"#),
        Ok(OscCommand::Dome(DomeNumber::Exposure, 1.5))
    );
}

#[test]
fn a_bad_value_names_the_action_the_field_the_value_and_the_range() {
    let e = parse("delta", r#"{"value": 20}"#).unwrap_err();
    assert_eq!(e.status(), 422);
    let body = e.body();
    assert_eq!(body["action"], "delta");
    assert_eq!(body["field"], "value");
    assert_eq!(body["value"], 20);
    let text = body["error"].as_str().unwrap();
    assert!(text.contains("20") && text.contains("10"), "{text}");
    // The second field of a fade is named when it is the one at fault.
    let e = parse("fade", r#"{"level": 0.5, "seconds": 9999}"#).unwrap_err();
    assert_eq!(e.body()["field"], "seconds", "{e}");
    let e = parse("fade", r#"{"level": 2, "seconds": 1}"#).unwrap_err();
    assert_eq!(e.body()["field"], "level", "{e}");
    let e = parse("show/cue", r#"{"cue": -1}"#).unwrap_err();
    assert_eq!((e.status(), e.body()["field"].as_str()), (422, Some("cue")));
}

#[test]
fn malformed_bodies_are_refused_with_400_or_404() {
    for (action, body, status, field) in [
        ("delta", r#"{"value": "x"}"#, 400, Some("value")),
        ("delta", r#"{}"#, 400, Some("value")),
        ("delta", r#"{"value": 0.5, "extra": 1}"#, 400, Some("extra")),
        ("delta", r#"[1]"#, 400, None),
        ("delta", r#"{"#, 400, None),
        ("quit", "{}", 404, None),
        ("dome/nonsense", r#"{"value": 1}"#, 404, None),
        ("preset", r#"{"name": "/etc/passwd"}"#, 422, Some("name")),
    ] {
        let e = parse(action, body).unwrap_err();
        assert_eq!(e.status(), status, "{action} {body}: {e}");
        assert_eq!(e.body()["field"].as_str(), field, "{action} {body}: {e}");
    }
}

#[test]
fn the_token_comes_by_header_or_query_and_loopback_needs_none() {
    let lan: std::net::SocketAddr = "0.0.0.0:8090".parse().unwrap();
    let a = WebAccess::for_address(lan, Some("abcdefghijklmnop")).unwrap();
    assert!(a.allows(Some("Bearer abcdefghijklmnop"), None));
    assert!(a.allows(None, Some("x=1&token=abcdefghijklmnop")));
    assert!(!a.allows(None, None));
    assert!(!a.allows(Some("Bearer abcdefghijklmnoq"), Some("token=nope")));
    let generated = WebAccess::for_address(lan, None).unwrap();
    assert_eq!(generated.token().map(str::len), Some(32));
    let local = WebAccess::for_address(parse_web_address("8090").unwrap(), None).unwrap();
    assert!(local.allows(None, None));
    assert!(local.host_allowed(Some("127.0.0.1:8090")));
    assert!(local.host_allowed(Some("localhost:8090")));
    assert!(!local.host_allowed(Some("evil.example:8090")));
    assert!(WebAccess::for_address(lan, Some("short")).is_err());
    assert!(WebAccess::for_address(lan, Some("has space in it, long enough")).is_err());
    assert!(parse_web_address("nonsense").is_err());
    assert!(parse_web_address("0.0.0.0:70000").is_err());
}

#[test]
fn the_preview_fits_512_pixels() {
    let frame = PreviewFrame {
        rgba: vec![200; 1030 * 600 * 4],
        size_px: [1030, 600],
    };
    let small = downscale(&frame, PREVIEW_MAX_PX);
    assert!(small.size_px[0] <= 512 && small.size_px[1] <= 512);
    assert_eq!(
        small.rgba.len(),
        (small.size_px[0] * small.size_px[1] * 4) as usize
    );
    assert!(small.rgba.iter().all(|&v| v == 200));
}
