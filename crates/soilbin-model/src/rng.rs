//! The project's one pseudo-random generator, self-contained so that a seed gives the same
//! draws on any machine and whatever the versions of the dependencies: the simulator's batches
//! (byte-identical for a campaign and a seed) and the fit's bootstrap and Monte Carlo
//! sensitivity.
//!
//! - [`Rng`] is xoshiro256** (Blackman & Vigna, 2018), seeded through SplitMix64
//!   ([`SplitMix64`], public for discover's fold shuffles).
//! - [`Rng::stream`] derives an independent stream from a seed, a domain tag and an index: the
//!   simulator gives every run, plate test and shear test its own, so its output does not
//!   depend on the order in which threads run, and switching a physical effect on or off leaves
//!   the noise unchanged.
//! - Uniforms take the top 53 bits. Normals use the Box-Muller transform in two forms:
//!   [`Rng::normal`] uses both values of a pair (the second is kept for the next call; the
//!   fit's draws), [`Rng::normal_unpaired`] one value per pair of uniforms, the second
//!   discarded, so the stream position depends only on the number of calls (the simulator's).

/// SplitMix64 step: advances `state` and returns the next output.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// SplitMix64 itself, the generator [`Rng`] is seeded through: a tiny one for shuffles where
/// the stream's quality matters little and its sequence must stay fixed (discover's folds).
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        splitmix64(&mut self.0)
    }
    /// Uniform in 0..n (n > 0; by remainder, so very slightly biased for n far from a power
    /// of two).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// xoshiro256** generator.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
    /// The second value of the last Box-Muller pair of [`Rng::normal`], not yet returned.
    spare: Option<f64>,
}

impl Rng {
    /// A generator seeded from a 64-bit seed through SplitMix64.
    pub fn new(seed: u64) -> Self {
        let mut sm = seed;
        let s = [
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
        ];
        Rng { s, spare: None }
    }

    /// An independent stream for (`seed`, `domain`, `index`): `domain` tags the kind of draw
    /// (the caller's own numbering), `index` the item drawn for.
    pub fn stream(seed: u64, domain: u64, index: u64) -> Self {
        let mut sm = seed;
        let a = splitmix64(&mut sm);
        let mut sm2 = a ^ domain.wrapping_mul(0xD1B5_4A32_D192_ED03);
        let b = splitmix64(&mut sm2);
        let mut sm3 = b ^ index.wrapping_mul(0xAEF1_7502_108E_F2D9);
        Rng::new(splitmix64(&mut sm3))
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform integer in 0..n (n > 0), by Lemire's multiply-shift (bias below 2^-64·n).
    pub fn below(&mut self, n: u64) -> u64 {
        ((u128::from(self.next_u64()) * u128::from(n)) >> 64) as u64
    }

    /// Uniform index in 0..n (n > 0) from one uniform: ⌊u·n⌋, kept below n (the bootstrap's
    /// resampling).
    pub fn index(&mut self, n: usize) -> usize {
        ((self.uniform() * n as f64) as usize).min(n.saturating_sub(1))
    }

    /// Whether an event of probability `p` happens.
    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform() < p
    }

    /// Standard normal by Box-Muller, both values of a pair used: a call returns the kept
    /// second value of the previous pair if there is one, else draws a new pair.
    pub fn normal(&mut self) -> f64 {
        if let Some(v) = self.spare.take() {
            return v;
        }
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let t = 2.0 * std::f64::consts::PI * u2;
        self.spare = Some(r * t.sin());
        r * t.cos()
    }

    /// Standard normal by Box-Muller from two new uniforms, the pair's second value discarded:
    /// every call advances the stream by exactly two draws (a kept value of [`Rng::normal`] is
    /// neither used nor dropped).
    pub fn normal_unpaired(&mut self) -> f64 {
        // 1 − u lies in (0, 1], so the logarithm is finite.
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xoshiro_matches_the_reference_sequence() {
        // Reference: xoshiro256** with state {1, 2, 3, 4} (from the authors' C code).
        let mut r = Rng {
            s: [1, 2, 3, 4],
            spare: None,
        };
        let got: Vec<u64> = (0..4).map(|_| r.next_u64()).collect();
        assert_eq!(got, vec![11520, 0, 1509978240, 1215971899390074240]);
    }

    #[test]
    fn splitmix_seeding_matches_the_reference_sequence() {
        // Reference: SplitMix64 from state 0 (Vigna's splitmix64.c): the first output.
        let mut sm = 0;
        assert_eq!(splitmix64(&mut sm), 0xE220_A839_7B1D_CDAF);
        // The public generator is the same sequence.
        let mut g = SplitMix64::new(0);
        assert_eq!(g.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(g.next_u64(), splitmix64(&mut sm));
        assert!((0..1000).all(|_| g.below(7) < 7));
    }

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let draw = |seed, domain, index| {
            let mut r = Rng::stream(seed, domain, index);
            (0..8).map(|_| r.next_u64()).collect::<Vec<u64>>()
        };
        let a = draw(7, 2, 3);
        assert_eq!(a, draw(7, 2, 3));
        assert_ne!(a, draw(7, 2, 4));
        assert_ne!(a, draw(7, 3, 3));
        assert_ne!(a, draw(8, 2, 3));
    }

    #[test]
    fn normals_have_unit_variance() {
        let mut r = Rng::new(42);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| r.normal_unpaired()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.02, "{var}");
        let u: Vec<u64> = (0..10_000).map(|_| r.below(5)).collect();
        assert!(u.iter().all(|&k| k < 5));
        assert!((0..5).all(|k| u.contains(&k)));
        let i: Vec<usize> = (0..10_000).map(|_| r.index(5)).collect();
        assert!(i.iter().all(|&k| k < 5));
        assert!((0..5).all(|k| i.contains(&k)));
    }

    #[test]
    fn paired_normals_have_unit_variance_and_seeds_repeat() {
        let mut a = Rng::new(7);
        let v: Vec<f64> = (0..20_000).map(|_| a.normal()).collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64;
        assert!(m.abs() < 0.03 && (var - 1.0).abs() < 0.03, "{m} {var}");
        let mut b = Rng::new(7);
        assert_eq!(b.normal(), v[0]);
        assert_ne!(Rng::new(8).normal(), v[0]);
    }

    /// The two normal forms share the first value of a pair; the paired form then returns the
    /// pair's sine value without drawing, the unpaired one draws a new pair.
    #[test]
    fn paired_and_unpaired_normals_differ_only_in_the_second_value() {
        let (mut p, mut u) = (Rng::new(3), Rng::new(3));
        assert_eq!(p.normal(), u.normal_unpaired());
        let second = p.normal();
        let mut check = Rng::new(3);
        let u1 = 1.0 - check.uniform();
        let u2 = check.uniform();
        let expected = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).sin();
        assert_eq!(second, expected);
        // p has drawn two uniforms, u too: their next 64 bits agree.
        assert_eq!(p.next_u64(), u.next_u64());
    }
}
