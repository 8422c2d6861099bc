//! Frames on simulated time: frame k shows t = k · speed / fps, interpolated between the samples
//! that bracket it (positions linearly, attitudes along the shorter arc), whatever the samples'
//! rate. At speed 10 a second of video shows ten seconds of simulated time (a time-lapse).

use shoal_core::{Quat, Vec3};

use crate::Snapshot;

/// Turns a stream of samples (increasing times) into the frames of a video.
#[derive(Debug, Clone)]
pub struct FrameClock {
    /// Frames per second of simulated time (the video's rate over its speed).
    fps: f64,
    next: u64,
    prev: Option<Snapshot>,
}

fn blend(a: &Quat, b: &Quat, s: f64) -> Quat {
    let (qa, mut qb) = (a.into_inner(), b.into_inner());
    if qa.dot(&qb) < 0.0 {
        qb = -qb;
    }
    Quat::new_normalize(qa * (1.0 - s) + qb * s)
}

impl FrameClock {
    /// A clock at `fps` frames per second of simulated time.
    pub fn new(fps: f64) -> Self {
        Self { fps, next: 0, prev: None }
    }

    /// A clock for a video of `fps` frames per second played at `speed` × simulated time.
    pub fn with_speed(fps: f64, speed: f64) -> Self {
        Self::new(fps / speed)
    }

    /// The time frame `k` shows, s.
    pub fn frame_time(&self, k: u64) -> f64 {
        k as f64 / self.fps
    }

    /// The number of the next frame.
    pub fn next_frame(&self) -> u64 {
        self.next
    }

    /// Feeds the sample at `t`; calls `emit` for every frame whose time it reaches. A sample not
    /// later than the previous one is ignored (a repeated final state, say).
    pub fn push(&mut self, t: f64, positions: &[Vec3], attitudes: &[Quat], mut emit: impl FnMut(Snapshot)) {
        let eps = 1e-9 / self.fps;
        if self.prev.as_ref().is_some_and(|p| t <= p.t) || !t.is_finite() {
            return;
        }
        let cur = Snapshot { t, positions: positions.to_vec(), attitudes: attitudes.to_vec() };
        if self.prev.is_none() {
            // A recording that starts late starts its video there, not with copies of its first
            // sample.
            self.next = ((t * self.fps - 1e-9).ceil().max(0.0)) as u64;
        }
        while self.frame_time(self.next) <= t + eps {
            let tk = self.frame_time(self.next);
            let snap = match &self.prev {
                // At the first sample: the sample itself.
                None => Snapshot { t: tk, ..cur.clone() },
                Some(p) => {
                    let s = ((tk - p.t) / (t - p.t)).clamp(0.0, 1.0);
                    Snapshot {
                        t: tk,
                        positions: p.positions.iter().zip(&cur.positions).map(|(a, b)| a + (b - a) * s).collect(),
                        attitudes: p.attitudes.iter().zip(&cur.attitudes).map(|(a, b)| blend(a, b, s)).collect(),
                    }
                }
            };
            emit(snap);
            self.next += 1;
        }
        self.prev = Some(cur);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_fall_on_the_video_rate_whatever_the_sample_rate() {
        let mut clock = FrameClock::new(10.0);
        let mut frames = Vec::new();
        // Irregular samples of x = t (a steady 1 m/s), 0..2 s, the last repeated.
        let times = [0.0, 0.013, 0.31, 0.32, 0.77, 1.5, 1.51, 2.0, 2.0];
        for &t in &times {
            clock.push(t, &[Vec3::new(t, 0.0, 0.0)], &[Quat::from_euler_angles(0.0, 0.0, t)], |s| frames.push(s));
        }
        assert_eq!(frames.len(), 21, "frames at 0, 0.1, …, 2.0 s");
        for (k, f) in frames.iter().enumerate() {
            let tk = k as f64 / 10.0;
            assert!((f.t - tk).abs() < 1e-12);
            assert!((f.positions[0].x - tk).abs() < 1e-12, "frame {k}: x = {}", f.positions[0].x);
            // Yaw interpolates between samples (exact at the samples, close between).
            assert!((f.attitudes[0].euler_angles().2 - tk).abs() < 2e-3, "frame {k}");
        }
    }

    #[test]
    fn a_time_lapse_shows_speed_times_more_simulated_time_per_frame() {
        // 30 fps at ×10: a frame every 1/3 s of simulated time; 0..20 s → 61 frames (2 s of video).
        let mut clock = FrameClock::with_speed(30.0, 10.0);
        let mut frames = Vec::new();
        for k in 0..=2000 {
            let t = k as f64 * 0.01;
            clock.push(t, &[Vec3::new(t, 0.0, 0.0)], &[Quat::identity()], |s| frames.push(s));
        }
        assert_eq!(frames.len(), 61);
        for (k, f) in frames.iter().enumerate() {
            assert!((f.t - k as f64 / 3.0).abs() < 1e-9 && (f.positions[0].x - f.t).abs() < 1e-9, "frame {k}");
        }
    }

    #[test]
    fn a_late_first_sample_starts_the_video_there() {
        let mut clock = FrameClock::new(10.0);
        let mut frames = Vec::new();
        for t in [12.34, 12.5, 12.71] {
            clock.push(t, &[Vec3::new(t, 0.0, 0.0)], &[Quat::identity()], |s| frames.push(s.t));
        }
        assert_eq!(frames.len(), 4, "frames at 12.4, 12.5, 12.6 and 12.7 s: {frames:?}");
        assert!((frames[0] - 12.4).abs() < 1e-9 && (frames[3] - 12.7).abs() < 1e-9);
        assert_eq!(clock.next_frame(), 128);
    }
}
