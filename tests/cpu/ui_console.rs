//! The operator console driven offscreen with egui_kittest (through AccessKit, as a
//! screen reader or a test robot would): changing δ and pressing Restart must reach the
//! simulation side as commands with the new parameters.

use crossbeam_channel::Receiver;
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

use vplanet::protocol::{ShowSettings, SimCommand, SimControl};
use vplanet::sim::Preset;
use vplanet::ui::Console;

fn console() -> (Console, Receiver<SimCommand>) {
    let (control, rx) = SimControl::channel(64);
    let preset = Preset::load("paper-delta-0.5", &[]).expect("preset");
    (Console::new(ShowSettings::default(), control, preset), rx)
}

fn harness(c: Console) -> Harness<'static, Console> {
    Harness::builder()
        .with_size([1280.0, 800.0])
        // Not every slider and picker carries an accessible name yet (the ones this test
        // drives do, through `labelled_by`); see docs/live-show.md.
        .with_accessibility_check(false)
        .build_ui_state(|ui, c: &mut Console| c.ui(ui), c)
}

/// The δ of every Restart command received so far, in order.
fn restarts(rx: &Receiver<SimCommand>) -> Vec<f64> {
    rx.try_iter()
        .filter_map(|c| match c {
            SimCommand::Restart(p) => Some(p.initial.dispersion),
            _ => None,
        })
        .collect()
}

#[test]
fn changing_delta_and_pressing_restart_reaches_the_simulation() {
    let (c, rx) = console();
    let mut h = harness(c);
    h.run();
    assert!(
        restarts(&rx).is_empty(),
        "nothing is sent before the operator acts"
    );

    // δ slider: set to 0.2 (a released slider restarts the run by itself).
    h.get_by_role_and_label(Role::Slider, "Dispersion δ")
        .set_value_accesskit(0.2);
    h.run();
    let after_slider = restarts(&rx);
    assert_eq!(
        after_slider.len(),
        1,
        "one restart when δ changes: {after_slider:?}"
    );
    assert!(
        (after_slider[0] - 0.2).abs() < 1e-9,
        "δ sent {}",
        after_slider[0]
    );
    assert!((h.state().draft().initial.dispersion - 0.2).abs() < 1e-9);

    // Restart button: the same δ again.
    h.get_by_label("Restart").click();
    h.run();
    let after_button = restarts(&rx);
    assert_eq!(
        after_button.len(),
        1,
        "one restart per click: {after_button:?}"
    );
    assert!((after_button[0] - 0.2).abs() < 1e-9);
    assert!(
        h.state().status().generating,
        "the console shows the new run is being built"
    );
}

#[test]
fn pause_step_and_live_temperature_are_sent() {
    let (c, rx) = console();
    let mut h = harness(c);
    h.run();
    h.get_by_label("Pause").click();
    h.run();
    h.get_by_label("Step").click();
    h.run();
    h.get_by_role_and_label(Role::Slider, "Temperature T")
        .set_value_accesskit(0.25);
    h.run();
    let got: Vec<String> = rx
        .try_iter()
        .map(|c| match c {
            SimCommand::Pause(p) => format!("pause {p}"),
            SimCommand::Step => "step".into(),
            SimCommand::SetTemperature(t) => format!("T {t:.3}"),
            other => format!("{other:?}"),
        })
        .collect();
    assert_eq!(got, ["pause true", "step", "T 0.250"]);
    assert!(h.state().paused());
}

#[test]
fn keys_space_and_r_pause_and_restart() {
    let (c, rx) = console();
    let mut h = harness(c);
    h.run();
    h.key_press(egui::Key::Space);
    h.run();
    h.key_press(egui::Key::R);
    h.run();
    h.key_press(egui::Key::Num1);
    h.run();
    let got: Vec<String> = rx
        .try_iter()
        .map(|c| match c {
            SimCommand::Pause(p) => format!("pause {p}"),
            SimCommand::Restart(p) => format!("restart {:.1}", p.initial.dispersion),
            other => format!("{other:?}"),
        })
        .collect();
    // Key 1 loads the paper preset with δ = 0.1.
    assert_eq!(got, ["pause true", "restart 0.5", "restart 0.1"]);
}

