//! Space-filling samples of a sweep's ranges: Latin hypercube and Sobol', both seeded and
//! fully specified here so that a spec gives the same runs on every machine and version.

/// SplitMix64 (Steele, Lea and Flood 2014): a small, fully specified generator.
struct SplitMix64(u64);

impl SplitMix64 {
    /// The next 64 random bits.
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in 0..=n.
    fn up_to(&mut self, n: usize) -> usize {
        (self.next_u64() % (n as u64 + 1)) as usize
    }
}

/// `count` points of a Latin hypercube in [0, 1)^dims: each axis cut into `count` equal
/// strata, each stratum sampled once, the strata of different axes paired by random
/// permutations. Point-major: `result[i][d]`.
pub fn latin_hypercube(dims: usize, count: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64(seed);
    let columns: Vec<Vec<f64>> = (0..dims)
        .map(|_| {
            let mut strata: Vec<usize> = (0..count).collect();
            for i in (1..count).rev() {
                strata.swap(i, rng.up_to(i));
            }
            strata
                .iter()
                .map(|&s| (s as f64 + rng.unit()) / count as f64)
                .collect()
        })
        .collect();
    (0..count)
        .map(|i| columns.iter().map(|c| c[i]).collect())
        .collect()
}

/// Dimensions [`sobol`] supports: the first of the sequence, then one per row of
/// [`JOE_KUO`].
pub const SOBOL_MAX_DIMS: usize = 1 + JOE_KUO.len();

/// Joe and Kuo's direction numbers (`new-joe-kuo-6.21201`, dimensions 2 to 16): the degree s
/// of the primitive polynomial, its coefficients a, and the initial m_1..m_s.
const JOE_KUO: [(u32, u32, &[u32]); 15] = [
    (1, 0, &[1]),
    (2, 1, &[1, 3]),
    (3, 1, &[1, 3, 1]),
    (3, 2, &[1, 1, 1]),
    (4, 1, &[1, 1, 3, 3]),
    (4, 4, &[1, 3, 5, 13]),
    (5, 2, &[1, 1, 5, 5, 17]),
    (5, 4, &[1, 1, 5, 5, 5]),
    (5, 7, &[1, 1, 7, 11, 19]),
    (5, 11, &[1, 1, 5, 1, 1]),
    (5, 13, &[1, 1, 1, 3, 11]),
    (5, 14, &[1, 3, 5, 5, 31]),
    (6, 1, &[1, 3, 3, 9, 7, 49]),
    (6, 13, &[1, 1, 1, 15, 21, 21]),
    (6, 16, &[1, 3, 1, 13, 27, 49]),
];

/// Bits of a Sobol' coordinate.
const BITS: u32 = 32;

/// The 32 direction numbers v_1..v_32 (as v_k · 2^32) of Sobol' dimension `d` (0-based).
fn directions(d: usize) -> [u32; BITS as usize] {
    let mut v = [0u32; BITS as usize];
    if d == 0 {
        // The first dimension is the van der Corput sequence: m_k = 1.
        for (k, vk) in v.iter_mut().enumerate() {
            *vk = 1 << (BITS - 1 - k as u32);
        }
        return v;
    }
    let (s, a, m) = JOE_KUO[d - 1];
    let s = s as usize;
    for k in 0..s {
        v[k] = m[k] << (BITS - 1 - k as u32);
    }
    // Bratley and Fox's recurrence: v_k = a_1 v_{k-1} ^ ... ^ a_{s-1} v_{k-s+1} ^ v_{k-s} ^
    // (v_{k-s} >> s), with a_j the bits of `a` from the highest.
    for k in s..BITS as usize {
        let mut x = v[k - s] ^ (v[k - s] >> s);
        for j in 1..s {
            if (a >> (s - 1 - j)) & 1 == 1 {
                x ^= v[k - j];
            }
        }
        v[k] = x;
    }
    v
}

