//! `vplanet show --osc`: once per frame the window drains the listener's bounded channel
//! into the console's intents ([`Console::apply_remote`], the same path as its widgets
//! and keys), counts what the console refuses, and publishes the status that
//! `/vplanet/status` answers (`docs/osc.md`).

use crate::osc::OscLink;
use crate::ui::{Console, OscPanel, WindowState};

/// Starts the listener on `address` and the feedback to `feedback`, logging where
/// (stderr; a non-loopback address says that it is reachable from the network).
pub fn start(
    address: std::net::SocketAddr,
    feedback: &[std::net::SocketAddr],
) -> Result<OscLink, crate::osc::OscError> {
    let link = OscLink::start(address, feedback)?;
    for to in feedback {
        eprintln!("vplanet show: OSC feedback to {to}");
    }
    let bound = link.local_addr();
    if bound.ip().is_loopback() {
        eprintln!("vplanet show: OSC listening on {bound}");
    } else {
        eprintln!(
            "vplanet show: OSC listening on {bound} (not loopback: reachable from the \
             network, as asked by --osc)"
        );
    }
    Ok(link)
}

/// Carries out the commands received since the last frame, then publishes the status
/// (`display_time`: the simulation time on the dome) and hands the console the counts.
pub fn apply(link: &OscLink, console: &mut Console, display_time: f64, window: &mut WindowState) {
    for cmd in link.drain() {
        if let Err(r) = console.apply_remote(cmd) {
            link.refuse(&r);
        }
    }
    // `commands_applied` is set by `publish`.
    link.publish(console.osc_status(display_time, fps(window)));
    window.osc = Some(OscPanel {
        address: link.local_addr().to_string(),
        counts: link.counts(),
        subscribers: link.subscriber_count(),
    });
}

/// Frames per second of the render loop, from the smoothed frame time (0 before the
/// first frame): what the OSC and web status report.
pub(super) fn fps(window: &WindowState) -> f32 {
    let frame_ms = window.frame.frame_ms;
    if frame_ms > 0.0 {
        (1000.0 / frame_ms) as f32
    } else {
        0.0
    }
}
