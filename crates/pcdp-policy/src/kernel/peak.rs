//! The products' ceiling: the fused multiply-add rate of one core, measured beside them
//! (`pcdp bench decide`'s `peak_gflops`).

/// The fused multiply-add rate of the calling thread's core, GFLOP/s: the register block of
/// [`super::Packed::apply`] (twelve accumulators of the widest vectors it uses here: 16 lanes with
/// AVX-512, else 8) without its loads, `iterations` times, the best of five runs. The products'
/// ceiling on this core, measured beside them (the machine's speed varies from minute to minute).
pub fn fma_peak_gflops(iterations: usize) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if let Some(v4) = super::avx512::token() {
        return super::avx512::fma_peak_gflops(v4, iterations);
    }
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let start = std::time::Instant::now();
        let mut acc = [[std::hint::black_box(1.0f32); 8]; 12];
        let (m, a) = (
            std::hint::black_box(0.999f32),
            std::hint::black_box(1e-3f32),
        );
        for _ in 0..iterations {
            for lanes in &mut acc {
                for v in lanes.iter_mut() {
                    *v = v.mul_add(m, a);
                }
            }
        }
        std::hint::black_box(acc);
        best = best.min(start.elapsed().as_secs_f64());
    }
    (iterations * 12 * 8 * 2) as f64 / best.max(1e-9) / 1e9
}
