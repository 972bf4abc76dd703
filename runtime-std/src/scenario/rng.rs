//! The scenario generators' random numbers: a small, seeded, portable
//! generator, so the same seed gives the same traffic on every platform.

/// A small linear congruential generator: deterministic, seeded draws (the
/// generators' traffic; the test scenes' data).
#[derive(Clone, Debug)]
pub struct Lcg(pub u64);

impl Lcg {
    /// Next value in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Next value in `[-1, 1)`.
    pub fn signed(&mut self) -> f64 {
        2.0 * self.next_f64() - 1.0
    }
}
