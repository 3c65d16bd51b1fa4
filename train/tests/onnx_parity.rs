//! The exported ONNX graph computes the trainer's Q-values: through the companion's runtime
//! ([`depthnav_policy::QNetwork`], one observation at a time) it equals burn's to 1e-4 on random
//! inputs, and a network for another camera is refused. The runtime's own refusals are tested in
//! `policy/tests/model.rs`.

use std::path::PathBuf;

use burn::tensor::Device;
use depthnav_contract::{NUM_ACTIONS, ObservationSpec};
use depthnav_policy::{ModelError, QNetwork};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use train::net::{NetShape, QNet, observations_tensor};
use train::onnx::{export, onnx_bytes};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("train-onnx-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Q-values `[n, 10]`, row-major, for `obs` holding `n` observations back to back.
fn q_values(policy: &mut QNetwork, obs: &[f32]) -> Vec<f32> {
    let per = policy.spec().observation_len();
    obs.chunks_exact(per).flat_map(|o| policy.q_values(o).unwrap()).collect()
}

fn shape() -> NetShape {
    NetShape::for_spec(&ObservationSpec::DEFAULT, [16, 32, 32], 256)
}

#[test]
fn tract_matches_the_trainer_on_random_inputs() {
    let device = Device::flex();
    device.seed(11);
    let shape = shape();
    let net = QNet::new(&shape, &device);
    let dir = temp_dir("parity");
    let path = dir.join("d3qn.onnx");
    export(&[net.weights(&shape)], &path).unwrap();
    let mut policy = QNetwork::load(&path, &ObservationSpec::DEFAULT).unwrap();

    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for n in [1usize, 3, 8] {
        let obs: Vec<f32> = (0..n * shape.input_len()).map(|_| rng.random::<f32>()).collect();
        let expected = net
            .forward(observations_tensor(&obs, n, &shape, &device))
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let got = q_values(&mut policy, &obs);
        assert_eq!(got.len(), n * NUM_ACTIONS);
        let worst = got.iter().zip(&expected).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(worst < 1e-4, "batch {n}: largest difference {worst}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_ensemble_computes_the_mean_of_its_members_q_values() {
    let device = Device::flex();
    let shape = shape();
    let members: Vec<QNet> = (0..3)
        .map(|seed| {
            device.seed(20 + seed);
            QNet::new(&shape, &device)
        })
        .collect();
    let dir = temp_dir("ensemble");
    let path = dir.join("ensemble.onnx");
    export(&members.iter().map(|m| m.weights(&shape)).collect::<Vec<_>>(), &path).unwrap();
    let mut policy = QNetwork::load(&path, &ObservationSpec::DEFAULT).unwrap();

    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let n = 4;
    let obs: Vec<f32> = (0..n * shape.input_len()).map(|_| rng.random::<f32>()).collect();
    let q_of = |net: &QNet| {
        net.forward(observations_tensor(&obs, n, &shape, &device))
            .into_data()
            .try_to_vec::<f32>()
            .unwrap()
    };
    let each: Vec<Vec<f32>> = members.iter().map(q_of).collect();
    let got = q_values(&mut policy, &obs);
    for (i, g) in got.iter().enumerate() {
        let mean = each.iter().map(|q| q[i]).sum::<f32>() / 3.0;
        assert!((g - mean).abs() < 1e-4, "entry {i}: {g} against the mean {mean}");
    }
    // And it is not just one member's answer.
    let apart = each.iter().map(|q| (q[0] - got[0]).abs()).fold(f32::INFINITY, f32::min);
    assert!(apart > 1e-5, "the mean equals a member: {apart}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn trained_weights_survive_the_fold_of_the_dueling_head() {
    // A network far from its initialisation: scale the advantage stream so the mean matters.
    let device = Device::flex();
    device.seed(3);
    let shape = shape();
    let net = QNet::new(&shape, &device);
    let mut w = net.weights(&shape);
    for v in &mut w.advantage.bias {
        *v += 5.0;
    }
    let folded = w.folded_q_head();
    // Q for hidden activations h = e_i (unit vectors) and h = 0, computed the long way.
    let n = NUM_ACTIONS;
    let long = |h: &[f32]| -> Vec<f32> {
        let v: f32 =
            w.value.bias[0] + h.iter().enumerate().map(|(i, x)| x * w.value.weight[i]).sum::<f32>();
        let a: Vec<f32> = (0..n)
            .map(|j| {
                w.advantage.bias[j]
                    + h.iter()
                        .enumerate()
                        .map(|(i, x)| x * w.advantage.weight[i * n + j])
                        .sum::<f32>()
            })
            .collect();
        let mean = a.iter().sum::<f32>() / n as f32;
        a.iter().map(|x| v + x - mean).collect()
    };
    let mut h = vec![0.0; shape.hidden];
    for i in [0, 7, shape.hidden - 1] {
        h.iter_mut().for_each(|x| *x = 0.0);
        h[i] = 1.5;
        let want = long(&h);
        for (j, want_j) in want.iter().enumerate() {
            let got = folded.bias[j] + 1.5 * folded.weight[i * n + j];
            assert!((got - want_j).abs() < 1e-5);
        }
    }
}

#[test]
fn a_network_for_another_camera_is_refused() {
    let device = Device::flex();
    let spec = ObservationSpec::DEFAULT;
    let dir = temp_dir("camera");
    let good = onnx_bytes(&QNet::new(&shape(), &device).weights(&shape()));
    QNetwork::from_bytes(&good, &spec, &dir.join("good.onnx")).unwrap();

    // A network for 48×64 frames is not this policy.
    let big = NetShape { height: 48, width: 64, ..shape() };
    let wrong = dir.join("wrong.onnx");
    export(&[QNet::new(&big, &device).weights(&big)], &wrong).unwrap();
    let err = QNetwork::load(&wrong, &spec).unwrap_err();
    assert!(matches!(err, ModelError::WrongInterface { what: "input", .. }), "{err}");
    assert!(err.to_string().contains("expected F32 [N, 4, 24, 32]"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
