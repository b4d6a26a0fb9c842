//! Issue 13: a panic on the live show's simulation thread is not lost. It is caught on
//! the thread, reported as an error event that the console shows, the last published
//! state stays readable (the dome keeps it), and a restart starts a new run on the same
//! thread. The panic is injected with the test hook `SimTestHooks::panic_at_step`.

use std::time::{Duration, Instant};

use vplanet::app::sim_thread::{SimHandle, SimTestHooks, SimThreadOptions};
use vplanet::protocol::{ShowSettings, SimCommand, SimControl, SimEvent};
use vplanet::sim::Preset;
use vplanet::ui::Console;

fn preset() -> Preset {
    Preset::load(
        "paper-delta-0.5",
        &[
            "simulation.particles=3000".into(),
            "simulation.grid=16".into(),
        ],
    )
    .expect("preset")
}

/// The first event `pick` accepts within 60 s (a liveness bound, not a threshold).
fn wait_event<T>(
    h: &SimHandle,
    mut pick: impl FnMut(&SimEvent) -> Option<T>,
) -> (T, Vec<SimEvent>) {
    let until = Instant::now() + Duration::from_secs(60);
    let mut seen = Vec::new();
    while Instant::now() < until {
        if let Ok(e) = h.events.recv_timeout(Duration::from_millis(10)) {
            if let Some(v) = pick(&e) {
                seen.push(e);
                return (v, seen);
            }
            seen.push(e);
        }
    }
    panic!("no such event within 60 s; saw {seen:?}");
}

#[test]
fn a_panic_in_a_step_is_reported_and_the_operator_can_restart() {
    const PANIC_AT: u64 = 4;
    let mut h = SimHandle::spawn_with_hooks(
        preset(),
        SimThreadOptions {
            threads: 1,
            free_run: true,
            ..Default::default()
        },
        SimTestHooks {
            panic_at_step: Some(PANIC_AT),
            ..Default::default()
        },
    )
    .expect("spawn");
    let (message, _) = wait_event(&h, |e| match e {
        SimEvent::Error {
            generation: 1,
            message,
        } => Some(message.clone()),
        _ => None,
    });
    assert!(
        message.contains("panicked")
            && message.contains(&format!("step {PANIC_AT}"))
            && message.contains("injected panic")
            && message.contains("restart"),
        "{message}"
    );
    // The thread is alive and the last published state is the step before the panic.
    assert!(h.is_running(), "the simulation thread died with the panic");
    let mut last = None;
    let until = Instant::now() + Duration::from_secs(10);
    while last.is_none() && Instant::now() < until {
        if h.reader.fetch() {
            last = h
                .reader
                .current()
                .expect("slot")
                .map(|s| (s.generation, s.step, s.len()));
        } else if let Ok(Some(s)) = h.reader.current() {
            last = Some((s.generation, s.step, s.len()));
        }
    }
    assert_eq!(
        last,
        Some((1, PANIC_AT - 1, 3000)),
        "the dome keeps the last state"
    );

    // The console shows it, as it shows any error of the run.
    let (control, _rx) = SimControl::channel(8);
    let mut console = Console::new(ShowSettings::default(), control, preset());
    console.on_sim_event(SimEvent::Error {
        generation: 1,
        message: message.clone(),
    });
    assert_eq!(console.status().error.as_deref(), Some(message.as_str()));

    // The operator restarts: a new run on the same thread, which steps again.
    h.control.send(SimCommand::Restart(Box::new(preset())));
    let (particles, _) = wait_event(&h, |e| match e {
        SimEvent::Started {
            generation: 2,
            particles,
            ..
        } => Some(*particles),
        _ => None,
    });
    assert_eq!(particles, 3000);
    let until = Instant::now() + Duration::from_secs(60);
    loop {
        assert!(Instant::now() < until, "the restarted run does not step");
        if h.reader.fetch()
            && let Some(s) = h.reader.current().expect("slot")
            && s.generation == 2
            && s.step >= 1
        {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}
