//! Output pacing: free-running, real time against a monotonic clock, or one
//! frame per trigger line.
//!
//! [`Realtime`] schedules frame `k` at `start + k · den/num` seconds (exact
//! integer nanoseconds, no drift), sleeps until each deadline, and counts a
//! frame as late when it was ready only after its deadline; late frames are
//! sent at once, never dropped. The clock is a trait so tests check the
//! schedule with a fake clock instead of timing the machine.

use std::io::BufRead;
use std::time::{Duration, Instant};

/// A monotonic clock that can sleep.
pub trait Clock {
    /// Time since an arbitrary fixed origin.
    fn now(&self) -> Duration;
    /// Sleeps until `now() >= t`.
    fn sleep_until(&mut self, t: Duration);
}

/// The real clock: [`Instant`] and [`std::thread::sleep`].
#[derive(Debug)]
pub struct MonotonicClock {
    origin: Instant,
}

impl Default for MonotonicClock {
    fn default() -> Self {
        MonotonicClock {
            origin: Instant::now(),
        }
    }
}

impl Clock for MonotonicClock {
    fn now(&self) -> Duration {
        self.origin.elapsed()
    }
    fn sleep_until(&mut self, t: Duration) {
        loop {
            let now = self.now();
            if now >= t {
                return;
            }
            std::thread::sleep(t - now);
        }
    }
}

/// Real-time pacing at `num/den` frames per second.
#[derive(Debug)]
pub struct Realtime<C: Clock> {
    clock: C,
    fps: (u32, u32),
    start: Option<Duration>,
    next: u64,
    late: u64,
}

impl<C: Clock> Realtime<C> {
    /// Paces at `fps = (num, den)` frames per second on `clock`.
    pub fn new(clock: C, fps: (u32, u32)) -> Realtime<C> {
        Realtime {
            clock,
            fps: (fps.0.max(1), fps.1.max(1)),
            start: None,
            next: 0,
            late: 0,
        }
    }

    /// Deadline of frame `k` relative to the first frame.
    pub fn offset(&self, k: u64) -> Duration {
        let ns = k as u128 * self.fps.1 as u128 * 1_000_000_000 / self.fps.0 as u128;
        Duration::from_nanos(ns.min(u64::MAX as u128) as u64)
    }

    /// Waits until the next frame's deadline (the first frame leaves at
    /// once and sets the origin); returns whether the frame was late.
    pub fn wait(&mut self) -> bool {
        let now = self.clock.now();
        let start = *self.start.get_or_insert(now);
        let deadline = start + self.offset(self.next);
        self.next += 1;
        if now > deadline {
            self.late += 1;
            true
        } else {
            self.clock.sleep_until(deadline);
            false
        }
    }

    /// Frames that were ready only after their deadline.
    pub fn late(&self) -> u64 {
        self.late
    }

    /// The clock (to read the time of a send).
    pub fn clock(&self) -> &C {
        &self.clock
    }
}

/// One frame per line of a trigger file or FIFO; end of file ends the run.
/// A line is any bytes up to a newline, at most
/// [`MAX_TRIGGER_LINE`](crate::limits::MAX_TRIGGER_LINE) of them: a longer
/// one (`/dev/zero`) is an `InvalidData` error, not a buffer that grows
/// until memory runs out.
pub struct Trigger<R: BufRead> {
    reader: R,
    line: Vec<u8>,
}

impl<R: BufRead> Trigger<R> {
    /// Triggers read from `reader`.
    pub fn new(reader: R) -> Trigger<R> {
        Trigger {
            reader,
            line: Vec::new(),
        }
    }

    /// Blocks for the next trigger line: `Ok(false)` at end of file.
    pub fn wait(&mut self) -> std::io::Result<bool> {
        use crate::limits::MAX_TRIGGER_LINE;
        use std::io::Read;
        self.line.clear();
        let n = (&mut self.reader)
            .take(MAX_TRIGGER_LINE as u64 + 1)
            .read_until(b'\n', &mut self.line)?;
        if n > MAX_TRIGGER_LINE && self.line.last() != Some(&b'\n') {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("a line longer than {MAX_TRIGGER_LINE} bytes (MAX_TRIGGER_LINE)"),
            ));
        }
        Ok(n > 0)
    }
}

/// A histogram of non-negative millisecond values in constant memory: one
/// bin for values under [`LogHistogram::FLOOR_MS`], then bins 1 % wide
/// (relative) up to [`LogHistogram::CEIL_MS`], so a quantile is known to
/// within 1 % however many values there were.
#[derive(Clone, Debug)]
pub struct LogHistogram {
    bins: Vec<u64>,
    count: u64,
    max: f64,
}

