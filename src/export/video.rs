//! `vplanet export --video`: the rendered frames piped to the system's `ffmpeg` as raw
//! RGBA over its standard input (no frames on disk), into a hidden name beside the
//! video that is renamed only when ffmpeg has finished: a killed export leaves no
//! half-written file under the video's name.
//!
//! ffmpeg is found at run time (`VPLANET_FFMPEG`, else `ffmpeg` on `PATH`), and its
//! encoder for the codec asked for is checked, before any frame is simulated.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

use serde::{Deserialize, Serialize};

use super::ExportError;
use super::options::invalid;
use super::png_out::Pixels;

/// The environment variable naming the ffmpeg program (default: `ffmpeg` on `PATH`).
pub const PROGRAM_ENV: &str = "VPLANET_FFMPEG";
/// The constant-rate factors libx264 and libx265 take.
pub const CRF_RANGE: std::ops::RangeInclusive<u8> = 0..=51;
/// Bytes of ffmpeg's error output kept for an error message.
const STDERR_TAIL_BYTES: usize = 4000;

/// The video codecs (`--codec`).
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Serialize,
    Deserialize,
    strum::EnumString,
    strum::Display,
    strum::VariantNames,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
pub enum VideoCodec {
    /// H.264 (libx264), 4:2:0, 8 bits: previews and playback anywhere.
    H264,
    /// H.265 (libx265), 4:2:0, 8 bits (10 from 16-bit frames).
    Hevc,
    /// ProRes 4444 (prores_ks), 4:4:4, 10 bits: the editing suites' intermediate.
    Prores,
    /// FFV1 (level 3), planar RGB, 8 or 16 bits: lossless, the frames' exact pixels.
    Ffv1,
}

impl VideoCodec {
    /// The ffmpeg encoder it needs.
    pub fn encoder(self) -> &'static str {
        match self {
            Self::H264 => "libx264",
            Self::Hevc => "libx265",
            Self::Prores => "prores_ks",
            Self::Ffv1 => "ffv1",
        }
    }

    /// Whether `--crf` applies.
    pub fn takes_crf(self) -> bool {
        matches!(self, Self::H264 | Self::Hevc)
    }

    /// Whether its chroma is subsampled 4:2:0 (frame sides must be even).
    fn subsampled(self) -> bool {
        matches!(self, Self::H264 | Self::Hevc)
    }

    /// The default constant-rate factor (visually lossless for these clouds).
    fn default_crf(self) -> u8 {
        match self {
            Self::Hevc => 20,
            _ => 18,
        }
    }
}

/// The containers, from the video's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Container {
    /// `.mp4`: H.264 and H.265.
    Mp4,
    /// `.mov`: H.264, H.265 and ProRes.
    Mov,
    /// `.mkv`: every codec.
    Mkv,
}

impl Container {
    /// ffmpeg's muxer name.
    fn muxer(self) -> &'static str {
        match self {
            Self::Mp4 => "mp4",
            Self::Mov => "mov",
            Self::Mkv => "matroska",
        }
    }

    /// The codec when `--codec` is not given.
    fn default_codec(self) -> VideoCodec {
        match self {
            Self::Mp4 => VideoCodec::H264,
            Self::Mov => VideoCodec::Prores,
            Self::Mkv => VideoCodec::Ffv1,
        }
    }

    fn holds(self, codec: VideoCodec) -> bool {
        match self {
            Self::Mp4 => matches!(codec, VideoCodec::H264 | VideoCodec::Hevc),
            Self::Mov => codec != VideoCodec::Ffv1,
            Self::Mkv => true,
        }
    }
}

/// What `--video FILE [--codec C] [--crf N]` asks for.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct VideoSpec {
    /// The video file.
    pub path: PathBuf,
    /// The codec (`None`: the container's default, h264 for .mp4, prores for .mov, ffv1
    /// for .mkv).
    pub codec: Option<VideoCodec>,
    /// Constant-rate factor of h264/hevc (`None`: 18 for h264, 20 for hevc).
    pub crf: Option<u8>,
}

