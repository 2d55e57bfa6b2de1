//! Small seeded generators for reproducible test data. Each keeps its
//! exact stream: the same seed gives the same numbers on every platform,
//! and tests that compare against recorded values depend on that.

/// The top 53 bits of `z` as a float in `[0, 1)`.
#[inline]
fn unit(z: u64) -> f64 {
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// `next_f64` (uniform in `[0, 1)`, the top 53 bits of `next_u64`) and
/// `next_signed` (uniform in `[-1, 1)`) of a generator with `next_u64`.
macro_rules! uniform_from_bits {
    () => {
        /// Uniform in `[0, 1)`.
        #[inline]
        pub fn next_f64(&mut self) -> f64 {
            unit(self.next_u64())
        }

        /// Uniform in `[-1, 1)`.
        #[inline]
        pub fn next_signed(&mut self) -> f64 {
            self.next_f64() * 2.0 - 1.0
        }
    };
}

/// SplitMix64 (Steele, Lea, Flood 2014): the state advances by the golden
/// gamma `0x9E37_79B9_7F4A_7C15` and each output is the state mixed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The SplitMix64 mix of `z` (the finaliser alone: a hash of `z`).
    #[inline]
    pub fn mix(mut z: u64) -> u64 {
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        Self::mix(self.0)
    }

    uniform_from_bits!();
}

/// xorshift64* (Vigna 2016: shifts 12, 25, 27, multiplier
/// `0x2545_F491_4F6C_DD1D`). The state must not be zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct XorShift64Star(pub u64);

impl XorShift64Star {
    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.0;
        *s ^= *s >> 12;
        *s ^= *s << 25;
        *s ^= *s >> 27;
        s.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    uniform_from_bits!();

    /// Standard normal by Box-Muller from two uniforms (the first kept
    /// above `1e-300`).
    #[inline]
    pub fn next_normal(&mut self) -> f64 {
        let u1 = self.next_f64().max(1e-300);
        let u2 = self.next_f64();
        (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
    }

    /// About standard normal: the sum of four uniforms, centred and scaled
    /// to unit variance (`(u1 + u2 + u3 + u4 - 2) sqrt(3)`), bounded by
    /// `2 sqrt(3)`.
    #[inline]
    pub fn next_gauss4(&mut self) -> f64 {
        let mut u = 0.0;
        for _ in 0..4 {
            u += self.next_f64();
        }
        (u - 2.0) * 3f64.sqrt()
    }
}

/// Marsaglia's xorshift64 (shifts 13, 7, 17). The state must not be zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct XorShift64(pub u64);

impl XorShift64 {
    /// The next 64 random bits (the state itself).
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Uniform in `[-0.5, 0.5)`.
    #[inline]
    pub fn next_centred(&mut self) -> f64 {
        unit(self.next_u64()) - 0.5
    }
}

/// The 64-bit linear congruential generator with Knuth's MMIX multiplier
/// `6364136223846793005`: `s <- a s + c`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lcg64 {
    /// The state.
    pub state: u64,
    /// The increment `c`.
    pub increment: u64,
}

impl Lcg64 {
    /// Knuth's MMIX increment `1442695040888963407`.
    pub const MMIX: u64 = 1_442_695_040_888_963_407;

    /// The MMIX generator (increment [`Lcg64::MMIX`]) from `state`.
    pub const fn mmix(state: u64) -> Self {
        Self {
            state,
            increment: Self::MMIX,
        }
    }

    /// The generator with increment 1 from `state`.
    pub const fn plus_one(state: u64) -> Self {
        Self {
            state,
            increment: 1,
        }
    }

    /// The next state.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self
            .state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(self.increment);
        self.state
    }

    uniform_from_bits!();

    /// `n` samples of a random walk starting at 0: each step adds
    /// `step (2 u - 1)` with `u` uniform in `[0, 1)`, and the walk is
    /// clamped into `[lo, hi]`.
    pub fn walk(&mut self, n: usize, lo: f64, hi: f64, step: f64) -> Vec<f64> {
        let mut x = 0.0f64;
        (0..n)
            .map(|_| {
                let u = self.next_f64();
                x = (x + step * (2.0 * u - 1.0)).clamp(lo, hi);
                x
            })
            .collect()
    }
}

#[cfg(test)]
mod tests;
