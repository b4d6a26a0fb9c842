//! What `vplanet export` is asked to do, and the checks made before any work starts.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use std::sync::Arc;

use super::ExportError;
use super::exr_out::ExrSamples;
use super::video::VideoSpec;
use crate::render::panorama::PanoramaKind;
use crate::render::warp::WarpSource;
use crate::render::{CaptionSpec, DomeSettings};
use crate::show::{FramePlan, ScheduledAction};

/// Smallest and largest frame side, pixels.
pub const SIZE_RANGE: std::ops::RangeInclusive<u32> = 512..=8192;
/// Projector frame sides accepted with `--warp`, pixels.
pub const PROJECTOR_SIDE_RANGE: std::ops::RangeInclusive<u32> = 256..=8192;
/// How far the mesh's aspect (its largest |x|) may differ from the projector's: 2 %,
/// the rounding of a mesh with a few dozen columns whose edge nodes stop short of ±aspect.
pub const MESH_ASPECT_TOLERANCE: f32 = 0.02;
/// Frame rates accepted, frames per second.
pub const FPS_RANGE: std::ops::RangeInclusive<f64> = 1.0..=240.0;
/// Frame numbers have five digits (fulldome convention `NAME_00001.png`).
pub const MAX_FRAMES: u64 = 99_999;
/// Estimated PNG size as a fraction of the raw RGB size. Domemaster frames are mostly
/// black outside and inside the cloud; measured compressed sizes of rendered clouds were
/// 5-25 % of raw, so 0.4 leaves a margin without refusing exports that would fit.
pub const PNG_SIZE_ESTIMATE: f64 = 0.4;
/// Estimated EXR size as a fraction of the raw samples (ZIP of mostly black frames).
pub const EXR_SIZE_ESTIMATE: f64 = 0.5;

/// The frame files an export writes (`--format`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FrameFormat {
    /// sRGB PNG, 8 or 16 bits (`--bit-depth`): the fulldome delivery.
    #[default]
    Png,
    /// Linear-light OpenEXR with the column density (`src/export/exr_out.rs`).
    Exr(ExrSamples),
}

impl FrameFormat {
    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Png => "png",
            Self::Exr(_) => "exr",
        }
    }
}

/// Options of `vplanet export` (see `docs/rendering.md`). Plain data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ExportOptions {
    /// Preset name or file (`--preset`).
    pub preset: String,
    /// `section.key=value` overrides (`--set`, repeatable).
    pub overrides: Vec<String>,
    /// Output directory (`--out`); created when missing.
    pub out_dir: PathBuf,
    /// File name prefix (`--prefix`, default `frame`): `frame_00001.png`, ...
    pub prefix: String,
    /// Frames per second of the show (`--fps`, 1..=240, default 30).
    pub fps: f64,
    /// Length of the show, seconds (`--duration`, > 0, default 10).
    pub duration_s: f64,
    /// Simulation time per second of show (`--time-scale`, > 0, default 1).
    pub time_scale: f64,
    /// Frame side, pixels (`--size`, 512..=8192, default 4096).
    pub size_px: u32,
    /// PNG bit depth (`--bit-depth`, 8 or 16, default 8).
    pub bit_depth: u8,
    /// Continue after the last complete frame (`--resume`).
    pub resume: bool,
    /// The frame files (`--format png|exr|exr-float`).
    pub frame_format: FrameFormat,
    /// Whether frame files are written (false: `--video` without `--out`).
    pub write_frames: bool,
    /// Only the frames numbered `A..=B` (`--frames A..B`, file numbers, 1-based), with
    /// the bytes the full export writes for them.
    pub frame_numbers: Option<[u64; 2]>,
    /// A video of the frames through ffmpeg (`--video`).
    pub video: Option<VideoSpec>,
    /// Camera orbit speed about the cloud, degrees of yaw per second of show (default 0).
    pub orbit_deg_per_s: f64,
    /// Parallel PNG encoder threads (default 2; at least 1).
    pub encoder_threads: usize,
    /// Simulation worker threads of the export's own pool (`--threads`; 0, the default:
    /// one per core). The pool lives on the export's simulation thread and is joined
    /// with it.
    pub sim_threads: usize,
    /// How the frames look.
    pub settings: DomeSettings,
    /// 360° frames instead of the dome view (`--projection equirect|cubemap`): `--size`
    /// is then the frame height (equirect `2S × S`, cube map `3S/2 × S`).
    pub panorama: Option<PanoramaKind>,
    /// Spherical-mirror warp mesh (`--warp`): a `.data` file or the built-in
    /// `mirror-16x9`; the `--size` domemaster is drawn through it.
    pub warp: Option<WarpSource>,
    /// Projector frame size with `--warp` (`--projector-size WxH`).
    pub projector_size_px: Option<[u32; 2]>,
    /// A show's frames (`--show`): per frame the dome settings, the
    /// simulation time and the simulation actions, instead of the fixed orbit and time
    /// scale. One entry per frame. Not part of settings files.
    #[serde(skip)]
    pub plan: Option<Arc<Vec<FramePlan>>>,
    /// Where an explorer's clouds go on the dome (frames with several clouds,
    /// [`super::FrameData::clouds`]).
    pub explorer_layout: crate::render::explorer::ExplorerLayout,
}