/// The first `count` points of the Sobol' sequence in [0, 1)^dims (Joe-Kuo direction numbers,
/// Gray-code order, the first point the origin), each coordinate digitally shifted (XOR) by
/// random bits drawn from `seed` unless `seed` is 0. A shift keeps the sequence's
/// stratification: every 2^k consecutive points from the start still fill each of the 2^k
/// equal intervals of every axis once. Point-major: `result[i][d]`. `None` if
/// `dims > SOBOL_MAX_DIMS`.
pub fn sobol(dims: usize, count: usize, seed: u64) -> Option<Vec<Vec<f64>>> {
    if dims > SOBOL_MAX_DIMS {
        return None;
    }
    let v: Vec<[u32; BITS as usize]> = (0..dims).map(directions).collect();
    let mut rng = SplitMix64(seed);
    let shift: Vec<u32> = (0..dims)
        .map(|_| {
            if seed == 0 {
                0
            } else {
                (rng.next_u64() >> 32) as u32
            }
        })
        .collect();
    let mut x = vec![0u32; dims];
    let mut points = Vec::with_capacity(count);
    for i in 0..count {
        if i > 0 {
            // Point i differs from point i-1 in the direction of the lowest zero bit of i-1.
            let c = (i - 1).trailing_ones() as usize;
            for (xd, vd) in x.iter_mut().zip(&v) {
                *xd ^= vd[c.min(BITS as usize - 1)];
            }
        }
        points.push(
            x.iter()
                .zip(&shift)
                .map(|(xd, s)| f64::from(xd ^ s) / 2f64.powi(BITS as i32))
                .collect(),
        );
    }
    Some(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether the first `n` values of every axis fill each of the `n` equal intervals once.
    fn stratified(points: &[Vec<f64>], n: usize) -> bool {
        let dims = points[0].len();
        (0..dims).all(|d| {
            let mut cells: Vec<usize> = points[..n]
                .iter()
                .map(|p| (p[d] * n as f64) as usize)
                .collect();
            cells.sort_unstable();
            cells == (0..n).collect::<Vec<_>>()
        })
    }

    #[test]
    fn a_latin_hypercube_has_one_point_per_stratum_and_is_seeded() {
        let points = latin_hypercube(3, 10, 7);
        assert!(stratified(&points, 10));
        assert_eq!(latin_hypercube(3, 10, 7), points);
        assert_ne!(latin_hypercube(3, 10, 8), points);
    }

    /// The unshifted sequence's first points against the values of scipy.stats.qmc.Sobol
    /// (scramble=False), which uses the same direction numbers.
    #[test]
    fn sobol_matches_the_reference_sequence() {
        let points = sobol(4, 8, 0).unwrap_or_default();
        let expected = [
            [0.0, 0.0, 0.0, 0.0],
            [0.5, 0.5, 0.5, 0.5],
            [0.75, 0.25, 0.25, 0.25],
            [0.25, 0.75, 0.75, 0.75],
            [0.375, 0.375, 0.625, 0.875],
            [0.875, 0.875, 0.125, 0.375],
            [0.625, 0.125, 0.875, 0.625],
            [0.125, 0.625, 0.375, 0.125],
        ];
        for (p, e) in points.iter().zip(expected) {
            assert_eq!(p.as_slice(), e.as_slice());
        }
    }

    #[test]
    fn every_dimension_is_stratified_shifted_or_not() {
        for seed in [0, 1, 42] {
            let points = sobol(SOBOL_MAX_DIMS, 256, seed).unwrap_or_default();
            for n in [2, 4, 16, 64, 256] {
                assert!(stratified(&points, n), "seed {seed}, {n} points");
            }
            assert!(points.iter().flatten().all(|x| (0.0..1.0).contains(x)));
        }
        assert_ne!(sobol(2, 4, 1), sobol(2, 4, 2));
        assert!(sobol(SOBOL_MAX_DIMS + 1, 4, 0).is_none());
    }

    /// Points of all 16 dimensions deep in the sequence, against scipy.stats.qmc.Sobol
    /// (scramble=False), times 256: a wrong direction number in any row shows here.
    #[test]
    fn sobol_matches_the_reference_in_every_dimension() {
        let points = sobol(SOBOL_MAX_DIMS, 256, 0).unwrap_or_default();
        let expected: [(usize, [u8; 16]); 3] = [
            (
                13,
                [
                    208, 176, 208, 16, 112, 240, 144, 144, 144, 112, 208, 240, 16, 208, 48, 144,
                ],
            ),
            (
                100,
                [
                    106, 66, 198, 186, 226, 190, 6, 122, 162, 178, 118, 174, 122, 218, 82, 126,
                ],
            ),
            (
                255,
                [
                    1, 255, 197, 147, 157, 251, 227, 45, 113, 91, 35, 43, 51, 163, 157, 133,
                ],
            ),
        ];
        for (i, row) in expected {
            let ours: Vec<f64> = points[i].iter().map(|x| x * 256.0).collect();
            let theirs: Vec<f64> = row.iter().map(|&x| f64::from(x)).collect();
            assert_eq!(ours, theirs, "point {i}");
        }
    }
}