impl VideoSpec {
    /// The container, from the file's extension.
    pub fn container(&self) -> Result<Container, ExportError> {
        let ext = self
            .path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("mp4") => Ok(Container::Mp4),
            Some("mov") => Ok(Container::Mov),
            Some("mkv") => Ok(Container::Mkv),
            _ => Err(invalid(
                "--video",
                self.path.display(),
                "unknown container",
                "a file ending in .mp4, .mov or .mkv",
            )),
        }
    }

    /// The codec that will encode.
    pub fn codec_in_use(&self) -> Result<VideoCodec, ExportError> {
        let container = self.container()?;
        Ok(self.codec.unwrap_or(container.default_codec()))
    }

    /// The hidden name ffmpeg writes to (beside the video, so the rename stays on one
    /// file system).
    pub fn temp_path(&self) -> PathBuf {
        let name = self
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        self.path.with_file_name(format!(".{name}.part"))
    }

    /// Checks the values without touching the disk or running anything: container,
    /// codec in it, the crf and its codec, even sides for 4:2:0.
    pub fn validate_values(&self, frame_size_px: [u32; 2]) -> Result<(), ExportError> {
        let container = self.container()?;
        let codec = self.codec_in_use()?;
        if !container.holds(codec) {
            return Err(invalid(
                "--codec",
                codec,
                "the container does not hold it",
                match container {
                    Container::Mp4 => "h264 or hevc in .mp4 (prores: .mov or .mkv; ffv1: .mkv)",
                    Container::Mov => "h264, hevc or prores in .mov (ffv1: .mkv)",
                    Container::Mkv => "h264, hevc, prores or ffv1",
                },
            ));
        }
        if let Some(crf) = self.crf {
            if !codec.takes_crf() {
                return Err(invalid(
                    "--crf",
                    crf,
                    "only h264 and hevc take a constant-rate factor",
                    "--codec h264 or hevc with --crf",
                ));
            }
            if !CRF_RANGE.contains(&crf) {
                return Err(invalid(
                    "--crf",
                    crf,
                    "constant-rate factor out of range",
                    "0..=51 (0 lossless, 18 visually lossless, 51 worst)",
                ));
            }
        }
        let [w, h] = frame_size_px;
        if codec.subsampled() && (w % 2 != 0 || h % 2 != 0) {
            return Err(invalid(
                "--size",
                format!("{w}x{h}"),
                "h264 and hevc (4:2:0 chroma) need even frame sides",
                "an even size, or --codec prores / ffv1",
            ));
        }
        Ok(())
    }

    /// The disk checks before any work: the video does not exist (it is never
    /// overwritten), its folder is created and writable, a stale hidden file of a
    /// killed export is removed.
    pub fn prepare_path(&self) -> Result<(), ExportError> {
        if self.path.exists() {
            return Err(invalid(
                "--video",
                self.path.display(),
                "already exists; a video is never overwritten",
                "a new file name, or remove the old video",
            ));
        }
        let dir = match self.path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let not_writable = |source| ExportError::OutputNotWritable {
            path: dir.clone(),
            source,
        };
        std::fs::create_dir_all(&dir).map_err(not_writable)?;
        let temp = self.temp_path();
        std::fs::write(&temp, b"probe").map_err(not_writable)?;
        std::fs::remove_file(&temp).map_err(not_writable)?;
        Ok(())
    }
}

/// The ffmpeg program found for a video.
#[derive(Clone, Debug)]
pub struct Ffmpeg {
    program: PathBuf,
}

impl Ffmpeg {
    /// `VPLANET_FFMPEG` or `ffmpeg` on `PATH`, run once (`-version`) to be sure it
    /// runs; refused naming the install command.
    pub fn find(video: &Path) -> Result<Self, ExportError> {
        let program = std::env::var_os(PROGRAM_ENV)
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from("ffmpeg"));
        let missing = |why: String| ExportError::FfmpegMissing {
            path: video.to_path_buf(),
            program: program.display().to_string(),
            why,
        };
        let out = Command::new(&program)
            .args(["-hide_banner", "-version"])
            .stdin(Stdio::null())
            .output()
            .map_err(|e| missing(format!("cannot be run ({e})")))?;
        if !out.status.success() {
            return Err(missing(format!("-version failed ({})", out.status)));
        }
        Ok(Self { program })
    }

    /// The program.
    pub fn program(&self) -> &Path {
        &self.program
    }

    /// Refuses a codec whose encoder this ffmpeg lacks (`ffmpeg -encoders`).
    pub fn require_encoder(&self, codec: VideoCodec) -> Result<(), ExportError> {
        let out = Command::new(&self.program)
            .args(["-hide_banner", "-encoders"])
            .stdin(Stdio::null())
            .output();
        let listed = out.is_ok_and(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .any(|l| l.split_whitespace().nth(1) == Some(codec.encoder()))
        });
        if listed {
            return Ok(());
        }
        Err(ExportError::EncoderMissing {
            codec: codec.to_string(),
            encoder: codec.encoder(),
            program: self.program.display().to_string(),
            hint: "install a full ffmpeg build (Debian's ffmpeg has every one) or choose \
                   another --codec",
        })
    }
}