impl Default for ExportOptions {
    fn default() -> Self {
        Self {
            preset: String::new(),
            overrides: Vec::new(),
            out_dir: PathBuf::from("out"),
            prefix: "frame".into(),
            fps: 30.0,
            duration_s: 10.0,
            time_scale: 1.0,
            size_px: 4096,
            bit_depth: 8,
            resume: false,
            frame_format: FrameFormat::Png,
            write_frames: true,
            frame_numbers: None,
            video: None,
            orbit_deg_per_s: 0.0,
            encoder_threads: 2,
            sim_threads: 0,
            settings: DomeSettings::default(),
            panorama: None,
            warp: None,
            projector_size_px: None,
            plan: None,
            explorer_layout: Default::default(),
        }
    }
}

/// An [`ExportError::InvalidOption`] (the video's checks use it too).
pub(super) fn invalid(
    flag: &'static str,
    value: impl ToString,
    reason: &'static str,
    allowed: impl ToString,
) -> ExportError {
    ExportError::InvalidOption {
        flag,
        value: value.to_string(),
        reason,
        allowed: allowed.to_string(),
    }
}

impl ExportOptions {
    /// Number of frames: `round(fps × duration)`.
    pub fn frame_count(&self) -> u64 {
        (self.fps * self.duration_s).round().max(0.0) as u64
    }

    /// Simulation time shown by frame `index` (0-based; file number `index + 1`):
    /// `index × time_scale / fps`, or the show's, computed the same way on every run.
    pub fn frame_time(&self, index: u64) -> f64 {
        match self.plan_of(index) {
            Some(p) => p.frame.sim_time,
            None => index as f64 * self.time_scale / self.fps,
        }
    }

    fn plan_of(&self, index: u64) -> Option<&FramePlan> {
        self.plan.as_ref()?.get(usize::try_from(index).ok()?)
    }

    /// The show's simulation actions to apply before frame `index` (none without one).
    pub fn frame_events(&self, index: u64) -> &[ScheduledAction] {
        self.plan_of(index).map_or(&[], |p| &p.events)
    }

    /// How frame `index` looks: the show's settings, or `settings` turned by the
    /// `--orbit` rate.
    pub fn frame_settings(&self, index: u64) -> DomeSettings {
        if let Some(p) = self.plan_of(index) {
            return p.frame.settings.clone();
        }
        let mut settings = self.settings.clone();
        let seconds = index as f64 / self.fps;
        settings.orbit_yaw_deg = (f64::from(settings.orbit_yaw_deg)
            + self.orbit_deg_per_s * seconds)
            .rem_euclid(360.0) as f32;
        settings
    }

