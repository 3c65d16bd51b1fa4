//! `train export`: checkpoints → one ONNX file, as one network, an ensemble (Q-values averaged) or
//! the networks' weight mean, and optionally the golden file (random inputs and the trainer's
//! Q-values for them) that the ONNX parity tests compare against.

use std::path::{Path, PathBuf};

use depthnav_contract::NUM_ACTIONS;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::Config;
use crate::net::{QNet, observations_tensor};
use crate::{AnyError, checkpoint, onnx};

/// Writes `output` from `checkpoints` (their online networks) and fresh networks seeded
/// `random_init`; `average` writes their weight mean as one network; `golden` also writes the
/// golden JSON.
pub fn export(
    checkpoints: &[PathBuf],
    random_init: &[u64],
    output: &Path,
    average: bool,
    golden: Option<PathBuf>,
) -> Result<(), AnyError> {
    let device = burn::tensor::Device::flex();
    let mut members = Vec::new();
    for dir in checkpoints {
        let (config, state) = checkpoint::load_meta(dir)?;
        println!(
            "checkpoint {} at step {} ({} updates)",
            dir.display(),
            state.global_step,
            state.updates
        );
        let net = checkpoint::load_net(dir, "online", &config, &device)?;
        members.push((config.net_shape(), net));
    }
    for &seed in random_init {
        let shape = Config::default().net_shape();
        device.seed(seed);
        members.push((shape, QNet::new(&shape, &device)));
    }
    let Some(&(shape, _)) = members.first() else {
        return Err("give CHECKPOINT directories or --random-init SEED[,SEED…]".into());
    };
    if let Some((other, _)) = members.iter().find(|(s, _)| *s != shape) {
        return Err(format!("an ensemble needs one architecture: {shape:?} and {other:?}").into());
    }
    if average {
        let averaged = QNet::mean_of(members.iter().map(|(_, net)| net)).expect("members");
        println!("averaged the weights of {} checkpoints into one network", members.len());
        members = vec![(shape, averaged)];
    }
    let weights: Vec<_> = members.iter().map(|(_, net)| net.weights(&shape)).collect();
    onnx::export(&weights, output).map_err(|e| format!("writing {}: {e}", output.display()))?;
    println!(
        "wrote {} ({} network{}; input depth [N,{},{},{}], output q [N,{NUM_ACTIONS}])",
        output.display(),
        members.len(),
        if members.len() == 1 { "" } else { "s, Q averaged" },
        shape.in_channels,
        shape.height,
        shape.width
    );
    if let Some(golden) = golden {
        let n = 4;
        let mut rng = ChaCha8Rng::seed_from_u64(0x601d);
        let input: Vec<f32> = (0..n * shape.input_len()).map(|_| rng.random::<f32>()).collect();
        // The members' mean, as the ensemble's Mean node computes it.
        let mut q = vec![0.0f32; n * NUM_ACTIONS];
        for (_, net) in &members {
            let member = net.forward(observations_tensor(&input, n, &shape, &device));
            let member = member.into_data().try_to_vec::<f32>().map_err(|e| format!("{e:?}"))?;
            for (sum, x) in q.iter_mut().zip(member) {
                *sum += x / members.len() as f32;
            }
        }
        let json = serde_json::json!({
            "input_shape": [n, shape.in_channels, shape.height, shape.width],
            "input": input,
            "q_shape": [n, NUM_ACTIONS],
            "q": q,
        });
        std::fs::write(&golden, json.to_string())
            .map_err(|e| format!("writing {}: {e}", golden.display()))?;
        println!("wrote {}", golden.display());
    }
    Ok(())
}