/// The arguments after the input: the codec, its pixel format, the container.
fn output_args(
    codec: VideoCodec,
    crf: Option<u8>,
    bit_depth: u8,
    container: Container,
) -> Vec<String> {
    let deep = bit_depth > 8;
    let mut args: Vec<&str> = vec!["-an", "-c:v", codec.encoder()];
    let crf_text = crf.unwrap_or(codec.default_crf()).to_string();
    // sRGB frames into BT.709 Y'CbCr (accurate rounding, chroma filtered from full
    // resolution: the colour table's saturated blues lose 1 dB of PSNR otherwise),
    // tagged so players decode them back alike.
    let to_709 = [
        "-colorspace",
        "bt709",
        "-color_primaries",
        "bt709",
        "-color_trc",
        "iec61966-2-1",
    ];
    match codec {
        VideoCodec::H264 => {
            args.extend(["-preset", "medium", "-crf", &crf_text]);
            args.extend(["-vf", "scale=out_color_matrix=bt709:out_range=tv:flags=lanczos+accurate_rnd+full_chroma_int+full_chroma_inp,format=yuv420p"]);
            args.extend(to_709);
        }
        VideoCodec::Hevc => {
            args.extend(["-preset", "medium", "-crf", &crf_text]);
            args.extend(["-x265-params", "log-level=error"]);
            args.extend([
                "-vf",
                if deep {
                    "scale=out_color_matrix=bt709:out_range=tv:flags=lanczos+accurate_rnd+full_chroma_int+full_chroma_inp,format=yuv420p10le"
                } else {
                    "scale=out_color_matrix=bt709:out_range=tv:flags=lanczos+accurate_rnd+full_chroma_int+full_chroma_inp,format=yuv420p"
                },
            ]);
            args.extend(to_709);
            if container != Container::Mkv {
                args.extend(["-tag:v", "hvc1"]);
            }
        }
        VideoCodec::Prores => {
            args.extend(["-profile:v", "4444", "-vendor", "apl0"]);
            args.extend(["-vf", "scale=out_color_matrix=bt709:out_range=tv:flags=lanczos+accurate_rnd+full_chroma_int+full_chroma_inp,format=yuv444p10le"]);
            args.extend(to_709);
        }
        VideoCodec::Ffv1 => {
            args.extend(["-level", "3", "-g", "1", "-slicecrc", "1"]);
            args.extend(["-pix_fmt", if deep { "gbrp16le" } else { "gbrp" }]);
        }
    }
    if container != Container::Mkv {
        args.extend(["-movflags", "+faststart"]);
    }
    args.extend(["-fflags", "+bitexact", "-f", container.muxer()]);
    args.into_iter().map(String::from).collect()
}

/// An ffmpeg process encoding one video from frames written in order.
pub struct VideoWriter {
    child: Child,
    stdin: Option<ChildStdin>,
    stderr: Option<std::thread::JoinHandle<String>>,
    temp: PathBuf,
    path: PathBuf,
    frame_bytes: usize,
    finished: bool,
}

