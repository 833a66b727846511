//! Times the denoiser's attention on the shipped shapes (32 candidates x 8 tokens, d 64, 4 heads;
//! cross-attention over the time token and 3 memory rows), one thread.
//!
//! `cargo run --release -p pcdp-policy --example attention_bench [-- REPEATS]`

use std::time::Instant;

use pcdp_policy::attention::{self, Buffers, Shape};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(300);
    let (cands, d, t, m) = (32, 64, 8, 3);
    let shape = Shape {
        dim: d,
        heads: 4,
        tokens: t,
    };
    let value = |i: usize| ((i * 7919) % 101) as f32 / 50.0 - 1.0;
    let qkv: Vec<f32> = (0..cands * t * 3 * d).map(value).collect();
    let q: Vec<f32> = (0..cands * t * d).map(|i| value(i + 7)).collect();
    let time: (Vec<f32>, Vec<f32>) = (
        (0..d).map(value).collect(),
        (0..d).map(|i| value(i + 3)).collect(),
    );
    let mem: (Vec<f32>, Vec<f32>) = (
        (0..cands * m * d).map(|i| value(i + 11)).collect(),
        (0..cands * m * d).map(|i| value(i + 13)).collect(),
    );
    let mut y = vec![0.0f32; cands * t * d];
    let mut b = Buffers::default();
    let (mut selfs, mut crosses) = (Vec::new(), Vec::new());
    // Every output bit of the last call of each kind, hashed: two builds that compute the same
    // arithmetic print the same hash.
    let mut check = 0u64;
    let mut hash = |y: &[f32]| {
        for v in y {
            check = (check ^ v.to_bits() as u64).wrapping_mul(0x100_0000_01b3);
        }
    };
    for _ in 0..repeats {
        let s = Instant::now();
        for _ in 0..10 {
            attention::self_attention(&qkv, &mut y, shape, &mut b);
        }
        selfs.push(s.elapsed().as_secs_f64() / 10.0);
        hash(&y);
        let s = Instant::now();
        for _ in 0..10 {
            attention::cross_attention(
                &q,
                (&time.0, &time.1),
                (&mem.0, &mem.1),
                m,
                &mut y,
                shape,
                &mut b,
            );
        }
        crosses.push(s.elapsed().as_secs_f64() / 10.0);
        hash(&y);
    }
    println!(
        "self-attention {:.1} us, cross-attention {:.1} us per call of 32 candidates (output bits {check:016x})",
        median(selfs) * 1e6,
        median(crosses) * 1e6
    );
}
