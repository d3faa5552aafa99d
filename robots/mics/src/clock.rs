//! Time: where each audio frame lies on the backend's clock.
//!
//! [`CallbackClock`] maps the sound system's stream timestamps onto the backend's `Instant` epoch;
//! [`FrameClock`] fits frame index → backend time from the capture timestamp of every callback.

/// The relative error of a device's sample clock the fit expects before it has seen enough audio
/// (1000 ppm: real interfaces are within 100 ppm).
const PRIOR_RATE_ERROR: f64 = 1e-3;
/// The timestamp jitter (s) the fit expects before it has seen enough audio.
const PRIOR_JITTER: f64 = 1e-3;

/// A running least-squares fit of backend time against frame index: `t(n) = t₀ + n / rate`.
///
/// Each callback adds one point: the index of its first frame and its capture timestamp. The fit is
/// of the residual against the nominal rate, `t − t_first − (n − n_first)/nominal = a + c·(n −
/// n_first)`, with Welford's running sums (stable over hours of audio), and its slope is pulled
/// towards the nominal rate by a ridge term worth `PRIOR_JITTER / PRIOR_RATE_ERROR` = 1 s of
/// spread, so that the first few callbacks, whose timestamps jitter by as much as their spacing,
/// cannot tilt it; after a second or two of audio the data decide. A device whose clock runs
/// 50 ppm fast shows as a measured [`rate`](FrameClock::rate) 50 ppm above nominal.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameClock {
    nominal: f64,
    first: Option<(u64, f64)>,
    n: u64,
    mean_x: f64,
    mean_y: f64,
    sxx: f64,
    sxy: f64,
    syy: f64,
}

impl FrameClock {
    /// An empty fit for a device running at `nominal_rate` Hz (positive).
    pub fn new(nominal_rate: f64) -> FrameClock {
        FrameClock {
            nominal: nominal_rate,
            first: None,
            n: 0,
            mean_x: 0.0,
            mean_y: 0.0,
            sxx: 0.0,
            sxy: 0.0,
            syy: 0.0,
        }
    }

    /// The rate the device was asked for (Hz).
    pub fn nominal_rate(&self) -> f64 {
        self.nominal
    }

    /// Adds one point: frame `frame` was captured at backend time `t` (s). A non-finite `t` is
    /// ignored.
    pub fn add(&mut self, frame: u64, t: f64) {
        if !t.is_finite() {
            return;
        }
        let (f0, t0) = *self.first.get_or_insert((frame, t));
        let x = frame as f64 - f0 as f64;
        let y = t - t0 - x / self.nominal;
        self.n += 1;
        let n = self.n as f64;
        let dx = x - self.mean_x;
        let dy = y - self.mean_y;
        self.mean_x += dx / n;
        self.mean_y += dy / n;
        self.sxx += dx * (x - self.mean_x);
        self.sxy += dx * (y - self.mean_y);
        self.syy += dy * (y - self.mean_y);
    }

    /// How many points the fit has.
    pub fn points(&self) -> u64 {
        self.n
    }

    /// The fitted slope of the residual (s per frame).
    fn slope(&self) -> f64 {
        let ridge = (PRIOR_JITTER / PRIOR_RATE_ERROR * self.nominal).powi(2);
        self.sxy / (self.sxx + ridge)
    }

    /// The backend time (s) at which frame `frame` was captured; NaN before the first point.
    pub fn time_of_frame(&self, frame: u64) -> f64 {
        let Some((f0, t0)) = self.first else {
            return f64::NAN;
        };
        let x = frame as f64 - f0 as f64;
        let c = self.slope();
        t0 + x / self.nominal + (self.mean_y - c * self.mean_x) + c * x
    }

    /// The (fractional) frame index captured at backend time `t`; NaN before the first point.
    pub fn frame_at_time(&self, t: f64) -> f64 {
        let Some((f0, t0)) = self.first else {
            return f64::NAN;
        };
        let c = self.slope();
        let a = self.mean_y - c * self.mean_x;
        f0 as f64 + (t - t0 - a) / (1.0 / self.nominal + c)
    }

    /// The measured rate (Hz): the nominal rate until the fit has points.
    pub fn rate(&self) -> f64 {
        1.0 / (1.0 / self.nominal + self.slope())
    }

    /// The root-mean-square distance (s) of the points from the fit: the timestamps' jitter as the
    /// fit sees it. 0 before two points.
    pub fn residual_rms(&self) -> f64 {
        if self.n < 2 {
            return 0.0;
        }
        let c = self.slope();
        let ss = self.syy - 2.0 * c * self.sxy + c * c * self.sxx;
        (ss.max(0.0) / self.n as f64).sqrt()
    }
}

