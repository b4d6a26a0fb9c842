//! `vplanet export --check DIR`: a delivered frame directory verified: every frame
//! number present, every frame decoded to its last byte (a torn or damaged file fails),
//! one size, one bit depth and one kind of file throughout, no temporary files left by
//! a killed export.

use std::collections::BTreeMap;
use std::fmt;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};

/// What one frame file is, as decoded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameKind {
    /// Width and height, pixels.
    pub size_px: [u32; 2],
    /// "PNG 8-bit RGB", "EXR half", ...
    pub depth: String,
}

impl fmt::Display for FrameKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{} {}", self.size_px[0], self.size_px[1], self.depth)
    }
}

/// The verdict on a frame directory.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CheckReport {
    /// The directory.
    pub dir: PathBuf,
    /// The frame numbers expected.
    pub expected: Option<RangeInclusive<u64>>,
    /// Frames found (decoded or not).
    pub found: u64,
    /// Numbers missing from the expected range.
    pub missing: Vec<u64>,
    /// Files that do not decode, with why.
    pub damaged: Vec<(String, String)>,
    /// The kind most frames have (the first frame's).
    pub kind: Option<FrameKind>,
    /// Frames of another size, depth or kind, with theirs.
    pub mismatched: Vec<(String, FrameKind)>,
    /// Temporary files of a killed export.
    pub leftovers: Vec<String>,
}

impl CheckReport {
    /// Whether the delivery is complete and sound.
    pub fn is_ok(&self) -> bool {
        self.found > 0
            && self.missing.is_empty()
            && self.damaged.is_empty()
            && self.mismatched.is_empty()
            && self.leftovers.is_empty()
    }
}

/// At most this many numbers are listed in a line of the report.
const LISTED: usize = 20;

fn list<T: fmt::Display>(items: impl Iterator<Item = T>, total: usize) -> String {
    let mut s: Vec<String> = items.take(LISTED).map(|i| i.to_string()).collect();
    if total > LISTED {
        s.push(format!("... ({} in all)", total));
    }
    s.join(", ")
}

impl fmt::Display for CheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let range = self
            .expected
            .as_ref()
            .map_or("none".into(), |r| format!("{}..{}", r.start(), r.end()));
        write!(
            f,
            "{}: {} frames found, expected {range}",
            self.dir.display(),
            self.found
        )?;
        if let Some(kind) = &self.kind {
            write!(f, ", {kind}")?;
        }
        if !self.missing.is_empty() {
            write!(
                f,
                "\nmissing {}: {}",
                self.missing.len(),
                list(self.missing.iter(), self.missing.len())
            )?;
        }
        for (name, why) in self.damaged.iter().take(LISTED) {
            write!(f, "\ndamaged {name}: {why}")?;
        }
        if self.damaged.len() > LISTED {
            write!(f, "\n... {} damaged in all", self.damaged.len())?;
        }
        for (name, kind) in self.mismatched.iter().take(LISTED) {
            write!(f, "\nmismatched {name}: {kind}")?;
        }
        if !self.leftovers.is_empty() {
            write!(
                f,
                "\nleft by a killed export (remove, or --resume the export): {}",
                list(self.leftovers.iter(), self.leftovers.len())
            )?;
        }
        if self.found == 0 {
            write!(f, "\nno frame files PREFIX_NNNNN.png or .exr here")?;
        }
        write!(f, "\n{}", if self.is_ok() { "ok" } else { "FAILED" })
    }
}

/// Checks the frames `PREFIX_NNNNN.png|exr` in `dir`. `expected`: the numbers that must
/// be there (`None`: 1 up to the highest found).
pub fn check_frames(
    dir: &Path,
    prefix: &str,
    expected: Option<RangeInclusive<u64>>,
) -> std::io::Result<CheckReport> {
    let mut frames = BTreeMap::new();
    let mut leftovers = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        if let Some(number) = frame_number(&name, prefix) {
            frames.insert(number, name);
        } else if name.starts_with(&format!(".{prefix}_")) && name.ends_with(".tmp") {
            leftovers.push(name);
        }
    }
    leftovers.sort();
    let expected = expected.or_else(|| frames.keys().next_back().map(|&last| 1..=last));
    let missing = expected
        .clone()
        .map(|r| r.filter(|k| !frames.contains_key(k)).collect())
        .unwrap_or_default();
    let mut report = CheckReport {
        dir: dir.to_path_buf(),
        expected,
        found: frames.len() as u64,
        missing,
        leftovers,
        ..CheckReport::default()
    };
    for name in frames.values() {
        match decode(&dir.join(name)) {
            Err(why) => report.damaged.push((name.clone(), why)),
            Ok(kind) => match &report.kind {
                None => report.kind = Some(kind),
                Some(first) if *first != kind => report.mismatched.push((name.clone(), kind)),
                Some(_) => {}
            },
        }
    }
    Ok(report)
}

/// `NNNNN` of `PREFIX_NNNNN.png` / `.exr` (five digits or more).
fn frame_number(name: &str, prefix: &str) -> Option<u64> {
    let rest = name.strip_prefix(prefix)?.strip_prefix('_')?;
    let digits = rest
        .strip_suffix(".png")
        .or_else(|| rest.strip_suffix(".exr"))?;
    (digits.len() >= 5 && digits.bytes().all(|b| b.is_ascii_digit()))
        .then(|| digits.parse().ok())
        .flatten()
}

/// Decodes a frame file to its last byte; its kind, or why it does not decode.
fn decode(path: &Path) -> Result<FrameKind, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    if path.extension().is_some_and(|e| e == "exr") {
        let frame = super::exr_out::read_exr(&bytes)?;
        return Ok(FrameKind {
            size_px: frame.size_px,
            depth: if frame.half { "EXR half" } else { "EXR float" }.into(),
        });
    }
    let decoder = png::Decoder::new(std::io::Cursor::new(&bytes));
    let mut reader = decoder.read_info().map_err(|e| e.to_string())?;
    let mut buf = vec![0; reader.output_buffer_size().ok_or("frame too large")?];
    let info = reader.next_frame(&mut buf).map_err(|e| e.to_string())?;
    // Whatever follows the image data (the end chunk) must be there too.
    reader.finish().map_err(|e| e.to_string())?;
    Ok(FrameKind {
        size_px: [info.width, info.height],
        depth: format!("PNG {}-bit {:?}", info.bit_depth as u8, info.color_type),
    })
}