    /// The caption over frame `index` (a show's; none without one).
    pub fn frame_caption(&self, index: u64) -> Option<CaptionSpec> {
        self.plan_of(index)?
            .frame
            .caption
            .as_ref()
            .map(|c| c.spec())
    }

    /// The frame indices (0-based) this export writes: `--frames A..B` as `A-1..B`,
    /// else every frame.
    pub fn frames_to_write(&self) -> std::ops::Range<u64> {
        match self.frame_numbers {
            Some([a, b]) => a.saturating_sub(1)..b.min(self.frame_count()),
            None => 0..self.frame_count(),
        }
    }

    /// File name of frame `index` (0-based): `PREFIX_{index+1:05}.png` (`.exr`).
    pub fn frame_name(&self, index: u64) -> String {
        format!(
            "{}_{:05}.{}",
            self.prefix,
            index + 1,
            self.frame_format.extension()
        )
    }

    /// Path of frame `index`.
    pub fn frame_path(&self, index: u64) -> PathBuf {
        self.out_dir.join(self.frame_name(index))
    }

    /// Temporary path frame `index` is written to before the rename.
    pub fn temp_path(&self, index: u64) -> PathBuf {
        self.out_dir
            .join(format!(".{}.tmp", self.frame_name(index)))
    }

    /// Size of the written frames, pixels: the `--size` square, the projector size with
    /// `--warp`, or the 360° frame for `--size` as its height.
    pub fn frame_size_px(&self) -> [u32; 2] {
        match (self.panorama, self.projector_size_px) {
            (Some(kind), _) => kind.frame_size(self.size_px),
            (None, Some(p)) if self.warp.is_some() => p,
            _ => [self.size_px, self.size_px],
        }
    }

    /// Estimated bytes of one frame file.
    pub fn estimated_frame_bytes(&self) -> u64 {
        let [w, h] = self.frame_size_px();
        let pixels = f64::from(w) * f64::from(h);
        match self.frame_format {
            FrameFormat::Png => {
                (pixels * 3.0 * f64::from(self.bit_depth) / 8.0 * PNG_SIZE_ESTIMATE) as u64
            }
            FrameFormat::Exr(samples) => {
                let bytes = if samples == ExrSamples::Half {
                    2.0
                } else {
                    4.0
                };
                (pixels * 4.0 * bytes * EXR_SIZE_ESTIMATE) as u64
            }
        }
    }

