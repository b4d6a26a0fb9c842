//! The console's export ([`ConsoleExport`]): the PNG-sequence job the Record button
//! starts on its own thread, and the status the export panel shows.

use super::super::export_job::{ExportJob, ExportStart};
use super::sim_link::SimLink;
use crate::protocol::SimCommand;
use crate::ui::{ExportFrom, ExportRequest, ExportStatus};

/// The running (or last) export started from the console.
#[derive(Default)]
pub(super) struct ConsoleExport {
    job: Option<ExportJob>,
    status: ExportStatus,
}

impl ConsoleExport {
    /// Starts `request` on its own thread (`vplanet-export`); "from now" asks the
    /// simulation for a copy of the live run first.
    pub(super) fn start(&mut self, request: ExportRequest, sim: &mut SimLink) {
        let start = match request.from {
            ExportFrom::Start(preset) => ExportStart::FromStart(preset),
            ExportFrom::Now => {
                let (tx, rx) = crossbeam_channel::bounded(1);
                sim.send(SimCommand::Snapshot(tx));
                ExportStart::FromNow(rx)
            }
        };
        match ExportJob::start(request.options, start) {
            Ok(job) => {
                self.job = Some(job);
                self.status = ExportStatus::default();
            }
            Err(e) => {
                self.job = None;
                self.status = ExportStatus {
                    message: Some(e.to_string()),
                    ..ExportStatus::default()
                };
            }
        }
    }

    /// Stops the running export after the frames in flight.
    pub(super) fn cancel(&self) {
        if let Some(j) = &self.job {
            j.cancel();
        }
    }

    /// The export's status now (for the console).
    pub(super) fn status(&mut self) -> ExportStatus {
        if let Some(job) = &mut self.job {
            self.status = job.status();
        }
        self.status.clone()
    }
}
