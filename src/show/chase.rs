//! Timecode chase: the show clock following an external clock (Art-Net timecode from a
//! lighting console, MIDI timecode, or `/vplanet/show/time` over OSC) instead of its
//! own. Plain arithmetic on the samples and their arrival instants: the threads that
//! receive them are in `crate::osc::timecode`.
//!
//! Between samples the clock runs on at the source's speed (1 show second per second)
//! from the last sample, so a stream at 24-30 frames per second is followed to within a
//! frame; every sample sets the clock to the source's time (a late datagram moves it
//! back by less than a frame). A sample more than [`ChaseOptions::jump_s`] away from
//! where the clock would be is a jump: forward the clock moves on (keys passed apply
//! their actions), backward the show jumps as its cue list does (the run current there
//! restarts). When no sample has come for [`ChaseOptions::lost_after_s`] the source is
//! lost: the clock holds at the last time, or free-runs (configurable).

use std::time::Instant;

/// Where the time comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChaseSource {
    /// ArtTimeCode packets (UDP 6454).
    ArtNet,
    /// MIDI timecode (quarter-frame and full-frame messages).
    Mtc,
    /// `/vplanet/show/time t` over OSC.
    Osc,
}

impl ChaseSource {
    /// The source's name, for the console and the log.
    pub fn name(self) -> &'static str {
        match self {
            Self::ArtNet => "Art-Net",
            Self::Mtc => "MIDI timecode",
            Self::Osc => "OSC",
        }
    }
}

/// What the clock does when the source stops.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OnLoss {
    /// Stand at the last time received (default: nothing moves on the dome that the
    /// console did not send).
    #[default]
    Hold,
    /// Run on at one second per second.
    FreeRun,
}

/// How the chase behaves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChaseOptions {
    /// Seconds without a sample after which the source counts as lost (default 0.5:
    /// twelve frames at 24 fps, longer than any gap a running console leaves).
    pub lost_after_s: f64,
    /// What the clock does then.
    pub on_loss: OnLoss,
    /// Distance from the running clock beyond which a sample is a jump, seconds
    /// (default 0.5).
    pub jump_s: f64,
}

impl Default for ChaseOptions {
    fn default() -> Self {
        Self {
            lost_after_s: 0.5,
            on_loss: OnLoss::Hold,
            jump_s: 0.5,
        }
    }
}

/// The state of a chase, for the console.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ChaseState {
    /// No sample yet: the clock stands.
    Waiting,
    /// Following the source.
    Locked,
    /// The source stopped: holding or free-running (as [`ChaseOptions::on_loss`]).
    Lost(OnLoss),
}

/// What a sample did to the clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SampleEffect {
    /// Followed (within [`ChaseOptions::jump_s`] of the running clock).
    Follow,
    /// A jump forward.
    JumpForward,
    /// A jump backward: the show jumps as its cue list does.
    JumpBack,
}

/// One sample: the source's time and when it arrived.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sample {
    time_s: f64,
    at: Instant,
}

/// The chase of one source.
#[derive(Clone, Debug, PartialEq)]
pub struct Chase {
    /// Where the time comes from.
    pub source: ChaseSource,
    /// How it behaves.
    pub options: ChaseOptions,
    last: Option<Sample>,
    /// Samples taken, and the time between the last two (the source's frame interval).
    samples: u64,
    interval_s: Option<f64>,
}

impl Chase {
    /// A chase of `source`, waiting for its first sample.
    pub fn new(source: ChaseSource, options: ChaseOptions) -> Self {
        Self {
            source,
            options,
            last: None,
            samples: 0,
            interval_s: None,
        }
    }

    /// Takes a sample of the source's time `time_s` that arrived `at`; says whether it
    /// is a jump. Non-finite or negative times are not samples (`None`).
    pub fn sample(&mut self, time_s: f64, at: Instant) -> Option<SampleEffect> {
        if !time_s.is_finite() || time_s < 0.0 {
            return None;
        }
        let effect = match self.time_at(at) {
            Some(now) if time_s > now + self.options.jump_s => SampleEffect::JumpForward,
            Some(now) if time_s < now - self.options.jump_s => SampleEffect::JumpBack,
            _ => SampleEffect::Follow,
        };
        if let Some(last) = self.last
            && at > last.at
        {
            self.interval_s = Some(at.duration_since(last.at).as_secs_f64());
        }
        self.last = Some(Sample { time_s, at });
        self.samples += 1;
        Some(effect)
    }

