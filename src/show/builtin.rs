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

    /// Every shipped show parses, and its presets load.
    #[test]
    fn shipped_shows_parse_and_load_their_presets() {
        for b in builtin() {
            let file = super::super::parse::parse(b.text, b.name)
                .unwrap_or_else(|e| panic!("{}: {e}", b.name));
            assert!(file.title.is_some(), "{} has a title", b.name);
            let show = super::super::Show::new(file, super::super::Base::default());
            show.load_presets(None, &[])
                .unwrap_or_else(|e| panic!("{}: {e}", b.name));
            assert!(show.duration_s() > 0.0);
        }
    }
}