    /// Checks every option without touching the disk: flag ranges and view settings.
    pub fn validate_values(&self) -> Result<(), ExportError> {
        if self.preset.trim().is_empty() {
            return Err(invalid(
                "--preset",
                "\"\"",
                "missing",
                "a preset name or file",
            ));
        }
        if !SIZE_RANGE.contains(&self.size_px) {
            return Err(invalid(
                "--size",
                self.size_px,
                "frame side out of range",
                "512..=8192 pixels",
            ));
        }
        if !self.fps.is_finite() || !FPS_RANGE.contains(&self.fps) {
            return Err(invalid(
                "--fps",
                self.fps,
                "frame rate out of range",
                "1..=240 frames per second",
            ));
        }
        if !self.duration_s.is_finite() || self.duration_s <= 0.0 {
            return Err(invalid(
                "--duration",
                self.duration_s,
                "must be positive",
                "> 0 seconds",
            ));
        }
        let frames = self.frame_count();
        if frames == 0 || frames > MAX_FRAMES {
            return Err(invalid(
                "--duration",
                self.duration_s,
                "gives a frame count out of range",
                format!(
                    "1..={MAX_FRAMES} frames at --fps {} (five-digit frame numbers)",
                    self.fps
                ),
            ));
        }
        if !self.time_scale.is_finite() || self.time_scale <= 0.0 {
            return Err(invalid(
                "--time-scale",
                self.time_scale,
                "must be positive",
                "> 0 simulation time units per second",
            ));
        }
        if !matches!(self.bit_depth, 8 | 16) {
            return Err(invalid(
                "--bit-depth",
                self.bit_depth,
                "unsupported PNG bit depth",
                "8 or 16",
            ));
        }
        if self.prefix.is_empty()
            || self.prefix.contains(['/', '\\'])
            || self.prefix.starts_with('.')
        {
            return Err(invalid(
                "--prefix",
                &self.prefix,
                "not a plain file name prefix",
                "non-empty, no '/', not starting with '.'",
            ));
        }
        if !self.orbit_deg_per_s.is_finite() {
            return Err(invalid(
                "--orbit",
                self.orbit_deg_per_s,
                "must be finite",
                "degrees per second",
            ));
        }
        self.validate_outputs(frames)?;
        if let Some(plan) = &self.plan {
            if plan.len() as u64 != frames {
                return Err(invalid(
                    "--show",
                    plan.len(),
                    "planned frames differ from the frame count",
                    frames,
                ));
            }
            // Every frame's settings, before any work (the renderer would refuse
            // them mid-export).
            for p in plan.iter() {
                let caption = p.frame.caption.as_ref().map(|c| c.spec());
                p.frame
                    .settings
                    .validate()
                    .and_then(|()| caption.map_or(Ok(()), |c| c.validate()))
                    .map_err(|e| ExportError::InvalidOption {
                        flag: "--show",
                        value: format!(
                            "{} = {} at show time {} s",
                            e.name, e.value, p.frame.show_time_s
                        ),
                        reason: "render setting out of range",
                        allowed: e.allowed.into(),
                    })?;
            }
        }
        self.validate_dome_output()?;
        self.settings
            .validate()
            .map_err(|e| ExportError::InvalidOption {
                flag: e.name,
                value: e.value,
                reason: "render setting out of range",
                allowed: e.allowed.into(),
            })?;
        Ok(())
    }

    /// `--frames`, `--format`, `--video`, `--out` and `--resume` together.
    fn validate_outputs(&self, frames: u64) -> Result<(), ExportError> {
        if let Some([a, b]) = self.frame_numbers
            && !(1 <= a && a <= b && b <= frames)
        {
            return Err(invalid(
                "--frames",
                format!("{a}..{b}"),
                "not a range of this export's frame numbers",
                format!("A..B with 1 <= A <= B <= {frames} (the frame count)"),
            ));
        }
        if let FrameFormat::Exr(_) = self.frame_format {
            if self.panorama.is_some() || self.warp.is_some() {
                return Err(invalid(
                    "--format",
                    "exr",
                    "EXR frames are the dome view's linear light",
                    "--projection fisheye or perspective, without --warp",
                ));
            }
            if self.video.is_some() {
                return Err(invalid(
                    "--format",
                    "exr",
                    "a video is made of the display frames, not linear light",
                    "--video with PNG frames (the default) or none",
                ));
            }
        }
        match &self.video {
            Some(video) => {
                video.validate_values(self.frame_size_px())?;
                if self.resume {
                    return Err(invalid(
                        "--resume",
                        "given",
                        "a video is encoded in one piece",
                        "--resume without --video (frames only), or the whole --video again",
                    ));
                }
            }
            None if !self.write_frames => {
                return Err(invalid(
                    "--out",
                    "missing",
                    "nothing to write",
                    "--out DIR for frames, --video FILE, or both",
                ));
            }
            None => {}
        }
        Ok(())
    }