    /// The show time at `now`: the last sample run on to `now` (held once lost, unless
    /// free-running); `None` before the first sample.
    pub fn time_at(&self, now: Instant) -> Option<f64> {
        let last = self.last?;
        let since = now.saturating_duration_since(last.at).as_secs_f64();
        Some(match self.state(now) {
            ChaseState::Lost(OnLoss::Hold) => last.time_s + self.options.lost_after_s.min(since),
            _ => last.time_s + since,
        })
    }

    /// Waiting, locked or lost at `now`.
    pub fn state(&self, now: Instant) -> ChaseState {
        match self.last {
            None => ChaseState::Waiting,
            Some(last)
                if now.saturating_duration_since(last.at).as_secs_f64()
                    > self.options.lost_after_s =>
            {
                ChaseState::Lost(self.options.on_loss)
            }
            Some(_) => ChaseState::Locked,
        }
    }

    /// The source's rate, samples per second (from the last two samples).
    pub fn rate_hz(&self) -> Option<f64> {
        self.interval_s.filter(|&s| s > 0.0).map(|s| 1.0 / s)
    }

    /// Samples taken.
    pub fn samples(&self) -> u64 {
        self.samples
    }
}

/// SMPTE frame rates of a timecode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimecodeRate {
    /// 24 frames per second (film).
    Film24,
    /// 25 (EBU).
    Ebu25,
    /// 29.97 drop-frame.
    DropFrame30,
    /// 30 (SMPTE non-drop).
    Smpte30,
}

impl TimecodeRate {
    /// Nominal frames per second (the frame numbers count to this).
    pub fn nominal_fps(self) -> u32 {
        match self {
            Self::Film24 => 24,
            Self::Ebu25 => 25,
            Self::DropFrame30 | Self::Smpte30 => 30,
        }
    }
}

/// One timecode value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Timecode {
    /// Hours, 0..=23.
    pub hours: u8,
    /// Minutes, 0..=59.
    pub minutes: u8,
    /// Seconds, 0..=59.
    pub seconds: u8,
    /// Frames, below the rate's nominal fps.
    pub frames: u8,
    /// The rate.
    pub rate: TimecodeRate,
}

impl Timecode {
    /// Checks the fields' ranges (a timecode that is out of range is refused, never
    /// wrapped).
    pub fn checked(self) -> Result<Self, String> {
        let fps = self.rate.nominal_fps();
        if self.hours > 23
            || self.minutes > 59
            || self.seconds > 59
            || u32::from(self.frames) >= fps
        {
            return Err(format!(
                "timecode {:02}:{:02}:{:02}:{:02} out of range (hours 0-23, minutes and \
                 seconds 0-59, frames 0-{})",
                self.hours,
                self.minutes,
                self.seconds,
                self.frames,
                fps - 1
            ));
        }
        Ok(self)
    }

    /// The time in seconds. Drop-frame timecode labels 29.97 frames per second: its
    /// frame count (with the dropped labels skipped) over 30000/1001.
    pub fn seconds(self) -> f64 {
        let (h, m, s, f) = (
            f64::from(self.hours),
            f64::from(self.minutes),
            f64::from(self.seconds),
            f64::from(self.frames),
        );
        match self.rate {
            TimecodeRate::DropFrame30 => {
                let total_minutes = 60.0 * h + m;
                let dropped = 2.0 * (total_minutes - (total_minutes / 10.0).floor());
                let frames = (3600.0 * h + 60.0 * m + s) * 30.0 + f - dropped;
                frames * 1001.0 / 30000.0
            }
            rate => 3600.0 * h + 60.0 * m + s + f / f64::from(rate.nominal_fps()),
        }
    }
}

/// The Art-Net header and the ArtTimeCode op code.
const ART_NET_ID: &[u8; 8] = b"Art-Net\0";
const OP_TIMECODE: u16 = 0x9700;

