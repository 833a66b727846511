//! The runtime's packed-weight kernel ([`pcdp_policy::kernel`]) against matrixmultiply's GEMM
//! (through ndarray, the kernel it replaced) on the shipped denoiser's shapes: 256 token rows
//! (4 agents x 8 candidates x 8 tokens) times the in-projection (64 -> 192), the output
//! projections (64 -> 64) and the feed-forward (64 -> 256 -> 64). Both in the same run, one
//! thread; a ratio above 1 means the kernel is faster. The last column is what the GELU epilogue
//! adds to the product.
//!
//! `cargo run --release -p pcdp-policy --example kernel_vs_gemm [-- REPEATS]`

use std::time::Instant;

use ndarray::Array2;
use pcdp_policy::kernel::{Activation, Epilogue, Packed};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(200);
    println!("rows x in x out   kernel us  GFLOP/s   gemm us  GFLOP/s   ratio  GELU +us");
    for (rows, inp, out) in [
        (256, 64, 192),
        (256, 64, 64),
        (256, 64, 256),
        (256, 256, 64),
    ] {
        let w = Array2::from_shape_fn((out, inp), |(j, k)| ((j * 7 + k * 3) % 11) as f32 - 5.1);
        let x = Array2::from_shape_fn((rows, inp), |(i, k)| ((i * 13 + k) % 17) as f32 * 0.1);
        let packed = Packed::new(w.view(), None);
        let xs = x.as_slice().expect("standard layout");
        let wt = w.t().as_standard_layout().into_owned();
        let (mut y, mut y2) = (vec![0.0f32; rows * out], Array2::<f32>::zeros((rows, out)));
        let mut y2s = vec![0.0f32; rows * out];
        let (mut ours, mut gemm) = (Vec::new(), Vec::new());
        for _ in 0..repeats {
            let t = Instant::now();
            for _ in 0..10 {
                packed.apply(xs, rows, &mut y, Epilogue::Store);
            }
            ours.push(t.elapsed().as_secs_f64() / 10.0);
            let t = Instant::now();
            for _ in 0..10 {
                ndarray::linalg::general_mat_mul(1.0, &x, &wt, 0.0, &mut y2);
            }
            gemm.push(t.elapsed().as_secs_f64() / 10.0);
        }
        let worst = y
            .iter()
            .zip(y2.iter())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-2, "the two products differ by {worst}");
        let mut gelu = Vec::new();
        for _ in 0..repeats {
            let t = Instant::now();
            for _ in 0..10 {
                packed.apply(xs, rows, &mut y2s, Epilogue::Activate(Activation::Gelu));
            }
            gelu.push(t.elapsed().as_secs_f64() / 10.0);
        }
        let (ours, gemm, gelu) = (median(ours), median(gemm), median(gelu));
        let flop = 2.0 * (rows * inp * out) as f64;
        println!(
            "{rows:>4} x {inp:>3} x {out:>3}  {:>9.1}  {:>7.1}  {:>8.1}  {:>7.1}  {:>6.2}  {:>8.1}",
            ours * 1e6,
            flop / ours / 1e9,
            gemm * 1e6,
            flop / gemm / 1e9,
            gemm / ours,
            (gelu - ours) * 1e6
        );
    }
}