impl Default for LogHistogram {
    fn default() -> Self {
        LogHistogram {
            bins: vec![0; Self::BINS + 2],
            count: 0,
            max: 0.0,
        }
    }
}

impl LogHistogram {
    /// Values below this (a nanosecond) count as zero.
    pub const FLOOR_MS: f64 = 1e-6;
    /// Values above this (a day) share the last bin.
    pub const CEIL_MS: f64 = 86_400_000.0;
    const RATIO: f64 = 1.01;
    const BINS: usize = 3330; // ln(CEIL / FLOOR) / ln(RATIO), rounded up

    /// Counts `v` milliseconds.
    pub fn add(&mut self, v: f64) {
        let v = if v.is_finite() {
            v.max(0.0)
        } else {
            Self::CEIL_MS
        };
        let b = if v < Self::FLOOR_MS {
            0
        } else {
            1 + ((v / Self::FLOOR_MS).ln() / Self::RATIO.ln())
                .floor()
                .min(Self::BINS as f64) as usize
        };
        self.bins[b] += 1;
        self.count += 1;
        self.max = self.max.max(v);
    }

    /// The `q` quantile (0..=1): the upper edge of the bin holding it (0
    /// for the zero bin), never above the largest value counted.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = ((self.count as f64 * q).ceil() as u64).clamp(1, self.count);
        let mut seen = 0;
        for (b, &n) in self.bins.iter().enumerate() {
            seen += n;
            if seen >= rank {
                if b == 0 {
                    return 0.0;
                }
                return (Self::FLOOR_MS * Self::RATIO.powi(b as i32)).min(self.max);
            }
        }
        self.max
    }

    /// The largest value counted.
    pub fn max(&self) -> f64 {
        self.max
    }
}

/// Send-time statistics for `--report-timing`, in constant memory however
/// long the run: counts, the interval sum, and histograms of the interval
/// jitter and of the deadline error (no send time is kept).
#[derive(Debug, Default)]
pub struct Timing {
    first: Option<Duration>,
    last: Option<Duration>,
    sends: u64,
    interval_sum_ms: f64,
    /// |interval − period| per interval, ms; filled once the period is known.
    jitter: LogHistogram,
    /// |send − (first + k·period)| per send, ms.
    deadline: LogHistogram,
    period: Option<Duration>,
}

impl Timing {
    /// Statistics against the nominal period `period`.
    pub fn with_period(period: Duration) -> Timing {
        Timing {
            period: Some(period),
            ..Timing::default()
        }
    }

    /// Records a send at `t`.
    pub fn record(&mut self, t: Duration) {
        let p = self.period.unwrap_or_default().as_secs_f64() * 1e3;
        let first = *self.first.get_or_insert(t);
        if let Some(prev) = self.last {
            let iv = t.saturating_sub(prev).as_secs_f64() * 1e3;
            self.interval_sum_ms += iv;
            self.jitter.add((iv - p).abs());
        }
        let ideal = self.sends as f64 * p;
        self.deadline
            .add((t.saturating_sub(first).as_secs_f64() * 1e3 - ideal).abs());
        self.last = Some(t);
        self.sends += 1;
    }