/// Parses an ArtTimeCode packet (Art-Net 4: ID, OpCode 0x9700 little-endian, protocol
/// version, two filler bytes, frames, seconds, minutes, hours, type 0-3). `Ok(None)`
/// for another Art-Net packet (DMX, polls: not for us, not malformed); `Err` for
/// anything that is not Art-Net or a timecode out of range.
pub fn parse_art_timecode(packet: &[u8]) -> Result<Option<Timecode>, String> {
    if packet.len() < 10 || &packet[..8] != ART_NET_ID {
        return Err(format!("not an Art-Net packet ({} bytes)", packet.len()));
    }
    let op = u16::from_le_bytes([packet[8], packet[9]]);
    if op != OP_TIMECODE {
        return Ok(None);
    }
    if packet.len() < 19 {
        return Err(format!(
            "ArtTimeCode of {} bytes (19 expected)",
            packet.len()
        ));
    }
    let rate = match packet[18] {
        0 => TimecodeRate::Film24,
        1 => TimecodeRate::Ebu25,
        2 => TimecodeRate::DropFrame30,
        3 => TimecodeRate::Smpte30,
        t => return Err(format!("ArtTimeCode type {t} (0-3 allowed)")),
    };
    Timecode {
        frames: packet[14],
        seconds: packet[15],
        minutes: packet[16],
        hours: packet[17],
        rate,
    }
    .checked()
    .map(Some)
}

/// An ArtTimeCode packet (for test senders and tools).
pub fn art_timecode_packet(tc: Timecode) -> Vec<u8> {
    let mut p = ART_NET_ID.to_vec();
    p.extend(OP_TIMECODE.to_le_bytes());
    p.extend([0, 14, 0, 0, tc.frames, tc.seconds, tc.minutes, tc.hours]);
    p.push(match tc.rate {
        TimecodeRate::Film24 => 0,
        TimecodeRate::Ebu25 => 1,
        TimecodeRate::DropFrame30 => 2,
        TimecodeRate::Smpte30 => 3,
    });
    p
}

/// Decodes MIDI timecode from a MIDI byte stream: full-frame SysEx (`F0 7F dev 01 01
/// hh mm ss ff F7`, `hh` carrying the rate in bits 5-6) and quarter-frame messages
/// (`F1 0n`, eight of them per two frames). A quarter-frame time is complete at the
/// eighth piece and, as MTC defines, is two frames behind when it completes: the
/// decoder adds them. Other MIDI bytes are skipped.
#[derive(Clone, Debug, Default)]
pub struct MtcDecoder {
    pieces: [u8; 8],
    have: u8,
    sysex: Vec<u8>,
    in_sysex: bool,
    expect_quarter: bool,
}

impl MtcDecoder {
    /// Feeds bytes; returns each complete timecode (in order) or the refusal of a
    /// malformed message.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<Result<Timecode, String>> {
        let mut out = Vec::new();
        for &b in bytes {
            if self.in_sysex {
                if b == 0xF7 {
                    self.in_sysex = false;
                    if let Some(r) = self.full_frame() {
                        out.push(r);
                    }
                } else if b & 0x80 != 0 {
                    self.in_sysex = false; // aborted by a status byte
                } else if self.sysex.len() < 16 {
                    self.sysex.push(b);
                }
                continue;
            }
            if self.expect_quarter {
                self.expect_quarter = false;
                if b & 0x80 == 0 {
                    if let Some(r) = self.quarter(b) {
                        out.push(r);
                    }
                    continue;
                }
            }
            match b {
                0xF0 => {
                    self.in_sysex = true;
                    self.sysex.clear();
                }
                0xF1 => self.expect_quarter = true,
                _ => {}
            }
        }
        out
    }

    /// `7F dev 01 01 hh mm ss ff` collected between F0 and F7.
    fn full_frame(&mut self) -> Option<Result<Timecode, String>> {
        match self.sysex.as_slice() {
            [0x7F, _, 0x01, 0x01, hh, mm, ss, ff] => {
                self.have = 0;
                Some(mtc_timecode(*hh, *mm, *ss, *ff))
            }
            _ => None, // another SysEx
        }
    }

    /// One quarter-frame data byte `0nnn dddd`.
    fn quarter(&mut self, data: u8) -> Option<Result<Timecode, String>> {
        let piece = usize::from(data >> 4);
        if piece == 0 {
            self.have = 0;
        }
        if usize::from(self.have) != piece {
            self.have = 0; // out of order: wait for the next piece 0
            return None;
        }
        self.pieces[piece] = data & 0x0F;
        self.have += 1;
        if self.have < 8 {
            return None;
        }
        self.have = 0;
        let p = self.pieces;
        let frames = p[0] | (p[1] << 4);
        let seconds = p[2] | (p[3] << 4);
        let minutes = p[4] | (p[5] << 4);
        let hours_rate = p[6] | (p[7] << 4);
        Some(mtc_timecode(hours_rate, minutes, seconds, frames).map(add_two_frames))
    }
}

