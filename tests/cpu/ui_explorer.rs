//! The δ explorer's console driven offscreen with egui_kittest (through AccessKit):
//! its buttons and each run's δ field must come out as the commands the simulation
//! thread carries out, and nothing may be asked while the runs are busy.

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};

use vplanet::sim::ensemble::{A2Sample, PlayerCommand};
use vplanet::ui::explorer::{ExplorerConsole, ExplorerStatus, RunStatus};

type State = (ExplorerConsole, Vec<PlayerCommand>);

fn status(busy: Option<&str>) -> ExplorerStatus {
    let run = |label: &str, delta: f64| RunStatus {
        label: label.into(),
        delta,
        samples: vec![
            A2Sample {
                time: 0.0,
                a2: 0.01,
                r50: 0.7,
            },
            A2Sample {
                time: 0.5,
                a2: 0.02,
                r50: 0.6,
            },
        ],
        particles: 3000,
    };
    ExplorerStatus {
        shown_time: 0.5,
        frontier_time: 0.5,
        earliest_time: 0.0,
        playing: true,
        runs: vec![run("δ = 0.1", 0.1), run("δ = 0.8", 0.8)],
        busy: busy.map(String::from),
        refused: None,
        keyframes: (2, 1000, 0.05),
        commands_done: 0,
    }
}

fn harness(status: ExplorerStatus) -> Harness<'static, State> {
    let mut console = ExplorerConsole::default();
    console.set_status(status);
    Harness::builder()
        .with_size([1100.0, 860.0])
        .with_accessibility_check(false)
        .build_ui_state(
            |ui, (c, out): &mut State| out.extend(c.ui(ui)),
            (console, Vec::new()),
        )
}

#[test]
fn buttons_and_delta_fields_become_commands() {
    let mut h = harness(status(None));
    h.run();
    assert!(
        h.state().1.is_empty(),
        "nothing sent before the operator acts"
    );

    h.get_by_label("Pause").click();
    h.run();
    assert_eq!(h.state().1, vec![PlayerCommand::Pause]);
    h.state_mut().1.clear();

    // The second run's δ field, then its (now enabled) restart button.
    let fields = h.get_all_by_role_and_label(Role::SpinButton, "δ").count();
    assert_eq!(fields, 2, "one δ field per run");
    h.get_all_by_role_and_label(Role::SpinButton, "δ")
        .nth(1)
        .unwrap()
        .set_value_accesskit(0.4);
    h.run();
    assert!(h.state().1.is_empty(), "editing δ alone restarts nothing");
    let enabled: Vec<_> = h
        .get_all_by_label("Restart this run")
        .filter(|b| !b.accesskit_node().is_disabled())
        .collect();
    assert_eq!(enabled.len(), 1, "only the edited run's button is enabled");
    enabled[0].click();
    h.run();
    assert_eq!(
        h.state().1,
        vec![PlayerCommand::SetDelta { run: 1, delta: 0.4 }]
    );
}

#[test]
fn nothing_is_asked_while_the_runs_are_busy() {
    let mut h = harness(status(Some(
        "restarting run 2 at δ = 0.4: t = 0.20 of 0.50",
    )));
    h.run_steps(3);
    h.get_by_label("Pause").click();
    h.run_steps(3);
    h.get_by_label("Live").click();
    h.run_steps(3);
    assert!(
        h.state().1.is_empty(),
        "busy: the controls are disabled ({:?})",
        h.state().1
    );
    assert!(
        h.query_by_label_contains("restarting run 2").is_some(),
        "the catch-up's progress is shown"
    );
}