/// Maps a stream's timestamps (nanoseconds on the sound system's clock) onto backend time (seconds
/// since the backend's `Instant` epoch).
///
/// At the first callback it anchors the two clocks: the callback's own timestamp is taken to be
/// the backend time `now` read inside that callback. Every capture timestamp is then placed by how
/// far the stream clock has moved since the anchor, so later callbacks' scheduling delays do not
/// enter. The anchor's error (how late the first callback ran after the sound system stamped it,
/// typically tens of microseconds) is one constant offset for the run; [`CallbackClock::lag`]
/// shows it and any drift between the two clocks.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CallbackClock {
    anchor: Option<(f64, u128)>,
}

impl CallbackClock {
    /// A clock not yet anchored.
    pub fn new() -> CallbackClock {
        CallbackClock::default()
    }

    /// Whether the first callback has anchored it.
    pub fn is_anchored(&self) -> bool {
        self.anchor.is_some()
    }

    /// The backend time (s) of a callback's capture instant. `now` is the backend time read in the
    /// callback, `callback_ns` and `capture_ns` the callback's two stream timestamps.
    pub fn capture_time(&mut self, now: f64, callback_ns: u128, capture_ns: u128) -> f64 {
        self.callback_time(now, callback_ns) + signed_seconds(capture_ns, callback_ns)
    }

    /// The backend time (s) of a callback's own timestamp (anchoring the clock on the first call).
    pub fn callback_time(&mut self, now: f64, callback_ns: u128) -> f64 {
        let (now0, callback0) = *self.anchor.get_or_insert((now, callback_ns));
        now0 + signed_seconds(callback_ns, callback0)
    }

    /// How much later (s) `now` is than the mapped callback timestamp: 0 at the anchor, small and
    /// positive after (the callback's scheduling delay); a steady growth or a negative value means
    /// the stream clock and the backend's clock drift apart. NaN before the anchor.
    pub fn lag(&self, now: f64, callback_ns: u128) -> f64 {
        match self.anchor {
            Some((now0, callback0)) => now - (now0 + signed_seconds(callback_ns, callback0)),
            None => f64::NAN,
        }
    }
}

/// `a − b` in seconds, from nanoseconds.
fn signed_seconds(a: u128, b: u128) -> f64 {
    if a >= b {
        (a - b) as f64 * 1e-9
    } else {
        -((b - a) as f64 * 1e-9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_points_give_the_exact_line() {
        let rate = 48_000.0 * (1.0 + 80e-6);
        let mut c = FrameClock::new(48_000.0);
        assert!(c.time_of_frame(0).is_nan());
        assert_eq!(c.rate(), 48_000.0);
        for k in 0..2_000u64 {
            let frame = k * 480;
            c.add(frame, 12.5 + frame as f64 / rate);
        }
        c.add(100, f64::NAN);
        assert_eq!(c.points(), 2_000);
        let ppm = (c.rate() / rate - 1.0) * 1e6;
        assert!(ppm.abs() < 0.01, "{ppm} ppm");
        let n = 500_000;
        assert!((c.time_of_frame(n) - (12.5 + n as f64 / rate)).abs() < 1e-7);
        assert!((c.frame_at_time(c.time_of_frame(n)) - n as f64).abs() < 1e-3);
        assert!(c.residual_rms() < 1e-7, "{}", c.residual_rms());
    }

    #[test]
    fn a_few_jittered_points_do_not_tilt_the_fit() {
        // Two callbacks 10 ms apart, the second stamped 0.5 ms late: a plain fit would measure a
        // rate 5 % low; the ridge keeps it within 100 ppm of nominal.
        let mut c = FrameClock::new(44_100.0);
        c.add(0, 1.0);
        c.add(441, 1.0 + 0.010 + 0.0005);
        assert!((c.rate() / 44_100.0 - 1.0).abs() < 1e-4, "{}", c.rate());
    }

    #[test]
    fn callback_clock_anchors_once_and_follows_the_stream_clock() {
        let mut c = CallbackClock::new();
        assert!(c.lag(1.0, 0).is_nan());
        // First callback: stream clock at 5 s, captured 3 ms before; backend time 2.0 s.
        let t = c.capture_time(2.0, 5_000_000_000, 4_997_000_000);
        assert!(c.is_anchored());
        assert!((t - 1.997).abs() < 1e-12);
        // 10 ms later on the stream clock; the callback ran 2 ms late on the backend's clock, which
        // does not move the capture time.
        let t2 = c.capture_time(2.012, 5_010_000_000, 5_007_000_000);
        assert!((t2 - 2.007).abs() < 1e-12, "{t2}");
        assert!((c.lag(2.012, 5_010_000_000) - 0.002).abs() < 1e-12);
        // A capture stamp after the callback stamp is also placed.
        let t3 = c.capture_time(2.02, 5_020_000_000, 5_020_000_500);
        assert!((t3 - 2.0200005).abs() < 1e-12);
    }
}