#[test]
fn closing_asks_before_quitting() {
    let (mut c, _rx) = console();
    c.ask_quit();
    let mut h = harness(c);
    h.run();
    assert!(h.state_mut().take_actions().is_empty());
    h.get_by_label("Quit").click();
    h.run();
    assert_eq!(
        h.state_mut().take_actions(),
        [vplanet::ui::WindowAction::Quit]
    );
}

#[test]
fn playing_snapshots_shows_the_sequence_and_disables_simulation_controls() {
    use egui_kittest::kittest::NodeT;
    use vplanet::protocol::{PlaybackInfo, SimEvent};

    let (c, rx) = console();
    let mut c = c.for_show(false, true);
    c.on_sim_event(SimEvent::Playback {
        generation: 1,
        info: Box::new(PlaybackInfo {
            files: vec!["run/snap_000.0.hdf5".into(), "run/snap_001.0.hdf5".into()],
            times: vec![0.5, 1.0],
            box_size: [10.0; 3],
            periodic: true,
            counts: [120, 100, 40, 0],
            subsampled: false,
            budget: 2_000_000,
            units: "code units (none in the files)".into(),
            skipped: vec![],
        }),
    });
    c.on_sim_event(SimEvent::Warning(
        "skipping snapshot: run/snap_002.hdf5".into(),
    ));
    assert!(!c.status().generating);
    assert_eq!(c.status().particles, 260);
    let mut h = harness(c);
    h.run();

    // The panel says what is played: files, time range, counts per type.
    assert!(h.query_all_by_label("PLAYING SNAPSHOTS").count() >= 1);
    for text in [
        "snap_000.0.hdf5 … snap_001.0.hdf5",
        "0.5000 … 1.0000",
        "120",
        "100",
        "40",
        "skipping snapshot: run/snap_002.hdf5",
    ] {
        assert!(
            h.query_all_by_label_contains(text).next().is_some(),
            "the console shows {text:?}"
        );
    }
    // The simulation's parameters do not apply: disabled.
    for slider in ["Dispersion δ", "Temperature T"] {
        let node = h.get_by_role_and_label(Role::Slider, slider);
        assert!(node.accesskit_node().is_disabled(), "{slider} is disabled");
    }
    assert!(
        h.get_by_label("kinetic").accesskit_node().is_disabled(),
        "model picker disabled"
    );
    // Keys 1-4 load no preset; R, Pause and Step still go to the playback thread.
    h.key_press(egui::Key::Num1);
    h.run();
    h.key_press(egui::Key::R);
    h.run();
    h.get_by_label("Pause").click();
    h.run();
    h.get_by_label("Step").click();
    h.run();
    let got: Vec<String> = rx
        .try_iter()
        .map(|c| match c {
            SimCommand::Pause(p) => format!("pause {p}"),
            SimCommand::Restart(_) => "restart".into(),
            SimCommand::Step => "step".into(),
            other => format!("{other:?}"),
        })
        .collect();
    assert_eq!(got, ["restart", "pause true", "step"]);
}

/// Keys 1-4 stay in the running preset's family: the isolated two-arm flagship family
/// while a `two-arms*` preset runs (the default), the periodic paper presets otherwise.
#[test]
fn keys_1_to_4_restart_within_the_running_family() {
    use vplanet::sim::config::Boundary;
    for (running, boundary) in [
        ("two-arms", Boundary::Isolated),
        ("paper-delta-0.5", Boundary::Periodic),
    ] {
        let (control, rx) = SimControl::channel(64);
        let mut settings = ShowSettings::default();
        settings.console.preset = running.into();
        let preset = Preset::load(running, &[]).expect("preset");
        let mut h = harness(Console::new(settings, control, preset));
        h.run();
        h.key_press(egui::Key::Num4);
        h.run();
        let restarts: Vec<(f64, Boundary)> = rx
            .try_iter()
            .filter_map(|c| match c {
                SimCommand::Restart(p) => Some((p.initial.dispersion, p.simulation.boundary)),
                _ => None,
            })
            .collect();
        assert_eq!(
            restarts,
            [(0.8, boundary)],
            "key 4 while {running} runs must restart its family's δ = 0.8 preset"
        );
    }
}

