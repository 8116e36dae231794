use std::collections::HashMap;

use safetensors::tensor::{serialize, Dtype, TensorView};

use super::*;

struct Spec {
    meta: Vec<(&'static str, String)>,
    tensors: Vec<(String, Vec<usize>, Vec<f32>)>,
}

fn spec() -> Spec {
    // 3 inputs → 2 hidden (tanh) → 2 outputs (clip).
    Spec {
        meta: vec![
            ("format", FORMAT.to_string()),
            ("version", VERSION.to_string()),
            ("activation", "tanh".into()),
            ("output", "clip".into()),
            ("obs_clip", "10.0".into()),
            ("obs_epsilon", "1e-8".into()),
            ("env_id", "HexapodCPG-v0".into()),
        ],
        tensors: vec![
            ("obs_mean".into(), vec![3], vec![1.0, 0.0, -1.0]),
            ("obs_var".into(), vec![3], vec![4.0, 1.0, 0.25]),
            (
                "layer.0.weight".into(),
                vec![2, 3],
                vec![0.5, -0.25, 1.0, 0.0, 2.0, -1.0],
            ),
            ("layer.0.bias".into(), vec![2], vec![0.1, -0.2]),
            (
                "layer.1.weight".into(),
                vec![2, 2],
                vec![3.0, 0.0, -1.0, 0.5],
            ),
            ("layer.1.bias".into(), vec![2], vec![0.0, 0.25]),
        ],
    }
}

fn bytes(s: &Spec) -> Vec<u8> {
    let raw: Vec<(String, Vec<usize>, Vec<u8>)> = s
        .tensors
        .iter()
        .map(|(n, shape, v)| {
            (
                n.clone(),
                shape.clone(),
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            )
        })
        .collect();
    let views: Vec<(String, TensorView<'_>)> = raw
        .iter()
        .map(|(n, shape, b)| {
            (
                n.clone(),
                TensorView::new(Dtype::F32, shape.clone(), b).unwrap(),
            )
        })
        .collect();
    let mut meta: HashMap<String, String> = s
        .meta
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    // The data section does not depend on the metadata: write once to checksum it.
    let first = serialize(views.clone(), Some(meta.clone())).unwrap();
    meta.insert(
        CHECKSUM_KEY.into(),
        data_checksum(data_section(&first).unwrap()),
    );
    let out = serialize(views, Some(meta)).unwrap();
    assert_eq!(data_section(&out), data_section(&first));
    out
}

fn by_hand(obs: [f64; 3]) -> [f64; 2] {
    let mean = [1.0, 0.0, -1.0];
    let var = [4.0_f64, 1.0, 0.25];
    let x: Vec<f64> = (0..3)
        .map(|i| ((obs[i] - mean[i]) / (var[i] + 1e-8).sqrt()).clamp(-10.0, 10.0))
        .collect();
    let h0 = (0.5 * x[0] - 0.25 * x[1] + 1.0 * x[2] + f64::from(0.1_f32)).tanh();
    let h1 = (2.0 * x[1] - x[2] + f64::from(-0.2_f32)).tanh();
    [
        (3.0 * h0).clamp(-1.0, 1.0),
        (-h0 + 0.5 * h1 + 0.25).clamp(-1.0, 1.0),
    ]
}

#[test]
fn forward_pass_matches_the_formula() {
    let mut p = Policy::from_bytes(&bytes(&spec()), "test").unwrap();
    assert_eq!((p.obs_dim(), p.action_dim()), (3, 2));
    assert_eq!(p.metadata("env_id"), Some("HexapodCPG-v0"));
    let mut a = [0.0; 2];
    for obs in [
        [0.0, 0.0, 0.0],
        [1.0, 0.3, -1.2],
        [3.0, -2.0, 0.5],
        [100.0, -100.0, 7.0],
    ] {
        p.act(&obs, &mut a).unwrap();
        let want = by_hand(obs);
        for k in 0..2 {
            assert!((a[k] - want[k]).abs() < 1e-12, "{obs:?}: {a:?} vs {want:?}");
        }
    }
    // An output beyond ±1 is clipped: 3 · tanh(…) for a large first input.
    p.act(&[100.0, 0.0, 100.0], &mut a).unwrap();
    assert_eq!(a[0], 1.0);
}

#[test]
fn tanh_output_and_relu_activation() {
    let mut s = spec();
    s.meta[2].1 = "relu".into();
    s.meta[3].1 = "tanh".into();
    let mut p = Policy::from_bytes(&bytes(&s), "test").unwrap();
    let mut a = [0.0; 2];
    p.act(&[3.0, -2.0, 0.5], &mut a).unwrap();
    let e = 1e-8;
    let x = [
        2.0 / (4.0_f64 + e).sqrt(),
        -2.0 / (1.0 + e).sqrt(),
        1.5 / (0.25_f64 + e).sqrt(),
    ];
    let h0 = (0.5 * x[0] - 0.25 * x[1] + x[2] + f64::from(0.1_f32)).max(0.0);
    let h1 = (2.0 * x[1] - x[2] + f64::from(-0.2_f32)).max(0.0);
    assert!((a[0] - (3.0 * h0).tanh()).abs() < 1e-12);
    assert!((a[1] - (-h0 + 0.5 * h1 + 0.25).tanh()).abs() < 1e-12);
}

fn error_of(s: &Spec) -> String {
    Policy::from_bytes(&bytes(s), "p.safetensors")
        .unwrap_err()
        .to_string()
}

#[test]
fn malformed_files_are_refused_with_the_reason() {
    let mut s = spec();
    s.meta[1].1 = "2".into();
    assert!(error_of(&s).contains("version = \"2\""), "{}", error_of(&s));
    let mut s = spec();
    s.meta.remove(0);
    assert!(error_of(&s).contains("\"format\" is missing"));
    let mut s = spec();
    s.meta[4].1 = "-1".into();
    assert!(error_of(&s).contains("obs_clip"));
    let mut s = spec();
    s.tensors[2].1 = vec![3, 2];
    assert!(error_of(&s).contains("layer.0"), "{}", error_of(&s));
    let mut s = spec();
    s.tensors.retain(|t| t.0 != "obs_var");
    assert!(error_of(&s).contains("obs_var is missing"));
    let mut s = spec();
    s.tensors[3].2[0] = f32::NAN;
    assert!(error_of(&s).contains("layer.0 holds NaN"));
    let good = bytes(&spec());
    let e = Policy::from_bytes(&good[..good.len() - 3], "p").unwrap_err();
    assert!(e.to_string().contains("not a safetensors file"), "{e}");
    assert!(Policy::from_bytes(b"garbage", "p").is_err());
    let e = Policy::load("/nonexistent/p.safetensors").unwrap_err();
    assert!(matches!(e, Error::Io { .. }));
}

#[test]
fn bad_observations_are_refused_and_change_nothing() {
    let mut p = Policy::from_bytes(&bytes(&spec()), "test").unwrap();
    let mut a = [0.5; 2];
    let e = p.act(&[0.0, 1.0], &mut a).unwrap_err();
    assert!(e.to_string().contains("has 2 entries, the policy takes 3"));
    let e = p.act(&[0.0, f64::NAN, 1.0], &mut a).unwrap_err();
    assert!(e.to_string().contains("observation[1]"));
    assert_eq!(a, [0.5; 2]);
    let mut short = [0.0; 1];
    assert!(p.act(&[0.0; 3], &mut short).is_err());
}

#[test]
fn the_checksum_is_zlibs_crc32_and_a_damaged_byte_is_refused() {
    assert_eq!(data_checksum(b"123456789"), "cbf43926");
    assert_eq!(data_checksum(b""), "00000000");
    let good = bytes(&spec());
    let data_start = good.len() - data_section(&good).unwrap().len();
    let mut caught = 0;
    for k in data_start..good.len() {
        let mut bad = good.clone();
        bad[k] ^= 0x10;
        if let Err(e) = Policy::from_bytes(&bad, "p") {
            assert!(e.to_string().contains("the file is damaged"), "{e}");
            caught += 1;
        }
    }
    assert_eq!(
        caught,
        good.len() - data_start,
        "every flipped data byte is caught"
    );
    // A file without a checksum is refused.
    let s = spec();
    let raw: Vec<(String, Vec<usize>, Vec<u8>)> = s
        .tensors
        .iter()
        .map(|(n, shape, v)| {
            let b = v.iter().flat_map(|x| x.to_le_bytes()).collect();
            (n.clone(), shape.clone(), b)
        })
        .collect();
    let views: Vec<(String, TensorView<'_>)> = raw
        .iter()
        .map(|(n, shape, b)| {
            let view = TensorView::new(Dtype::F32, shape.clone(), b).unwrap();
            (n.clone(), view)
        })
        .collect();
    let meta: HashMap<String, String> = s
        .meta
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    let e = Policy::from_bytes(&serialize(views, Some(meta)).unwrap(), "p").unwrap_err();
    assert!(e.to_string().contains("\"data_crc32\" is missing"), "{e}");
}

#[test]
fn non_finite_statistics_and_weights_that_can_overflow_are_refused() {
    let mut s = spec();
    s.tensors[0].2[1] = f32::NAN;
    assert!(
        error_of(&s).contains("obs_mean holds NaN"),
        "{}",
        error_of(&s)
    );
    // Finite weights whose products overflow: 1e10 · 1e300 (obs_clip).
    let mut s = spec();
    s.meta[4].1 = "1e300".into();
    s.tensors[2].2 = vec![1.0e10; 6];
    let e = error_of(&s);
    assert!(e.contains("layer.0 can overflow"), "{e}");
    // After tanh the hidden layer is bounded by 1: large but safe output weights load.
    let mut s = spec();
    s.tensors[4].2 = vec![1.0e30; 4];
    let mut p = Policy::from_bytes(&bytes(&s), "p").unwrap();
    let mut a = [0.0; 2];
    p.act(&[1.0, 2.0, 3.0], &mut a).unwrap();
    assert!(a.iter().all(|v| v.is_finite()));
}