/// A timecode from MTC's fields (`hh` = 0rrhhhhh).
fn mtc_timecode(hh: u8, mm: u8, ss: u8, ff: u8) -> Result<Timecode, String> {
    let rate = match (hh >> 5) & 0x03 {
        0 => TimecodeRate::Film24,
        1 => TimecodeRate::Ebu25,
        2 => TimecodeRate::DropFrame30,
        _ => TimecodeRate::Smpte30,
    };
    Timecode {
        hours: hh & 0x1F,
        minutes: mm,
        seconds: ss,
        frames: ff,
        rate,
    }
    .checked()
}

/// `tc` two frames later (quarter-frame timecode completes two frames after the time it
/// names), carried into seconds, minutes and hours.
fn add_two_frames(tc: Timecode) -> Timecode {
    let fps = tc.rate.nominal_fps() as u8;
    let mut t = tc;
    t.frames += 2;
    if t.frames >= fps {
        t.frames -= fps;
        t.seconds += 1;
        if t.seconds == 60 {
            t.seconds = 0;
            t.minutes += 1;
            if t.minutes == 60 {
                t.minutes = 0;
                t.hours = (t.hours + 1) % 24;
            }
        }
    }
    t
}

/// The eight quarter-frame messages (`F1 0n`) of `tc` (for test senders and tools).
pub fn mtc_quarter_frames(tc: Timecode) -> Vec<u8> {
    let rate = match tc.rate {
        TimecodeRate::Film24 => 0,
        TimecodeRate::Ebu25 => 1,
        TimecodeRate::DropFrame30 => 2,
        TimecodeRate::Smpte30 => 3,
    };
    let hh = tc.hours | (rate << 5);
    let nibbles = [
        tc.frames & 0x0F,
        tc.frames >> 4,
        tc.seconds & 0x0F,
        tc.seconds >> 4,
        tc.minutes & 0x0F,
        tc.minutes >> 4,
        hh & 0x0F,
        hh >> 4,
    ];
    nibbles
        .iter()
        .enumerate()
        .flat_map(|(i, &n)| [0xF1, ((i as u8) << 4) | n])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn tc(h: u8, m: u8, s: u8, f: u8, rate: TimecodeRate) -> Timecode {
        Timecode {
            hours: h,
            minutes: m,
            seconds: s,
            frames: f,
            rate,
        }
    }

    #[test]
    fn timecode_seconds_per_rate() {
        assert_eq!(tc(0, 0, 10, 15, TimecodeRate::Smpte30).seconds(), 10.5);
        assert_eq!(tc(1, 2, 3, 12, TimecodeRate::Film24).seconds(), 3723.5);
        assert_eq!(tc(0, 0, 1, 5, TimecodeRate::Ebu25).seconds(), 1.2);
        // Drop frame: 00:01:00;02 is frame 1800 (labels ;00 and ;01 dropped).
        let df = tc(0, 1, 0, 2, TimecodeRate::DropFrame30).seconds();
        assert!((df - 1800.0 * 1001.0 / 30000.0).abs() < 1e-9, "{df}");
        // 00:10:00;00 is not dropped: frame 17982.
        let df = tc(0, 10, 0, 0, TimecodeRate::DropFrame30).seconds();
        assert!((df - 17982.0 * 1001.0 / 30000.0).abs() < 1e-9, "{df}");
    }

    #[test]
    fn art_timecode_round_trip_and_refusals() {
        let t = tc(1, 2, 3, 29, TimecodeRate::Smpte30);
        assert_eq!(parse_art_timecode(&art_timecode_packet(t)), Ok(Some(t)));
        let mut dmx = art_timecode_packet(t);
        dmx[8..10].copy_from_slice(&0x5000u16.to_le_bytes());
        assert_eq!(parse_art_timecode(&dmx), Ok(None));
        assert!(parse_art_timecode(b"Art-Net").is_err());
        assert!(parse_art_timecode(b"Not-Net\0\0\x97xxxxxxxxx").is_err());
        let mut bad = art_timecode_packet(t);
        bad[14] = 30; // frame 30 at 30 fps
        assert!(parse_art_timecode(&bad).is_err());
        bad[14] = 0;
        bad[18] = 4;
        assert!(parse_art_timecode(&bad).is_err());
        assert!(parse_art_timecode(&art_timecode_packet(t)[..15]).is_err());
    }

    #[test]
    fn mtc_quarter_and_full_frames() {
        let mut d = MtcDecoder::default();
        let t = tc(0, 59, 59, 28, TimecodeRate::Smpte30);
        let got = d.feed(&mtc_quarter_frames(t));
        // Completed two frames after the time it names: 01:00:00:00.
        assert_eq!(got, vec![Ok(tc(1, 0, 0, 0, TimecodeRate::Smpte30))]);
        let full = [0xF0, 0x7F, 0x7F, 0x01, 0x01, 0x20 | 2, 3, 4, 5, 0xF7];
        assert_eq!(d.feed(&full), vec![Ok(tc(2, 3, 4, 5, TimecodeRate::Ebu25))]);
        // Noise in between (notes, clock, another SysEx) is skipped.
        let mut noisy = vec![0x90, 60, 100, 0xF8, 0xF0, 0x43, 0x10, 0xF7];
        noisy.extend(mtc_quarter_frames(tc(0, 0, 1, 0, TimecodeRate::Film24)));
        assert_eq!(
            d.feed(&noisy),
            vec![Ok(tc(0, 0, 1, 2, TimecodeRate::Film24))]
        );
        // Out of range: refused, not wrapped.
        let bad = [0xF0, 0x7F, 0x7F, 0x01, 0x01, 0x60, 0, 61, 0, 0xF7];
        assert_eq!(d.feed(&bad).len(), 1);
        assert!(d.feed(&bad)[0].is_err());
    }

    #[test]
    fn chase_follows_jumps_and_holds() {
        let t0 = Instant::now();
        let at = |s: f64| t0 + Duration::from_secs_f64(s);
        let mut c = Chase::new(ChaseSource::ArtNet, ChaseOptions::default());
        assert_eq!(c.time_at(at(0.0)), None);
        assert_eq!(c.sample(10.0, at(0.0)), Some(SampleEffect::Follow));
        // Runs on between samples.
        assert!((c.time_at(at(0.02)).unwrap() - 10.02).abs() < 1e-9);
        assert_eq!(c.sample(10.0333, at(0.0333)), Some(SampleEffect::Follow));
        assert_eq!(c.sample(20.0, at(0.07)), Some(SampleEffect::JumpForward));
        assert_eq!(c.sample(5.0, at(0.1)), Some(SampleEffect::JumpBack));
        assert_eq!(c.sample(f64::NAN, at(0.11)), None);
        assert_eq!(c.sample(-1.0, at(0.11)), None);
        // Lost after 0.5 s: held at 0.5 s past the last sample.
        assert_eq!(c.state(at(0.5)), ChaseState::Locked);
        assert_eq!(c.state(at(0.7)), ChaseState::Lost(OnLoss::Hold));
        assert!((c.time_at(at(5.0)).unwrap() - 5.5).abs() < 1e-9);
        let mut free = Chase::new(
            ChaseSource::Osc,
            ChaseOptions {
                on_loss: OnLoss::FreeRun,
                ..ChaseOptions::default()
            },
        );
        free.sample(1.0, at(0.0));
        assert!((free.time_at(at(3.0)).unwrap() - 4.0).abs() < 1e-9);
    }
}
