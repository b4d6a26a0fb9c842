//! The automatic exposure of the column-density look, and its live-show smoothing.
//!
//! The range itself is computed on the GPU from the frame's own histogram
//! (`shaders/exposure.wgsl`): log10 Σ of the lit pixels (a 512-per-side sample), the top
//! of the colormap at [`crate::render::DomeSettings::range_high_percentile`], the bottom
//! at the low percentile but at most `range_decades` below the top. Integer histogram
//! counts make it deterministic. In export every frame uses its own range; in the live
//! show [`LiveSmoothing`] blends each new range (and the follow camera's framing) into
//! the last one with a ~1 s time constant, and the operator can freeze it
//! ([`crate::render::DomeSettings::freeze_range`]).

use super::camera::CloudFrame;

/// Exponential smoothing in time of the live show's range and framing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveSmoothing {
    /// Time constant, seconds (> 0; default 1).
    pub time_constant_s: f32,
}

impl Default for LiveSmoothing {
    fn default() -> Self {
        Self {
            time_constant_s: 1.0,
        }
    }
}

impl LiveSmoothing {
    /// Weight of the new value after `dt_s` seconds: 1 − e^(−dt/τ) (1 for τ ≤ 0).
    pub fn weight(&self, dt_s: f32) -> f32 {
        if self.time_constant_s <= 0.0 {
            return 1.0;
        }
        (1.0 - (-dt_s.max(0.0) / self.time_constant_s).exp()).clamp(0.0, 1.0)
    }
}

/// The column-density range a render used (log10 of mass per steradian, total mass 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColumnRange {
    /// log10 Σ at the bottom of the colormap (black; fainter gas is not shown).
    pub log10_min: f32,
    /// log10 Σ at the top of the colormap (brighter pixels clip to its last colour).
    pub log10_max: f32,
    /// Lit pixels in the histogram sample.
    pub lit_samples: u64,
}

/// `old` moved towards `new` by `weight` (0: old, 1: new): centre and r90 linearly, the
/// disk axis along the great circle (normalised linear blend).
pub fn blend_frames(old: &CloudFrame, new: &CloudFrame, weight: f32) -> CloudFrame {
    let w = weight.clamp(0.0, 1.0);
    CloudFrame {
        centre: old.centre.lerp(new.centre, w),
        r90: old.r90 + (new.r90 - old.r90) * w,
        axis: old
            .axis
            .lerp(new.axis, w)
            .try_normalize()
            .unwrap_or(new.axis),
        flattening: old.flattening + (new.flattening - old.flattening) * w,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothing_relaxes_as_exp_minus_t_over_tau_at_any_frame_rate() {
        // The reference is the continuous relaxation v(t) = 1 - e^(-t/tau) toward a step
        // from 0 to 1: frames of any length must follow it, so the exposure settles in
        // the same seconds at 30 Hz as at 144 Hz. Each frame is exact (the weight is
        // 1 - e^(-dt/tau), and (1 - w1)(1 - w2) = e^(-(dt1+dt2)/tau)); f32 round-off
        // over up to 720 frames leaves ~1e-5.
        let s = LiveSmoothing::default();
        for fps in [30.0f32, 60.0, 144.0] {
            for seconds in [0.5f32, 1.0, 5.0] {
                let frames = (seconds * fps).round() as usize;
                let mut v = 0.0f32;
                for _ in 0..frames {
                    v += (1.0 - v) * s.weight(1.0 / fps);
                }
                let want = 1.0 - (-f64::from(seconds) / f64::from(s.time_constant_s)).exp();
                assert!(
                    (f64::from(v) - want).abs() < 5e-5,
                    "{fps} Hz, {seconds} s: {v} vs {want}"
                );
            }
        }
        assert_eq!(s.weight(0.0), 0.0);
        assert_eq!(
            s.weight(-1.0),
            0.0,
            "a clock that steps back changes nothing"
        );
        let instant = LiveSmoothing {
            time_constant_s: 0.0,
        };
        assert_eq!(
            instant.weight(0.01),
            1.0,
            "tau = 0 takes the new value at once"
        );
    }
}