impl VideoWriter {
    /// Starts ffmpeg on raw `size_px` RGBA frames (8 or 16 bits) at `fps`.
    pub fn start(
        ffmpeg: &Ffmpeg,
        spec: &VideoSpec,
        size_px: [u32; 2],
        fps: f64,
        bit_depth: u8,
    ) -> Result<Self, ExportError> {
        let container = spec.container()?;
        let codec = spec.codec_in_use()?;
        let temp = spec.temp_path();
        let [w, h] = size_px;
        let mut cmd = Command::new(ffmpeg.program());
        cmd.args(["-hide_banner", "-nostats", "-loglevel", "error", "-y"])
            .args(["-f", "rawvideo", "-pix_fmt"])
            .arg(if bit_depth > 8 { "rgba64le" } else { "rgba" })
            .arg("-video_size")
            .arg(format!("{w}x{h}"))
            .arg("-framerate")
            .arg(format!("{fps}"))
            .args(["-i", "pipe:0"])
            .args(output_args(codec, spec.crf, bit_depth, container))
            .arg(&temp)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        let mut child = cmd.spawn().map_err(|e| ExportError::Video {
            path: spec.path.clone(),
            what: "could not be started".into(),
            stderr: e.to_string(),
        })?;
        let stdin = child.stdin.take();
        let stderr = child.stderr.take().map(|mut err| {
            std::thread::Builder::new()
                .name("vplanet-export-ffmpeg-log".into())
                .spawn(move || {
                    let mut text = Vec::new();
                    let mut buf = [0u8; 4096];
                    while let Ok(n) = err.read(&mut buf) {
                        if n == 0 {
                            break;
                        }
                        text.extend_from_slice(&buf[..n]);
                        if text.len() > 2 * STDERR_TAIL_BYTES {
                            text.drain(..text.len() - STDERR_TAIL_BYTES);
                        }
                    }
                    let start = text.len().saturating_sub(STDERR_TAIL_BYTES);
                    String::from_utf8_lossy(&text[start..]).trim().to_owned()
                })
        });
        let stderr = match stderr {
            Some(Ok(handle)) => Some(handle),
            Some(Err(_)) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(ExportError::Thread("vplanet-export-ffmpeg-log".into()));
            }
            None => None,
        };
        let per_sample = if bit_depth > 8 { 2 } else { 1 };
        Ok(Self {
            child,
            stdin,
            stderr,
            temp,
            path: spec.path.clone(),
            frame_bytes: w as usize * h as usize * 4 * per_sample,
            finished: false,
        })
    }

    /// Writes the next frame (in order).
    pub fn write_frame(&mut self, pixels: &Pixels) -> Result<(), ExportError> {
        let Some(stdin) = self.stdin.as_mut() else {
            return Err(self.failure("was already closed"));
        };
        let result = match pixels {
            Pixels::Rgba8(v) if v.len() == self.frame_bytes => stdin.write_all(v),
            Pixels::Rgba16(v) if v.len() * 2 == self.frame_bytes => {
                let bytes: Vec<u8> = v.iter().flat_map(|s| s.to_le_bytes()).collect();
                stdin.write_all(&bytes)
            }
            _ => return Err(self.failure("was given a frame of the wrong size or depth")),
        };
        result.map_err(|e| self.failure(&format!("stopped taking frames ({e})")))
    }

    /// Closes the input, waits for ffmpeg, flushes the file and renames it to the
    /// video's name. Returns the video's bytes.
    pub fn finish(mut self) -> Result<u64, ExportError> {
        drop(self.stdin.take());
        let status = self.child.wait();
        let stderr = self.stderr_text();
        let failed = |what: String| ExportError::Video {
            path: self.path.clone(),
            what,
            stderr: stderr.clone(),
        };
        match status {
            Ok(s) if s.success() => {}
            Ok(s) => return Err(failed(format!("failed ({s})"))),
            Err(e) => return Err(failed(format!("could not be waited for ({e})"))),
        }
        let io = |p: &Path| {
            let p = p.to_path_buf();
            move |source| ExportError::Io { path: p, source }
        };
        std::fs::File::open(&self.temp)
            .and_then(|f| f.sync_all())
            .map_err(io(&self.temp))?;
        std::fs::rename(&self.temp, &self.path).map_err(io(&self.path))?;
        self.finished = true;
        let bytes = std::fs::metadata(&self.path).map_err(io(&self.path))?.len();
        Ok(bytes)
    }

    fn stderr_text(&mut self) -> String {
        self.stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default()
    }

    /// An error for `what`, after stopping ffmpeg (its error output included).
    fn failure(&mut self, what: &str) -> ExportError {
        drop(self.stdin.take());
        let _ = self.child.kill();
        let _ = self.child.wait();
        ExportError::Video {
            path: self.path.clone(),
            what: what.to_owned(),
            stderr: self.stderr_text(),
        }
    }
}

impl Drop for VideoWriter {
    /// An unfinished video (cancelled, failed) is stopped and its hidden file removed.
    fn drop(&mut self) {
        if !self.finished {
            drop(self.stdin.take());
            let _ = self.child.kill();
            let _ = self.child.wait();
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}
