//! The δ explorer's live control (`sim::ensemble::Player`): every state it shows, after
//! any mix of playing, scrubbing, going live and changing one run's δ, is bit for bit
//! the single run of that run's preset at the shown time; the other runs are untouched
//! by a δ change; the A2(t) series are the runs' own diagnostics.

use crate::common::{single_run, small_two_arms, state_bits};
use vplanet::sim::Simulation;
use vplanet::sim::ensemble::{
    A2Sample, Ensemble, History, PlayState, Player, PlayerCommand, RunSpec,
};

fn run_at(delta: f64) -> RunSpec {
    RunSpec::at_delta("two-arms", &small_two_arms(), delta).unwrap()
}

/// Asserts that every run of `player` is its single run (of `specs`) at the shown time.
fn assert_single_runs(player: &Player, specs: &[RunSpec], when: &str) {
    let t = player.shown_time();
    for (k, spec) in specs.iter().enumerate() {
        let run = player.ensemble().run(k).unwrap();
        assert_eq!(run.spec(), spec, "{when}: run {k}'s preset");
        assert_eq!(
            state_bits(run.simulation()),
            state_bits(&single_run(spec, t)),
            "{when}: run {k} ({}) at t = {t} is not its single run",
            spec.label
        );
    }
}

/// Keyframes every 0.1 (budget: plenty), A2 every 0.05.
fn player(deltas: &[f64]) -> Player {
    let specs: Vec<RunSpec> = deltas.iter().map(|&d| run_at(d)).collect();
    let ensemble = Ensemble::from_runs(specs).unwrap();
    Player::new(ensemble, History::new(0.1, 1 << 30), 0.05)
}

fn play_to(player: &mut Player, t: f64) {
    while player.shown_time() < t - 1e-12 {
        player.advance_frame(1.0 / 60.0).unwrap();
    }
}

fn no_progress() -> impl FnMut(&Simulation) -> bool {
    |_| true
}

/// Play, pause, scrub back, play on, go live: each shown state is the single runs'.
#[test]
fn scrubbing_and_going_live_show_the_single_runs() {
    let specs = vec![run_at(0.1), run_at(0.8)];
    let mut p = player(&[0.1, 0.8]);
    play_to(&mut p, 0.5);
    let frontier = p.frontier_time();
    assert_single_runs(&p, &specs, "played to 0.5");
    assert!(
        p.history().len() >= 5,
        "keyframes at 0, 0.1, ..: {}",
        p.history().len()
    );

    p.apply(&PlayerCommand::Pause, &mut no_progress()).unwrap();
    let paused_at = p.advance_frame(0.1).unwrap();
    assert_eq!(paused_at, frontier, "paused: the shown time stays");

    p.apply(&PlayerCommand::ScrubTo(0.23), &mut no_progress())
        .unwrap();
    assert_eq!(p.shown_time(), 0.23);
    assert_eq!(p.state(), PlayState::Paused, "a scrub pauses");
    assert!(!p.is_live());
    assert_single_runs(&p, &specs, "scrubbed to 0.23");

    // Out of the computed span: clamped, not extrapolated.
    p.apply(&PlayerCommand::ScrubTo(99.0), &mut no_progress())
        .unwrap();
    assert_eq!(p.shown_time(), frontier);
    p.apply(&PlayerCommand::ScrubTo(-3.0), &mut no_progress())
        .unwrap();
    assert_eq!(p.shown_time(), 0.0);
    assert!(
        p.apply(&PlayerCommand::ScrubTo(f64::NAN), &mut no_progress())
            .is_err(),
        "NaN is refused"
    );

    p.apply(&PlayerCommand::ScrubTo(0.31), &mut no_progress())
        .unwrap();
    p.apply(&PlayerCommand::Play, &mut no_progress()).unwrap();
    let keyframes = p.history().len();
    play_to(&mut p, 0.4);
    assert_eq!(p.history().len(), keyframes, "a replay takes no keyframes");
    assert_eq!(
        p.frontier_time(),
        frontier,
        "a replay does not move the frontier"
    );
    assert_single_runs(&p, &specs, "replayed to 0.4");

    p.apply(&PlayerCommand::Live, &mut no_progress()).unwrap();
    assert_eq!(p.shown_time(), frontier);
    assert!(p.is_live());
    assert_single_runs(&p, &specs, "live again");
    play_to(&mut p, 0.6);
    assert_single_runs(&p, &specs, "live on to 0.6");
}