/// The flux of the next run: choosing the linear reconstruction and a limiter
/// restarts with them; the limiter is only offered for the linear reconstruction.
#[test]
fn flux_reconstruction_and_limiter_reach_the_simulation() {
    use egui_kittest::kittest::NodeT;

    let (c, rx) = console();
    let mut h = harness(c);
    h.run();
    let flux = |rx: &Receiver<SimCommand>| -> Vec<String> {
        rx.try_iter()
            .filter_map(|c| match c {
                SimCommand::Restart(p) => Some(format!(
                    "{:?} {:?} {:?}",
                    p.simulation.reconstruction, p.simulation.limiter, p.simulation.surface
                )),
                _ => None,
            })
            .collect()
    };
    // The paper preset starts with the paper's flux; the limiter row is disabled then.
    let minmod_disabled = h.get_by_label("minmod").accesskit_node().is_disabled();
    assert!(
        minmod_disabled,
        "no limiter choice for the constant reconstruction"
    );
    h.get_by_label("linear").click();
    h.run();
    assert_eq!(flux(&rx), ["Linear VanLeer Vacuum"]);
    h.get_by_label("minmod").click();
    h.run();
    assert_eq!(flux(&rx), ["Linear Minmod Vacuum"]);
    h.get_by_label("literal").click();
    h.run();
    assert_eq!(flux(&rx), ["Linear Minmod Literal"]);
}

/// OSC commands go through the console's own intents: the same `SimCommand`s as the
/// buttons and sliders, the same settings, `WindowAction::Quit` for quit; show commands
/// are refused as "no show loaded". A fade with seconds ramps linearly.
#[test]
fn remote_commands_use_the_consoles_intents() {
    use vplanet::osc::{OscCommand, OscRejection};
    use vplanet::render::settings::DomeNumber;
    use vplanet::ui::WindowAction;
    let (mut c, rx) = console();
    for cmd in [
        OscCommand::Pause,
        OscCommand::Delta(0.3),
        OscCommand::Temperature(0.25),
        OscCommand::Speed(2.0),
        OscCommand::Resume,
    ] {
        c.apply_remote(cmd).expect("accepted");
    }
    let got: Vec<String> = rx
        .try_iter()
        .map(|c| match c {
            SimCommand::Pause(p) => format!("pause {p}"),
            SimCommand::Restart(p) => format!("restart {:.2}", p.initial.dispersion),
            SimCommand::SetTemperature(t) => format!("T {t:.3}"),
            SimCommand::SetSimSecondsPerSecond(s) => format!("speed {s}"),
            other => format!("{other:?}"),
        })
        .collect();
    assert_eq!(
        got,
        [
            "pause true",
            "restart 0.30",
            "T 0.250",
            "speed 2",
            "pause false"
        ]
    );
    assert_eq!(c.settings().console.sim_seconds_per_second, 2.0);
    assert!(!c.paused());

    c.apply_remote(OscCommand::Dome(DomeNumber::TiltDeg, 30.0))
        .unwrap();
    assert_eq!(c.settings().dome.tilt_deg, 30.0);
    c.apply_remote(OscCommand::Blackout).unwrap();
    assert_eq!(c.settings().dome.fade, 0.0);
    // Up to 1 over 2 s: 0.5 per second (0.25 and 0.5 are exact in f32), never past
    // the level.
    c.apply_remote(OscCommand::Fade {
        level: 1.0,
        seconds: 2.0,
    })
    .unwrap();
    assert_eq!(c.settings().dome.fade, 0.0, "a ramp, not a jump");
    assert!(c.advance_fade(0.5));
    assert_eq!(c.settings().dome.fade, 0.25);
    assert!(c.advance_fade(0.5));
    assert_eq!(c.settings().dome.fade, 0.5);
    assert!(c.advance_fade(5.0));
    assert_eq!(c.settings().dome.fade, 1.0);
    assert!(!c.advance_fade(0.5), "the ramp ends at its level");
    assert!(matches!(
        c.apply_remote(OscCommand::ShowGo),
        Err(OscRejection::NoShow(_))
    ));
    assert!(matches!(
        c.apply_remote(OscCommand::ShowCue(2)),
        Err(OscRejection::NoShow(_))
    ));
    c.apply_remote(OscCommand::Quit).unwrap();
    assert!(c.take_actions().contains(&WindowAction::Quit));
}
