//! The mean and variance of a layer norm's rows as torch's CPU kernel computes them (ATen's
//! `RowwiseMoments`, `ATen/native/cpu/moments_utils.h`): Welford's updates over a row's 8-lane
//! vectors, chunks of 16 vectors merged pairwise up a stack, a scalar Welford over the last
//! `dim % 8` features, then the 8 lanes merged in turn. Its rounding, not a more accurate one:
//! a layer norm's last bits reach the sampled candidates, which DDIM-10 amplifies to 1e-4s.
//!
//! Up to 8 rows at a time: the vector part row by row, then the rows' lanes transposed so the
//! scalar steps run with one row per lane (the same operations, as vectors).

use wide::f32x8;

use crate::math::{fma8, transpose8};

/// Vectors per chunk (ATen's `kChunkSize`).
const CHUNK: usize = 16;

/// `1 / (j + 1)` for the `j`-th vector of a chunk, as ATen divides.
const RECIPROCALS: [f32; CHUNK] = {
    let mut r = [0.0f32; CHUNK];
    let mut j = 0;
    while j < CHUNK {
        r[j] = 1.0 / (j + 1) as f32;
        j += 1;
    }
    r
};

/// Welford's moments of one stack entry: count, mean and sum of squared deviations per lane.
#[derive(Clone, Copy)]
struct Moments {
    count: usize,
    mean: f32x8,
    m2: f32x8,
}

impl Moments {
    const ZERO: Self = Self {
        count: 0,
        mean: f32x8::ZERO,
        m2: f32x8::ZERO,
    };

    /// `other` merged into `self` (ATen's `AddMomentsVec`).
    #[inline(always)]
    fn add(&mut self, other: &Moments) {
        let n = self.count + other.count;
        let c = if n == 0 {
            0.0
        } else {
            other.count as f32 / n as f32
        };
        let delta = other.mean - self.mean;
        let m2 = self.m2 + other.m2;
        let c_delta = f32x8::splat(c) * delta;
        let count_delta = delta * f32x8::splat(self.count as f32);
        self.mean += c_delta;
        self.m2 = fma8(count_delta, c_delta, m2);
        self.count = n;
    }
}

/// The moments per lane of a row's whole vectors (`row.len()` a multiple of 8).
fn vector_moments(row: &[f32]) -> Moments {
    let n = row.len() / 8;
    let chunks = n.div_ceil(CHUNK);
    let depth = chunks.next_power_of_two().trailing_zeros() as usize;
    let mut small = [Moments::ZERO; 8];
    let mut large = Vec::new();
    let stack: &mut [Moments] = if depth <= small.len() {
        &mut small
    } else {
        large.resize(depth, Moments::ZERO);
        &mut large
    };
    for (i, chunk) in row.chunks(CHUNK * 8).enumerate() {
        let (mut mean, mut m2) = (f32x8::ZERO, f32x8::ZERO);
        for (j, v) in chunk.chunks_exact(8).enumerate() {
            let x = f32x8::new(v.try_into().expect("eight lanes"));
            let delta = x - mean;
            mean = fma8(f32x8::splat(RECIPROCALS[j]), delta, mean);
            m2 = fma8(delta, x - mean, m2);
        }
        let count = chunk.len() / 8;
        stack[0].add(&Moments { count, mean, m2 });
        let mut mask = i + 1;
        let mut j = 1;
        while j < depth && mask & 1 == 0 {
            let below = stack[j - 1];
            stack[j].add(&below);
            stack[j - 1] = Moments::ZERO;
            mask >>= 1;
            j += 1;
        }
    }
    for i in 1..depth {
        let entry = stack[i];
        stack[0].add(&entry);
    }
    stack[0]
}

/// Means and variances of the rows of `x` (up to 8 rows of width `dim`, row-major), row `r` in
/// lane `r` (lanes past the last row hold 0).
pub fn rows8(x: &[f32], dim: usize) -> (f32x8, f32x8) {
    let rows = x.len() / dim;
    debug_assert!(rows <= 8 && rows * dim == x.len());
    let whole = dim - dim % 8;
    let mut means = [[0.0f32; 8]; 8];
    let mut m2s = [[0.0f32; 8]; 8];
    if whole <= CHUNK * 8 {
        // One chunk a row (the shipped widths): the rows' Welford steps in lock step. Merging
        // one chunk into the empty stack leaves its moments as they are.
        let (mut mean, mut m2) = ([f32x8::ZERO; 8], [f32x8::ZERO; 8]);
        for j in 0..whole / 8 {
            let c = f32x8::splat(RECIPROCALS[j]);
            for r in 0..rows {
                let v = &x[r * dim + j * 8..][..8];
                let x = f32x8::new(v.try_into().expect("eight lanes"));
                let delta = x - mean[r];
                mean[r] = fma8(c, delta, mean[r]);
                m2[r] = fma8(delta, x - mean[r], m2[r]);
            }
        }
        for r in 0..rows {
            means[r] = mean[r].to_array();
            m2s[r] = m2[r].to_array();
        }
    } else {
        for r in 0..rows {
            let m = vector_moments(&x[r * dim..][..whole]);
            means[r] = m.mean.to_array();
            m2s[r] = m.m2.to_array();
        }
    }
    // [lane][row]: each lane's moments of every row, as one vector.
    let (lane_means, lane_m2s) = (transpose8(means), transpose8(m2s));
    // The scalar Welford over the features past the last whole vector (unfused, as ATen's).
    let (mut count, mut mean, mut m2) = (0usize, f32x8::ZERO, f32x8::ZERO);
    for f in whole..dim {
        let v = f32x8::new(std::array::from_fn(|r| {
            if r < rows { x[r * dim + f] } else { 0.0 }
        }));
        let delta = v - mean;
        count += 1;
        mean += delta / f32x8::splat(count as f32);
        m2 += delta * (v - mean);
    }
    // Each lane merged in turn (ATen's scalar `AddMoments`, its `m1 += c * delta` and
    // `m2_add + delta * delta * c * m0` each fused into one multiply-add by the compiler).
    let lane_count = whole / 8;
    for (lane_mean, lane_m2) in lane_means.into_iter().zip(lane_m2s) {
        let n = count + lane_count;
        let c = f32x8::splat(if n == 0 {
            0.0
        } else {
            lane_count as f32 / n as f32
        });
        let delta = f32x8::new(lane_mean) - mean;
        mean = fma8(c, delta, mean);
        let spread = fma8(
            delta * delta * c,
            f32x8::splat(count as f32),
            f32x8::new(lane_m2),
        );
        m2 += spread;
        count = n;
    }
    (mean, m2 / f32x8::splat(dim as f32))
}
