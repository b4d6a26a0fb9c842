//! Errors of the simulation library.

/// A preset (file, embedded text or `--set` override) that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// Placeholder.
    #[error("{0}")]
    Invalid(String),
}

/// A failure while simulating.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Placeholder.
    #[error("{0}")]
    Invalid(String),
}
