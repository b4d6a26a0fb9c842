//! `vplanet show --frame-log FILE`: one CSV line per frame (frame times, display and
//! simulation time), for benchmarks and smoke tests. The header and every row come
//! from one named row type, [`FrameRow`].

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use super::AppError;

/// One frame of the log.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameRow {
    /// Frame index (0-based).
    pub frame: u64,
    /// Wall time since the previous frame, ms.
    pub wall_ms: f64,
    /// Work of this frame (everything the show did in it), ms.
    pub frame_work_ms: f64,
    /// Dome image render (upload + draw), ms.
    pub dome_ms: f64,
    /// Blit onto the dome window and present, ms.
    pub dome_window_ms: f64,
    /// Console (egui) draw and present, ms.
    pub console_ms: f64,
    /// Displayed simulation time.
    pub display_time: f64,
    /// Time of the newest simulation state received.
    pub newest_sim_time: f64,
    /// Simulation steps per second (smoothed).
    pub steps_per_s: f64,
    /// Particles drawn.
    pub drawn: usize,
    /// Dome image width, pixels.
    pub dome_w: u32,
    /// Dome image height, pixels.
    pub dome_h: u32,
}

impl FrameRow {
    /// The CSV columns, in the order of [`Self::csv`].
    pub const COLUMNS: [&'static str; 12] = [
        "frame",
        "wall_ms",
        "frame_work_ms",
        "dome_ms",
        "dome_window_ms",
        "console_ms",
        "display_time",
        "newest_sim_time",
        "steps_per_s",
        "drawn",
        "dome_w",
        "dome_h",
    ];

    /// The row as CSV values, in [`Self::COLUMNS`] order.
    pub fn csv(&self) -> String {
        format!(
            "{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.6},{:.6},{:.3},{},{},{}",
            self.frame,
            self.wall_ms,
            self.frame_work_ms,
            self.dome_ms,
            self.dome_window_ms,
            self.console_ms,
            self.display_time,
            self.newest_sim_time,
            self.steps_per_s,
            self.drawn,
            self.dome_w,
            self.dome_h,
        )
    }
}

/// The open log file.
pub struct FrameLog {
    out: BufWriter<File>,
}

impl FrameLog {
    /// Creates `path` and writes the header.
    pub fn create(path: &Path) -> Result<Self, AppError> {
        let io = |source| AppError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut out = BufWriter::new(File::create(path).map_err(io)?);
        writeln!(out, "{}", FrameRow::COLUMNS.join(",")).map_err(io)?;
        Ok(Self { out })
    }

    /// Appends one row and flushes it, so a reader following the file while the show
    /// runs (the live soak, `tests/cpu/live_soak.rs`) sees every frame within its frame;
    /// one small write per frame costs microseconds. A failed write is not worth
    /// stopping the show for: the log is a measurement aid (a short log shows it).
    pub fn write(&mut self, row: &FrameRow) {
        let _ = writeln!(self.out, "{}", row.csv());
        let _ = self.out.flush();
    }

    /// Flushes what is buffered (on the last frame).
    pub fn flush(&mut self) {
        let _ = self.out.flush();
    }
}

/// Smooths the frame and dome render times shown in the console (0.9 / 0.1; the first
/// value as it is). `dome_ms` is `None` on frames that did not render the dome.
pub fn smooth_frame_times(f: &mut crate::ui::FrameStats, frame_ms: f64, dome_ms: Option<f64>) {
    let smooth = |old: f64, new: f64| {
        if old == 0.0 {
            new
        } else {
            0.9 * old + 0.1 * new
        }
    };
    f.frame_ms = smooth(f.frame_ms, frame_ms);
    if let Some(d) = dome_ms {
        f.dome_ms = smooth(f.dome_ms, d);
    }
}