/// A new δ for one run: the other run's bits at the shown time do not change, the new
/// run is its single run, and a scrub back shows both runs as they now are.
#[test]
fn changing_one_delta_rewrites_only_that_run() {
    let mut p = player(&[0.1, 0.8]);
    play_to(&mut p, 0.45);
    let p0 = p
        .ensemble()
        .run(0)
        .unwrap()
        .simulation()
        .particles()
        .clone();
    p.apply(&PlayerCommand::ScrubTo(0.35), &mut no_progress())
        .unwrap();
    let other_before = state_bits(p.ensemble().run(0).unwrap().simulation());

    let mut steps = 0usize;
    let mut latest_seen = 0.0f64;
    p.apply(
        &PlayerCommand::SetDelta { run: 1, delta: 0.3 },
        &mut |sim: &Simulation| {
            steps += 1;
            latest_seen = latest_seen.max(sim.time());
            true
        },
    )
    .unwrap();
    let specs = vec![run_at(0.1), run_at(0.3)];
    assert_eq!(p.shown_time(), 0.35, "the shown time stays");
    assert_eq!(
        state_bits(p.ensemble().run(0).unwrap().simulation()),
        other_before,
        "run 0 untouched"
    );
    assert_single_runs(&p, &specs, "after the δ change");
    assert_eq!(p.ensemble().run(1).unwrap().label(), "δ = 0.3");
    assert!(steps > 10, "the catch-up reported its steps ({steps})");
    // Keyframes were taken up to the frontier (0.45), past the shown time: the
    // catch-up went through them, not only to the shown time.
    assert!(
        latest_seen > 0.36,
        "caught up through the keyframes past the shown time 0.35: reached {latest_seen}"
    );

    for t in [0.0, 0.12, 0.45] {
        p.apply(&PlayerCommand::ScrubTo(t), &mut no_progress())
            .unwrap();
        assert_single_runs(&p, &specs, &format!("scrubbed to {t} after the change"));
    }
    // Run 0 at the frontier is the same array as before any of this.
    assert_eq!(
        p.ensemble().run(0).unwrap().simulation().particles().x,
        p0.x
    );
    p.apply(&PlayerCommand::Live, &mut no_progress()).unwrap();
    play_to(&mut p, 0.55);
    assert_single_runs(&p, &specs, "live on after the change");

    let bad = p.apply(
        &PlayerCommand::SetDelta {
            run: 1,
            delta: 12.0,
        },
        &mut no_progress(),
    );
    assert!(bad.unwrap_err().to_string().contains("0 ..= 10"));
    let bad = p.apply(
        &PlayerCommand::SetDelta { run: 7, delta: 0.2 },
        &mut no_progress(),
    );
    assert!(
        bad.unwrap_err()
            .to_string()
            .contains("run 7 does not exist")
    );
    assert_single_runs(&p, &specs, "refused changes change nothing");
}

/// Each run's A2 series: one sample at every 0.05 its time passes, each the A2 of the
/// single run's state at that sample's step (diagnostics computed alone).
#[test]
fn a2_series_are_the_runs_own_diagnostics() {
    let mut p = player(&[0.1, 0.8]);
    play_to(&mut p, 0.4);
    p.apply(
        &PlayerCommand::SetDelta { run: 0, delta: 0.5 },
        &mut no_progress(),
    )
    .unwrap();
    for (k, delta) in [(0usize, 0.5), (1, 0.8)] {
        let series: Vec<A2Sample> = p.samples(k).to_vec();
        assert!(series.len() >= 8, "run {k}: {} samples", series.len());
        assert_eq!(series[0].time, 0.0);
        for w in series.windows(2) {
            assert!(w[1].time > w[0].time, "run {k}: times increase");
            let bin = |t: f64| (t / 0.05).floor();
            assert!(
                bin(w[1].time) > bin(w[0].time),
                "run {k}: one sample per 0.05"
            );
        }
        // The sample at the series' fourth entry is the single run's A2 at that step.
        let s = series[3];
        let mut alone = Simulation::new(&run_at(delta).preset).unwrap();
        while alone.time() < s.time {
            alone.step().unwrap();
        }
        assert_eq!(
            alone.time(),
            s.time,
            "run {k}: the sample is at a step's end"
        );
        let d = alone.diagnostics();
        assert_eq!(d.a2, s.a2, "run {k}: A2 at t = {}", s.time);
        assert_eq!(d.r50, s.r50, "run {k}: r50 at t = {}", s.time);
    }
}
