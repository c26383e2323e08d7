//! Loading: a valid folder loads; every kind of bad folder is refused with a one-line error
//! that names the file; the residual/absolute output logic and the state carry behave as
//! specified.

use std::path::Path;

use policy::synthetic::{SyntheticModel, write_safetensors};
use policy::{LoadError, Method, NativePolicy};
use serde_json::Value;

fn model_dir(method: Method, target: &'static str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    SyntheticModel { method, target, hidden_size: 5, num_layers: 2, seed: 11 }
        .write(dir.path())
        .expect("write model");
    dir
}

fn edit_header(dir: &Path, edit: impl FnOnce(&mut serde_json::Map<String, Value>)) {
    let path = dir.join("model.json");
    let mut value: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    edit(value.as_object_mut().unwrap());
    std::fs::write(path, serde_json::to_vec(&value).unwrap()).unwrap();
}

fn tensors(dir: &Path) -> Vec<(String, Vec<usize>, Vec<f32>)> {
    let data = std::fs::read(dir.join("model.safetensors")).unwrap();
    let file = safetensors::SafeTensors::deserialize(&data).unwrap();
    let mut out: Vec<_> = file
        .tensors()
        .into_iter()
        .map(|(name, view)| {
            let values =
                view.data().chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap()));
            (name, view.shape().to_vec(), values.collect())
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

fn refused(dir: &Path) -> (LoadError, String) {
    let err = NativePolicy::load(dir).expect_err("must be refused");
    let text = err.to_string();
    assert_eq!(text.lines().count(), 1, "one line: {text}");
    (err, text)
}

#[test]
fn a_valid_folder_loads_with_its_header() {
    let dir = model_dir(Method::Ss4ch, "absolute");
    let policy = NativePolicy::load(dir.path()).expect("load");
    let h = policy.header();
    assert_eq!((h.method, h.input_dim, h.output_dim), (Method::Ss4ch, 9, 9));
    assert_eq!((h.hidden_size, h.num_layers, h.period_s, h.horizon_s), (5, 2, 0.02, 0.02));
}

#[test]
fn missing_folder_and_missing_model_json_are_refused() {
    let dir = model_dir(Method::Sm4ch, "absolute");
    let (err, _) = refused(&dir.path().join("nope"));
    assert!(matches!(err, LoadError::NoFolder { .. }));
    std::fs::remove_file(dir.path().join("model.json")).unwrap();
    let (err, text) = refused(dir.path());
    assert!(matches!(err, LoadError::Missing { .. }));
    assert!(text.contains("model.json"), "{text}");
}

#[test]
fn missing_weights_are_refused() {
    let dir = model_dir(Method::Sm4ch, "absolute");
    std::fs::remove_file(dir.path().join("model.safetensors")).unwrap();
    let (err, text) = refused(dir.path());
    assert!(matches!(err, LoadError::Missing { .. }));
    assert!(text.contains("model.safetensors"), "{text}");
}

#[test]
fn a_fifo_or_a_directory_in_place_of_a_model_file_is_refused_without_blocking() {
    for name in ["model.json", "model.safetensors"] {
        let dir = model_dir(Method::Sm4ch, "absolute");
        let path = dir.path().join(name);
        std::fs::remove_file(&path).unwrap();
        let made = std::process::Command::new("mkfifo").arg(&path).status().unwrap();
        assert!(made.success());
        let (err, text) = refused(dir.path()); // a FIFO without a writer: open(2) would block
        assert!(matches!(err, LoadError::NotRegular { what: "a FIFO", .. }), "{text}");
        assert!(text.contains(name), "{text}");
        std::fs::remove_file(&path).unwrap();
        std::fs::create_dir(&path).unwrap();
        let (err, _) = refused(dir.path());
        assert!(matches!(err, LoadError::NotRegular { what: "a directory", .. }));
    }
}

#[test]
fn pickles_zips_and_garbage_are_not_safetensors() {
    let dir = model_dir(Method::Sm4ch, "absolute");
    let weights = dir.path().join("model.safetensors");
    // A pickle (protocol 2, as torch.save(_use_new_zipfile_serialization=False) writes), the
    // zip archive of torch.save, and plain garbage.
    for (bytes, says) in [
        (&b"\x80\x02ctorch._utils\n_rebuild_tensor_v2\nq\x00."[..], "pickle"),
        (&b"PK\x03\x04\x00\x00\x08\x00archive/data.pkl"[..], "zip"),
        (&b"hello, not a tensor file at all"[..], "not a safetensors"),
    ] {
        std::fs::write(&weights, bytes).unwrap();
        let (err, text) = refused(dir.path());
        assert!(matches!(err, LoadError::NotSafetensors { .. }), "{text}");
        assert!(text.contains(says) && text.contains("model.safetensors"), "{text}");
    }
}

#[test]
fn unknown_format_version_and_unknown_keys_are_refused() {
    let dir = model_dir(Method::Sm4ch, "absolute");
    edit_header(dir.path(), |h| {
        h.insert("format_version".into(), 2.into());
        h.insert("new_v2_key".into(), 1.into());
    });
    let (err, text) = refused(dir.path());
    assert!(matches!(err, LoadError::Version { .. }), "version before keys: {text}");
    assert!(text.contains("model.json") && text.contains("format_version 2"), "{text}");

    edit_header(dir.path(), |h| {
        h.insert("format_version".into(), 1.into());
    });
    let (err, text) = refused(dir.path());
    assert!(matches!(err, LoadError::Json { .. }) && text.contains("new_v2_key"), "{text}");

    edit_header(dir.path(), |h| {
        h.remove("new_v2_key");
        h.insert("format".into(), "pickle".into());
    });
    assert!(matches!(refused(dir.path()).0, LoadError::Format { .. }));
}

#[test]
fn dims_that_disagree_with_the_method_are_refused() {
    let dir = model_dir(Method::Sm4ch, "absolute");
    edit_header(dir.path(), |h| {
        h.insert("input_dim".into(), 6.into());
        h.insert("output_dim".into(), 6.into());
    });
    let (err, text) = refused(dir.path());
    assert!(matches!(err, LoadError::Header { .. }) && text.contains("sm-4ch"), "{text}");
}

#[test]
fn weights_of_the_wrong_shape_are_refused() {
    // A 6-dim model's weights under a header that says sm-4ch (9-dim).
    let six = model_dir(Method::SmWoForce, "absolute");
    let dir = model_dir(Method::Sm4ch, "absolute");
    std::fs::copy(six.path().join("model.safetensors"), dir.path().join("model.safetensors"))
        .unwrap();
    let (err, text) = refused(dir.path());
    match err {
        LoadError::Shape { name, expected, found, .. } => {
            assert_eq!(
                (name.as_str(), expected, found),
                ("lstm.weight_ih_l0", vec![20, 9], vec![20, 6])
            );
        }
        other => panic!("expected a shape error, got {other}"),
    }
    assert!(text.contains("model.safetensors"), "{text}");
}

#[test]
fn nan_or_inf_weights_are_refused() {
    for bad in [f32::NAN, f32::INFINITY] {
        let dir = model_dir(Method::Sm4ch, "absolute");
        let mut ts = tensors(dir.path());
        let head = ts.iter_mut().find(|t| t.0 == "head.weight").unwrap();
        head.2[7] = bad;
        write_safetensors(&dir.path().join("model.safetensors"), &ts).unwrap();
        let (err, text) = refused(dir.path());
        assert!(
            matches!(&err, LoadError::NonFinite { name, index: 7, .. } if name == "head.weight"),
            "{text}"
        );
    }
}

#[test]
fn missing_extra_and_f64_tensors_are_refused() {
    let dir = model_dir(Method::Sm4ch, "absolute");
    let full = tensors(dir.path());
    let path = dir.path().join("model.safetensors");

    let fewer: Vec<_> = full.iter().filter(|t| t.0 != "lstm.bias_hh_l1").cloned().collect();
    write_safetensors(&path, &fewer).unwrap();
    assert!(
        matches!(refused(dir.path()).0, LoadError::MissingTensor { name, .. } if name == "lstm.bias_hh_l1")
    );

    let mut more = full.clone();
    more.push(("lstm.weight_ih_l2".into(), vec![1], vec![0.0]));
    write_safetensors(&path, &more).unwrap();
    assert!(
        matches!(refused(dir.path()).0, LoadError::UnexpectedTensor { name, .. } if name == "lstm.weight_ih_l2")
    );

    // The same tensors with head.bias stored as F64.
    let bytes: Vec<Vec<u8>> = full
        .iter()
        .map(|(n, _, v)| {
            if n == "head.bias" {
                v.iter().flat_map(|x| f64::from(*x).to_le_bytes()).collect()
            } else {
                v.iter().flat_map(|x| x.to_le_bytes()).collect()
            }
        })
        .collect();
    let views = full.iter().zip(&bytes).map(|((n, s, _), b)| {
        let dtype =
            if n == "head.bias" { safetensors::Dtype::F64 } else { safetensors::Dtype::F32 };
        (n.clone(), safetensors::tensor::TensorView::new(dtype, s.clone(), b).unwrap())
    });
    std::fs::write(&path, safetensors::serialize(views, None).unwrap()).unwrap();
    assert!(matches!(refused(dir.path()).0, LoadError::Dtype { name, .. } if name == "head.bias"));
}

/// Zeroes the head so the network's normalised output is 0 whatever the state: the command is
/// then the target offset (absolute) or offset + residual base (residual).
fn zero_head(dir: &Path) {
    let mut ts = tensors(dir);
    for t in ts.iter_mut().filter(|t| t.0.starts_with("head.")) {
        t.2.fill(0.0);
    }
    write_safetensors(&dir.join("model.safetensors"), &ts).unwrap();
}

fn target_offset(dir: &Path) -> Vec<f64> {
    let h: Value = serde_json::from_slice(&std::fs::read(dir.join("model.json")).unwrap()).unwrap();
    h["normalization"]["target"]["offset"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

#[test]
fn residual_base_follows_the_method() {
    let slave = [0.1, 0.2, 0.3, 1.0, 2.0, 3.0, 0.01, 0.02, 0.03];
    for (method, sign_tau, dims) in
        [(Method::Sm4ch, -1.0, 9), (Method::Ss4ch, 1.0, 9), (Method::SmWoForce, 1.0, 6)]
    {
        let dir = model_dir(method, "residual");
        zero_head(dir.path());
        let offset = target_offset(dir.path());
        let mut policy = NativePolicy::load(dir.path()).unwrap();
        let cmd = policy.step(&slave);
        for i in 0..9 {
            let expected = if i >= dims {
                0.0 // 6-dim models leave τ at 0
            } else if i >= 6 {
                offset[i] + sign_tau * slave[i]
            } else {
                offset[i] + slave[i]
            };
            assert!(
                (cmd[i] - expected).abs() < 1e-12,
                "{method:?} [{i}]: {} vs {expected}",
                cmd[i]
            );
        }
    }
}

#[test]
fn absolute_target_ignores_the_slave_when_the_head_is_zero() {
    let dir = model_dir(Method::Sm4ch, "absolute");
    zero_head(dir.path());
    let offset = target_offset(dir.path());
    let mut policy = NativePolicy::load(dir.path()).unwrap();
    let cmd = policy.step(&[0.5; 9]);
    for i in 0..9 {
        assert!((cmd[i] - offset[i]).abs() < 1e-12);
    }
}

#[test]
fn state_is_carried_and_reset_restores_the_start() {
    let dir = model_dir(Method::Sm4ch, "absolute");
    let mut policy = NativePolicy::load(dir.path()).unwrap();
    let x = [0.3, -0.2, 0.1, 0.5, 0.0, -0.4, 0.05, 0.0, -0.02];
    let first = policy.step(&x);
    let second = policy.step(&x);
    assert!(first.iter().zip(&second).any(|(a, b)| (a - b).abs() > 1e-6), "state must matter");
    policy.reset();
    assert_eq!(policy.step(&x), first, "after reset the same input gives the first output");
}

#[test]
fn a_non_finite_input_gives_nan_and_leaves_the_state() {
    let dir = model_dir(Method::Sm4ch, "absolute");
    let mut policy = NativePolicy::load(dir.path()).unwrap();
    let mut twin = policy.clone();
    let x = [0.1; 9];
    let mut bad = x;
    bad[4] = f64::NAN;
    assert!(policy.step(&bad).iter().all(|v| v.is_nan()));
    assert_eq!(policy.step(&x), twin.step(&x));
}

/// Gives the folder's model a learned initial state: `"initial_state": "learned"` and
/// tensors `h0`, `c0` [num_layers, hidden_size] with the values `h0(i)`, `c0(i)`.
fn learn_initial_state(dir: &Path, h0: impl Fn(usize) -> f32, c0: impl Fn(usize) -> f32) {
    edit_header(dir, |h| {
        h.insert("initial_state".into(), "learned".into());
    });
    let mut all = tensors(dir);
    all.retain(|(name, _, _)| name != "h0" && name != "c0");
    all.push(("h0".into(), vec![2, 5], (0..10).map(h0).collect()));
    all.push(("c0".into(), vec![2, 5], (0..10).map(c0).collect()));
    write_safetensors(&dir.join("model.safetensors"), &all).unwrap();
}

#[test]
fn a_learned_initial_state_is_where_every_trial_starts() {
    let dir = model_dir(Method::Sm4ch, "absolute");
    let x = [0.3, -0.2, 0.1, 0.5, 0.0, -0.4, 0.05, 0.0, -0.02];
    let cold = NativePolicy::load(dir.path()).unwrap().step(&x);
    // h0 = c0 = 0 written out is the zero state: the same first command, bit for bit.
    learn_initial_state(dir.path(), |_| 0.0, |_| 0.0);
    let mut zeros = NativePolicy::load(dir.path()).unwrap();
    assert!(zeros.header().learned_initial_state);
    assert_eq!(zeros.step(&x), cold);
    learn_initial_state(dir.path(), |i| 0.1 * i as f32 - 0.4, |i| 0.5 - 0.07 * i as f32);
    let mut policy = NativePolicy::load(dir.path()).unwrap();
    let first = policy.step(&x);
    assert!(first.iter().zip(&cold).any(|(a, b)| (a - b).abs() > 1e-6), "h0, c0 must matter");
    policy.step(&x);
    policy.reset();
    assert_eq!(policy.step(&x), first, "reset returns to h0, c0");
}

#[test]
fn a_learned_initial_state_without_its_tensors_or_with_another_name_is_refused() {
    let dir = model_dir(Method::Sm4ch, "absolute");
    edit_header(dir.path(), |h| {
        h.insert("initial_state".into(), "learned".into());
    });
    let (err, text) = refused(dir.path());
    assert!(matches!(err, LoadError::MissingTensor { .. }), "{text}");
    assert!(text.contains("h0"), "{text}");
    edit_header(dir.path(), |h| {
        h.insert("initial_state".into(), "warm".into());
    });
    let (_, text) = refused(dir.path());
    assert!(text.contains("initial_state") && text.contains("warm"), "{text}");
    edit_header(dir.path(), |h| {
        h.remove("initial_state");
    });
    learn_initial_state(dir.path(), |_| 0.0, |_| 0.0);
    edit_header(dir.path(), |h| {
        h.remove("initial_state");
    });
    let (err, text) = refused(dir.path());
    assert!(matches!(err, LoadError::UnexpectedTensor { .. }), "unused h0 is refused: {text}");
}
