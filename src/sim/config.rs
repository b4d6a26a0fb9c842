//! Presets: what to simulate.

/// A complete simulation description (skeleton).
#[derive(Clone, Debug, Default)]
pub struct Preset {}

impl Preset {
    /// Loads a preset by embedded name or file path, applying `section.key=value` overrides.
    pub fn load(name_or_path: &str, overrides: &[String]) -> Result<Self, crate::sim::ConfigError> {
        let _ = (name_or_path, overrides);
        Ok(Self {})
    }
}
