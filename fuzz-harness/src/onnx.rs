//! ONNX model loading, as the companion and `train eval` load the policy: the file's bytes
//! through [`QNetwork::from_bytes`] against the observation spec.

use std::path::Path;

use depthnav_contract::{NUM_ACTIONS, ObservationSpec};
use depthnav_policy::{ModelError, QNetwork};

/// Checks: the bytes give a [`ModelError`] that names the file, or a network that answers one
/// observation with [`NUM_ACTIONS`] Q-values (or an inference error), never a panic.
pub fn onnx_model(data: &[u8]) {
    let spec = ObservationSpec::DEFAULT;
    // In a folder that does not exist: tract reads external data only from inside the model's
    // folder, so a fuzzed `location` finds no file, whatever the working directory holds.
    let path = Path::new("/nonexistent-depthnav-fuzz/fuzz.onnx");
    let mut net = match QNetwork::from_bytes(data, &spec, path) {
        Ok(net) => net,
        Err(e) => {
            assert!(
                matches!(e, ModelError::Unreadable { .. } | ModelError::WrongInterface { .. }),
                "{e:?}"
            );
            assert!(e.to_string().contains("fuzz.onnx"), "an error without the file: {e}");
            return;
        }
    };
    assert!(net.node_count() > 0);
    let observation = vec![0.5; spec.observation_len()];
    match net.q_values(&observation) {
        Ok(q) => assert_eq!(q.len(), NUM_ACTIONS),
        Err(e) => assert!(matches!(e, ModelError::Inference(_)), "{e:?}"),
    }
}
