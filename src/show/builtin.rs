//! The shows shipped in `assets/shows/`, embedded in the binary (`vplanet shows`).

/// One built-in show: its name and TOML text.
#[derive(Clone, Copy, Debug)]
pub struct BuiltinShow {
    /// Name without `.toml`.
    pub name: &'static str,
    /// The file's text.
    pub text: &'static str,
}

macro_rules! builtin_shows {
    ($($name:literal),* $(,)?) => {
        &[$(BuiltinShow { name: $name, text: include_str!(concat!("../../assets/shows/", $name, ".toml")) }),*]
    };
}

/// The shows embedded in the binary, in display order.
pub fn builtin() -> &'static [BuiltinShow] {
    builtin_shows!("two-arms", "delta-tour")
}

/// The built-in show named `name`.
pub fn find(name: &str) -> Option<&'static BuiltinShow> {
    builtin().iter().find(|b| b.name == name)
}

/// The built-in names, comma separated (for messages).
pub fn names() -> String {
    builtin()
        .iter()
        .map(|b| b.name)
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every shipped show parses, its presets load, and every frame it plans has valid
    /// settings.
    #[test]
    fn shipped_shows_parse_and_load_their_presets() {
        for b in builtin() {
            let file = super::super::parse::parse(b.text, b.name)
                .unwrap_or_else(|e| panic!("{}: {e}", b.name));
            assert!(file.title.is_some(), "{} has a title", b.name);
            let show = super::super::Show::new(file, super::super::Base::default());
            let presets = show
                .load_presets(None, &[])
                .unwrap_or_else(|e| panic!("{}: {e}", b.name));
            assert!(show.duration_s() > 0.0);
            // Every frame's settings are valid (what the exporter checks up front).
            let frames = (show.duration_s() * 10.0).round() as u64;
            for p in show.plan(&presets, 10.0, frames) {
                p.frame
                    .settings
                    .validate()
                    .unwrap_or_else(|e| panic!("{} at {} s: {e}", b.name, p.frame.show_time_s));
            }
        }
    }

    /// The δ tour restarts through δ = 0.3, 0.5, 0.8 after starting at 0.1, each run
    /// run for 12 s at 0.6 (simulation time 7.2) before the next, with a caption naming
    /// its δ; then the explorer runs the four side by side for 12 s.
    #[test]
    fn delta_tour_restarts_through_the_deltas() {
        use super::super::{Base, Show, SimAction, parse::parse};
        let b = find("delta-tour").unwrap();
        let show = Show::new(parse(b.text, b.name).unwrap(), Base::default());
        let presets = show.load_presets(None, &[]).unwrap();
        assert!(presets.initial.source_name.contains("delta-0.1"));
        let restarts: Vec<(f64, String)> = show
            .events(&presets)
            .into_iter()
            .filter_map(|e| match e.action {
                SimAction::Restart(p) => Some((e.show_time_s, p.source_name.clone())),
                SimAction::Temperature(_) | SimAction::Explore(_) => None,
            })
            .collect();
        assert_eq!(restarts.len(), 3);
        // Then the four side by side from t = 48: the explorer at the tour's δ.
        let explore: Vec<(f64, Vec<f64>)> = show
            .events(&presets)
            .into_iter()
            .filter_map(|e| match e.action {
                SimAction::Explore(runs) => {
                    Some((e.show_time_s, runs.iter().map(|r| r.delta()).collect()))
                }
                _ => None,
            })
            .collect();
        assert_eq!(explore, [(48.0, vec![0.1, 0.3, 0.5, 0.8])]);
        assert!((show.sim_time(59.999) - 7.2).abs() < 0.01);
        for ((t, name), (want_t, delta)) in
            restarts
                .iter()
                .zip([(12.0, "0.3"), (24.0, "0.5"), (36.0, "0.8")])
        {
            assert_eq!(*t, want_t);
            assert!(name.contains(&format!("delta-{delta}")), "{name}");
            assert!(
                (show.sim_time(want_t - 0.001) - 7.2).abs() < 0.01,
                "0.6 per second for 12 s"
            );
            let caption = show.sample(want_t + 5.0).caption.unwrap();
            assert!(
                caption.text.contains(&format!("δ = {delta}")),
                "{}",
                caption.text
            );
            assert_eq!(caption.opacity, 1.0);
        }
    }
}
