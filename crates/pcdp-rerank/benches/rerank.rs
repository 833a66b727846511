//! Criterion benchmarks of joint candidate selection on synthetic lattice walks.

#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pcdp_rerank::bench_support::synthetic_instance;
use pcdp_rerank::{AnytimeConfig, OverlapTable, Weights, anytime, branch_and_bound, exhaustive};

fn bench(c: &mut Criterion) {
    let w = Weights::default();

    let four = synthetic_instance(4, 8, 1);
    c.bench_function("exhaustive_4x8_with_table", |b| {
        b.iter(|| {
            let t = OverlapTable::new(black_box(&four.candidates), &w).unwrap();
            exhaustive(&t).unwrap()
        })
    });
    let four_table = OverlapTable::new(&four.candidates, &w).unwrap();
    c.bench_function("exhaustive_4x8_scan_only", |b| {
        b.iter(|| exhaustive(black_box(&four_table)).unwrap())
    });
    c.bench_function("overlap_table_4x8", |b| {
        b.iter(|| OverlapTable::new(black_box(&four.candidates), &w).unwrap())
    });
    c.bench_function("branch_and_bound_4x8_with_table", |b| {
        b.iter(|| {
            let t = OverlapTable::new(black_box(&four.candidates), &w).unwrap();
            branch_and_bound(&t)
        })
    });

    let eight = synthetic_instance(8, 8, 1);
    c.bench_function("branch_and_bound_8x8_with_table", |b| {
        b.iter(|| {
            let t = OverlapTable::new(black_box(&eight.candidates), &w).unwrap();
            branch_and_bound(&t)
        })
    });

    let sixteen = synthetic_instance(16, 8, 1);
    let cfg = AnytimeConfig::default();
    c.bench_function("anytime_16x8_with_table", |b| {
        b.iter(|| {
            let t = OverlapTable::new(black_box(&sixteen.candidates), &w).unwrap();
            anytime(&t, &cfg, None)
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
