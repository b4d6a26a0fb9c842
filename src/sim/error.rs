//! Errors of the simulation library.

/// A preset (file, embedded text or `--set` override) that cannot be used.
///
/// Every variant names where the bad input came from (`source`: a file path, an
/// embedded preset name or `--set`), the key and, for range errors, the value and
/// the allowed range, so an operator can fix it without reading code.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The name is neither an embedded preset nor a readable file.
    #[error(
        "preset '{name}' not found: it is not one of the built-in presets ({known}) and not a readable file ({reason})"
    )]
    NotFound {
        /// What the user asked for.
        name: String,
        /// The built-in preset names, comma separated.
        known: String,
        /// Why reading it as a file failed.
        reason: String,
    },
    /// The text is not valid TOML.
    #[error("{source_name}: malformed TOML: {message}")]
    Syntax {
        /// File path or preset name.
        source_name: String,
        /// The TOML parser's message (with line and column).
        message: String,
    },
    /// The TOML is valid but does not match the preset schema (unknown key, wrong type,
    /// unknown choice).
    #[error("{source_name}: {message}")]
    Schema {
        /// File path or preset name.
        source_name: String,
        /// The deserializer's message (names the key and what was expected).
        message: String,
    },
    /// A `--set` override that is not of the form `section.key=value`.
    #[error("--set '{text}': {reason}")]
    Override {
        /// The override as given.
        text: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A value outside its allowed range.
    #[error("{source_name}: {key} = {value} is out of range: allowed {allowed}")]
    Range {
        /// File path or preset name.
        source_name: String,
        /// `section.key`.
        key: String,
        /// The value as given.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
}

/// A failure while simulating.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The preset is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A NaN or infinite value appeared.
    #[error("non-finite {quantity} at step {step} (t = {time}): the run is stopped")]
    NonFinite {
        /// The step at which it appeared (1-based count of completed steps).
        step: u64,
        /// Simulation time at the start of that step.
        time: f64,
        /// Which quantity (e.g. "density grid", "particle velocity").
        quantity: &'static str,
    },
    /// The time step collapsed to zero or below its floor.
    #[error("time step {time_step} at t = {time} is not positive: {reason}")]
    TimeStep {
        /// The offending step.
        time_step: f64,
        /// Simulation time.
        time: f64,
        /// Why.
        reason: String,
    },
    /// An output asked for at a time the last step does not span.
    #[error(
        "output time {requested} is outside the last step, [{from}, {to}]: outputs are \
         predicted from the step that first reaches or passes their time (advance_past first)"
    )]
    OutputTime {
        /// The time asked for.
        requested: f64,
        /// Start of the last step (`time - last_time_step`).
        from: f64,
        /// The simulation time.
        to: f64,
    },
    /// A panic inside the simulation, caught by the thread that ran it (the live show's
    /// simulation thread): the run is stopped, the thread goes on.
    #[error(
        "the simulation panicked during {during}: {message}; the run is stopped (the dome \
         keeps its last state): restart or load a preset to go on"
    )]
    Panicked {
        /// What was running (e.g. `step 12 (t = 0.31)`).
        during: String,
        /// The panic's message.
        message: String,
    },
}