    /// One line: frames, mean interval, p99 and max jitter against the
    /// nominal period, and the p99 of the sends against their schedule.
    pub fn report(&self) -> String {
        let (Some(first), Some(last)) = (self.first, self.last) else {
            return "timing: fewer than two frames sent".into();
        };
        if self.sends < 2 {
            return "timing: fewer than two frames sent".into();
        }
        let p = self.period.unwrap_or_default().as_secs_f64() * 1e3;
        let mean = self.interval_sum_ms / (self.sends - 1) as f64;
        format!(
            "timing: {} frames over {:.2} s, interval mean {mean:.3} ms (nominal {p:.3} ms), \
             jitter p99 {:.3} ms, max {:.3} ms; send vs schedule p99 {:.3} ms",
            self.sends,
            (last - first).as_secs_f64(),
            self.jitter.quantile(0.99),
            self.jitter.max(),
            self.deadline.quantile(0.99)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;
    use std::rc::Rc;

    /// A fake clock: time advances only by sleeping or by `work`.
    #[derive(Clone, Default)]
    struct Fake {
        now: Rc<Cell<Duration>>,
        sleeps: Rc<Cell<u32>>,
    }
    impl Clock for Fake {
        fn now(&self) -> Duration {
            self.now.get()
        }
        fn sleep_until(&mut self, t: Duration) {
            self.sleeps.set(self.sleeps.get() + 1);
            if t > self.now.get() {
                self.now.set(t);
            }
        }
    }

    #[test]
    fn realtime_schedule_is_exact_and_late_frames_are_counted_not_dropped() {
        let clock = Fake::default();
        clock.now.set(Duration::from_millis(5));
        let mut pace = Realtime::new(clock.clone(), (30000, 1001));
        let mut sent = Vec::new();
        for k in 0..300u64 {
            // Rendering takes 10 ms, except frames 100..103 which take 80 ms.
            let work = if (100..103).contains(&k) { 80 } else { 10 };
            clock.now.set(clock.now.get() + Duration::from_millis(work));
            pace.wait();
            sent.push(clock.now.get());
        }
        // Frame 0 leaves at once; the others at start + k·1001/30000 s unless late.
        let start = sent[0];
        for (k, &t) in sent.iter().enumerate().skip(1) {
            let ideal =
                start + Duration::from_nanos((k as u128 * 1001 * 1_000_000_000 / 30000) as u64);
            assert!(t >= ideal, "frame {k} left early");
            // 3 × 80 ms of work puts it ~140 ms behind; 23 ms of slack per
            // frame catches up within 10 frames.
            if !(100..115).contains(&k) {
                assert_eq!(t, ideal, "frame {k} on schedule");
            }
        }
        assert!(
            pace.late() >= 2,
            "the slow frames are late: {}",
            pace.late()
        );
        assert_eq!(sent.len(), 300, "none dropped");
        // No drift after 300 frames: exactly 299 periods.
        assert_eq!(
            sent[299] - start,
            Duration::from_nanos(299 * 1001 * 1_000_000_000 / 30000)
        );
    }

    #[test]
    fn trigger_one_frame_per_line() {
        let mut t = Trigger::new(&b"go\n\nx\n"[..]);
        assert!(t.wait().expect("read"));
        assert!(t.wait().expect("read"));
        assert!(t.wait().expect("read"));
        assert!(!t.wait().expect("eof"));
    }

    #[test]
    fn an_endless_trigger_line_is_refused_not_buffered() {
        use crate::limits::MAX_TRIGGER_LINE;
        let zeros = vec![0u8; 3 * MAX_TRIGGER_LINE];
        let mut t = Trigger::new(&zeros[..]);
        let e = t.wait().expect_err("too long");
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidData);
        assert!(e.to_string().contains("MAX_TRIGGER_LINE"), "{e}");
        // A line of exactly the limit (newline included) is fine.
        let mut ok = vec![b'x'; MAX_TRIGGER_LINE - 1];
        ok.push(b'\n');
        let mut t = Trigger::new(&ok[..]);
        assert!(t.wait().expect("at the limit"));
        assert!(!t.wait().expect("eof"));
    }

    #[test]
    fn timing_report_numbers() {
        let mut t = Timing::with_period(Duration::from_millis(40));
        for k in 0..100u64 {
            t.record(Duration::from_millis(40 * k));
        }
        let r = t.report();
        assert!(r.contains("interval mean 40.000 ms"), "{r}");
        assert!(r.contains("jitter p99 0.000 ms"), "{r}");
        assert!(r.contains("send vs schedule p99 0.000 ms"), "{r}");
    }

    #[test]
    fn quantiles_within_one_percent_in_constant_memory() {
        let mut h = LogHistogram::default();
        // 1..=100_000 µs: the p99 is 99 ms, the max 100 ms.
        for us in 1..=100_000u64 {
            h.add(us as f64 / 1000.0);
        }
        let p99 = h.quantile(0.99);
        assert!((p99 / 99.0 - 1.0).abs() < 0.011, "{p99}");
        assert_eq!(h.max(), 100.0);
        assert!((h.quantile(0.5) / 50.0 - 1.0).abs() < 0.011);
        assert_eq!(h.bins.len(), LogHistogram::BINS + 2, "no growth");
        // One slow send among many on time: the p99 stays 0, the max shows it.
        let mut t = Timing::with_period(Duration::from_millis(10));
        let mut at = Duration::ZERO;
        for k in 0..1000 {
            at += Duration::from_millis(if k == 500 { 60 } else { 10 });
            t.record(at);
        }
        let r = t.report();
        assert!(r.contains("jitter p99 0.000 ms, max 50.000 ms"), "{r}");
    }
}
