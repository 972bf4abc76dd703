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
pub struct Trigger<R: BufRead> {
    reader: R,
    line: String,
}

impl<R: BufRead> Trigger<R> {
    /// Triggers read from `reader`.
    pub fn new(reader: R) -> Trigger<R> {
        Trigger {
            reader,
            line: String::new(),
        }
    }

    /// Blocks for the next trigger line: `Ok(false)` at end of file.
    pub fn wait(&mut self) -> std::io::Result<bool> {
        self.line.clear();
        Ok(self.reader.read_line(&mut self.line)? > 0)
    }
}

/// Send-time statistics for `--report-timing`.
#[derive(Debug, Default)]
pub struct Timing {
    sends: Vec<Duration>,
}

impl Timing {
    /// Records a send at `t`.
    pub fn record(&mut self, t: Duration) {
        self.sends.push(t);
    }

    /// One line: frames, mean interval, p99 and max jitter against the
    /// nominal period `period`.
    pub fn report(&self, period: Duration) -> String {
        if self.sends.len() < 2 {
            return "timing: fewer than two frames sent".into();
        }
        let iv: Vec<f64> = self
            .sends
            .windows(2)
            .map(|w| (w[1] - w[0]).as_secs_f64() * 1e3)
            .collect();
        let p = period.as_secs_f64() * 1e3;
        let mean = iv.iter().sum::<f64>() / iv.len() as f64;
        let mut jit: Vec<f64> = iv.iter().map(|v| (v - p).abs()).collect();
        jit.sort_by(f64::total_cmp);
        let p99 = jit[((jit.len() as f64 * 0.99).ceil() as usize).clamp(1, jit.len()) - 1];
        let max = jit[jit.len() - 1];
        // Deadline error of each send against the ideal schedule.
        let t0 = self.sends[0];
        let mut dl: Vec<f64> = self
            .sends
            .iter()
            .enumerate()
            .map(|(k, &t)| ((t - t0).as_secs_f64() - k as f64 * period.as_secs_f64()).abs() * 1e3)
            .collect();
        dl.sort_by(f64::total_cmp);
        let dl99 = dl[((dl.len() as f64 * 0.99).ceil() as usize).clamp(1, dl.len()) - 1];
        format!(
            "timing: {} frames over {:.2} s, interval mean {mean:.3} ms (nominal {p:.3} ms), \
             jitter p99 {p99:.3} ms, max {max:.3} ms; send vs schedule p99 {dl99:.3} ms",
            self.sends.len(),
            (self.sends[self.sends.len() - 1] - t0).as_secs_f64()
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
    fn timing_report_numbers() {
        let mut t = Timing::default();
        for k in 0..100u64 {
            t.record(Duration::from_millis(40 * k));
        }
        let r = t.report(Duration::from_millis(40));
        assert!(r.contains("interval mean 40.000 ms"), "{r}");
        assert!(r.contains("jitter p99 0.000 ms"), "{r}");
    }
}
