//! The console's show panel driven offscreen with egui_kittest (through
//! AccessKit): Go and Jump reach the simulation as commands, a field moved by hand is
//! held until its Release button is pressed, Blackout toggles, "Add key here" adds a
//! key at the show time. The show's frames are advanced by the test with fixed steps
//! of show time (no wall clock).

use crossbeam_channel::Receiver;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

use vplanet::osc::OscCommand;
use vplanet::protocol::{ShowSettings, SimCommand, SimControl};
use vplanet::render::settings::DomeNumber;
use vplanet::show::{Base, LiveShow, Show, parse::parse};
use vplanet::ui::Console;

const SHOW: &str = "[[key]]\nt = 0\nheading_deg = 0\ntime_scale = 0.5\n\
    [[key]]\nt = 1\nheading_deg = 30\n\
    [[key]]\nt = 2\npreset = \"cold-collapse\"\nheading_deg = 60\n";

fn harness() -> (Harness<'static, Console>, Receiver<SimCommand>) {
    let (control, rx) = SimControl::channel(64);
    let sets = [
        "simulation.grid=16".to_string(),
        "simulation.particles=4096".to_string(),
    ];
    let show = Show::new(parse(SHOW, "t.toml").unwrap(), Base::default());
    let presets = show.load_presets(Some("paper-delta-0.5"), &sets).unwrap();
    let mut c = Console::new(ShowSettings::default(), control, (*presets.initial).clone());
    c.load_show(LiveShow::new(show, presets, None), false);
    let h = Harness::builder()
        .with_size([1280.0, 900.0])
        .with_accessibility_check(false)
        .build_ui_state(|ui, c: &mut Console| c.ui(ui), c);
    (h, rx)
}

/// The commands sent so far, flushed by the console's frame.
fn sent(rx: &Receiver<SimCommand>) -> Vec<SimCommand> {
    rx.try_iter().collect()
}

#[test]
fn go_jump_release_blackout_and_add_key_from_the_panel() {
    let (mut h, rx) = harness();
    h.state_mut().advance_show(0.1, true);
    h.run();
    let live = h.state().live_show().unwrap();
    assert!(!live.clock.playing, "a loaded show stands by");
    assert_eq!(live.clock.time_s, 0.0);
    assert!(
        sent(&rx)
            .iter()
            .any(|c| matches!(c, SimCommand::Pause(true))),
        "standing by pauses the simulation"
    );

    h.get_by_label("Go").click();
    h.run();
    assert!(h.state().live_show().unwrap().clock.playing);
    assert!(
        sent(&rx)
            .iter()
            .any(|c| matches!(c, SimCommand::Pause(false)))
    );
    // 1.5 show seconds in fixed steps: key 1's heading is eased towards key 2's.
    for _ in 0..15 {
        h.state_mut().advance_show(0.1, true);
    }
    let heading = h.state().settings().dome.heading_deg;
    assert!((heading - 45.0).abs() < 1e-3, "halfway 30 -> 60: {heading}");

    // Jump to key 2 (the third Jump button): clock at 2, the restart of that key.
    h.get_all_by_label("Jump")
        .nth(2)
        .expect("three cues")
        .click();
    h.run();
    assert_eq!(h.state().live_show().unwrap().clock.time_s, 2.0);
    let restarts: Vec<String> = sent(&rx)
        .into_iter()
        .filter_map(|c| match c {
            SimCommand::Restart(p) => Some(p.source_name),
            _ => None,
        })
        .collect();
    assert_eq!(restarts.len(), 1, "{restarts:?}");
    assert!(restarts[0].contains("cold-collapse"), "{restarts:?}");

    // The heading moved by hand (OSC, as a slider would): held, shown with Release.
    h.state_mut().advance_show(0.1, true);
    h.state_mut()
        .apply_remote(OscCommand::Dome(DomeNumber::HeadingDeg, 10.0))
        .unwrap();
    h.state_mut().advance_show(0.1, true);
    h.run();
    assert_eq!(h.state().settings().dome.heading_deg, 10.0, "held");
    h.get_by_label("Release heading_deg").click();
    h.run();
    h.state_mut().advance_show(0.1, true);
    assert_eq!(
        h.state().settings().dome.heading_deg,
        60.0,
        "released: the show's value (after its last key)"
    );
    assert!(h.state().live_show().unwrap().held().is_empty());

    h.get_by_label("Blackout").click();
    h.run();
    assert!(h.state().live_show().unwrap().blackout);
    for _ in 0..5 {
        h.state_mut().advance_show(0.1, true);
    }
    assert_eq!(h.state().dome_to_render().fade, 0.0, "blacked out");
    assert_eq!(
        h.state().settings().dome.fade,
        1.0,
        "the fade itself is kept"
    );
    h.get_by_label("Blackout (on)").click();
    h.run();
    assert!(!h.state().live_show().unwrap().blackout);

    let before = h.state().live_show().unwrap().show.file.keys.len();
    h.get_by_label("Add key here").click();
    h.run();
    let live = h.state().live_show().unwrap();
    assert_eq!(live.show.file.keys.len(), before + 1);
    assert!(live.dirty);
    let t = live.clock.time_s;
    assert!(live.show.file.keys.iter().any(|k| k.t_s == t));
}
