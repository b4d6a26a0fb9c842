//! Quit signals for the live show: SIGINT (Ctrl-C), SIGTERM (a show-control system or
//! `kill`) and SIGHUP (the terminal closed) set a flag that the frame loop checks, so the
//! show saves its settings, shuts down in order and exits 0, as through the Quit dialog.
//!
//! A second signal while the first is being handled ends the process at once (status
//! 130), so a shutdown that hangs can always be interrupted.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};

use super::AppError;

/// Registers the handlers (once per call; the show calls it once) and returns the flag
/// they set. The handlers only store to an atomic: async-signal-safe.
pub fn quit_flag() -> Result<Arc<AtomicBool>, AppError> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM, SIGHUP] {
        // Order matters: the conditional exit is checked before the flag is set, so it
        // fires only on the second signal.
        signal_hook::flag::register_conditional_shutdown(signal, 130, flag.clone())
            .and_then(|_| signal_hook::flag::register(signal, flag.clone()))
            .map_err(|source| AppError::Signals { signal, source })?;
    }
    Ok(flag)
}
