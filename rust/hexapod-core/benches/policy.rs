//! Inference time of the default exported network (PPO's actor: 101 → 64 → 64 → 19, tanh).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::collections::HashMap;

use criterion::{criterion_group, criterion_main, Criterion};
use hexapod_core::policy::{data_checksum, Policy, CHECKSUM_KEY, FORMAT, VERSION};
use safetensors::tensor::{serialize, Dtype, TensorView};

fn network(sizes: &[usize]) -> Vec<u8> {
    let mut raw: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    let mut x = 0.1_f32;
    let mut fill = |n: usize| -> Vec<u8> {
        (0..n)
            .flat_map(|_| {
                x = (x * 3.7 + 0.3) % 1.0; // deterministic, spread in [0, 1)
                ((x - 0.5) * 0.4).to_le_bytes()
            })
            .collect()
    };
    let obs = sizes[0];
    raw.push(("obs_mean".into(), vec![obs], fill(obs)));
    raw.push((
        "obs_var".into(),
        vec![obs],
        (0..obs).flat_map(|_| 1.0_f32.to_le_bytes()).collect(),
    ));
    for (i, w) in sizes.windows(2).enumerate() {
        raw.push((
            format!("layer.{i}.weight"),
            vec![w[1], w[0]],
            fill(w[0] * w[1]),
        ));
        raw.push((format!("layer.{i}.bias"), vec![w[1]], fill(w[1])));
    }
    let views: Vec<(String, TensorView<'_>)> = raw
        .iter()
        .map(|(n, s, b)| {
            (
                n.clone(),
                TensorView::new(Dtype::F32, s.clone(), b).unwrap(),
            )
        })
        .collect();
    let mut meta: HashMap<String, String> = [
        ("format", FORMAT),
        ("version", VERSION),
        ("activation", "tanh"),
        ("output", "clip"),
        ("obs_clip", "10"),
        ("obs_epsilon", "1e-8"),
    ]
    .iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    // The file carries the CRC-32 of its data section (the bytes after the 8-byte header
    // length and the header), which does not depend on the metadata.
    let first = serialize(views.clone(), Some(meta.clone())).unwrap();
    let header = u64::from_le_bytes(first[..8].try_into().unwrap()) as usize;
    meta.insert(CHECKSUM_KEY.into(), data_checksum(&first[8 + header..]));
    serialize(views, Some(meta)).unwrap()
}

fn bench(c: &mut Criterion) {
    for (name, sizes) in [
        ("policy_act_101_64_64_19", vec![101, 64, 64, 19]),
        ("policy_act_101_256_256_19", vec![101, 256, 256, 19]),
    ] {
        let mut p = Policy::from_bytes(&network(&sizes), "bench").unwrap();
        let obs: Vec<f64> = (0..sizes[0]).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut a = vec![0.0; sizes[3]];
        c.bench_function(name, |b| {
            b.iter(|| {
                p.act(std::hint::black_box(&obs), &mut a).unwrap();
                std::hint::black_box(&a);
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