    /// The 360° and warp options: exclusive, a projector size with a warp
    /// only, and a mesh that reads and fits the projector's aspect.
    fn validate_dome_output(&self) -> Result<(), ExportError> {
        if self.panorama.is_some() && self.warp.is_some() {
            return Err(invalid(
                "--warp",
                self.warp
                    .as_ref()
                    .map(ToString::to_string)
                    .unwrap_or_default(),
                "a warp needs the dome projection",
                "--projection fisheye with --warp",
            ));
        }
        match (&self.warp, self.projector_size_px) {
            (None, Some([w, h])) => Err(invalid(
                "--projector-size",
                format!("{w}x{h}"),
                "only used with --warp",
                "--warp FILE --projector-size WxH",
            )),
            (Some(name), None) => Err(invalid(
                "--warp",
                name.to_string(),
                "needs the projector's frame size",
                "--projector-size WxH, e.g. 1920x1080",
            )),
            (Some(name), Some([w, h])) => {
                if !PROJECTOR_SIDE_RANGE.contains(&w) || !PROJECTOR_SIDE_RANGE.contains(&h) {
                    return Err(invalid(
                        "--projector-size",
                        format!("{w}x{h}"),
                        "projector side out of range",
                        "256..=8192 pixels per side",
                    ));
                }
                let mesh = name.load()?;
                let mesh_aspect = mesh.aspect();
                let aspect = w as f32 / h as f32;
                if (mesh_aspect / aspect - 1.0).abs() > MESH_ASPECT_TOLERANCE {
                    return Err(invalid(
                        "--projector-size",
                        format!("{w}x{h}"),
                        "aspect differs from the mesh's (its largest |x|)",
                        format!("an aspect of {mesh_aspect:.4} within 2 %, as in the mesh {name}"),
                    ));
                }
                Ok(())
            }
            (None, None) => Ok(()),
        }
    }

    /// [`Self::validate_values`], then the video's folder (see
    /// [`VideoSpec::prepare_path`]) and the output directory: created if missing,
    /// writable (a probe file is written and removed), and holding at least the
    /// estimated size of the frames still to write (`first_missing..` the range's end).
    pub fn validate(&self, first_missing: u64) -> Result<(), ExportError> {
        self.validate_values()?;
        if let Some(video) = &self.video {
            video.prepare_path()?;
        }
        if !self.write_frames {
            return Ok(());
        }
        let dir = &self.out_dir;
        let not_writable = |source| ExportError::OutputNotWritable {
            path: dir.clone(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(not_writable)?;
        let probe = dir.join(format!(".{}.write-probe", self.prefix));
        std::fs::write(&probe, b"probe").map_err(not_writable)?;
        std::fs::remove_file(&probe).map_err(not_writable)?;
        let frames = self.frames_to_write().end.saturating_sub(first_missing);
        let needed = frames.saturating_mul(self.estimated_frame_bytes());
        if let Some(available) = free_bytes(dir)
            && available < needed
        {
            return Err(ExportError::NotEnoughDisk {
                path: dir.clone(),
                frames,
                needed_mib: needed >> 20,
                available_mib: available >> 20,
            });
        }
        Ok(())
    }
}

/// Free bytes for unprivileged users on the file system holding `dir` (`None` where
/// unknown).
#[cfg(unix)]
pub fn free_bytes(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let path = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut stat = std::mem::MaybeUninit::<libc::statvfs>::zeroed();
    // SAFETY: `path` is a valid NUL-terminated string and `stat` points to writable
    // memory of the right type; statvfs only writes into it.
    let rc = unsafe { libc::statvfs(path.as_ptr(), stat.as_mut_ptr()) };
    if rc != 0 {
        return None;
    }
    // SAFETY: statvfs returned 0, so it filled the struct.
    let stat = unsafe { stat.assume_init() };
    #[allow(clippy::unnecessary_cast)] // the field types differ between platforms
    Some((stat.f_bavail as u64).saturating_mul(stat.f_frsize as u64))
}

/// Free bytes: unknown on this platform.
#[cfg(not(unix))]
pub fn free_bytes(_dir: &Path) -> Option<u64> {
    None
}
