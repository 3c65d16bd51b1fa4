//! The Q-network: an ONNX file loaded once with tract, checked against the observation spec, and run
//! once per policy step.

use std::path::{Path, PathBuf};

use depthnav_contract::{NUM_ACTIONS, ObservationSpec};
use tract_onnx::prelude::*;
use tract_onnx::tract_hir::infer::Factoid;

/// A loaded, optimised Q-network whose interface matches the observation spec.
pub struct QNetwork {
    plan: Arc<TypedRunnableModel>,
    state: TypedSimpleState,
    input_shape: [usize; 4],
    input_name: String,
    output_name: String,
}

/// Why a model cannot be flown.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file is not there.
    #[error("model {path}: file not found")]
    Missing {
        /// Path tried.
        path: PathBuf,
    },
    /// tract cannot read or optimise the file (not ONNX, truncated, unsupported operator).
    #[error("model {path}: not a usable ONNX model: {reason}")]
    Unreadable {
        /// Path tried.
        path: PathBuf,
        /// tract's explanation, with its causes.
        reason: String,
    },
    /// The network's input or output does not match the observation spec and the action table.
    #[error("model {path}: {what} is {got}, the companion needs {expected}")]
    WrongInterface {
        /// Path tried.
        path: PathBuf,
        /// Which part of the interface differs ("input shape", "output count", …).
        what: &'static str,
        /// What the model has.
        got: String,
        /// What the contract requires.
        expected: String,
    },
    /// Running the network failed or produced the wrong number of values.
    #[error("inference failed: {0}")]
    Inference(String),
}

impl QNetwork {
    /// Loads `path`, checks that it takes `[N or 1, stack, height, width]` float32 and returns
    /// `[1, NUM_ACTIONS]` Q-values, and optimises it for batch 1.
    pub fn load(path: &Path, spec: &ObservationSpec) -> Result<Self, ModelError> {
        if !path.is_file() {
            return Err(ModelError::Missing { path: path.to_owned() });
        }
        let unreadable = |e: TractError| ModelError::Unreadable {
            path: path.to_owned(),
            reason: format!("{e:#}"),
        };
        let wrong = |what, got: String, expected: String| ModelError::WrongInterface {
            path: path.to_owned(),
            what,
            got,
            expected,
        };
        let model = tract_onnx::onnx().model_for_path(path).map_err(unreadable)?;
        if model.inputs.len() != 1 || model.outputs.len() != 1 {
            return Err(wrong(
                "input/output count",
                format!("{}/{}", model.inputs.len(), model.outputs.len()),
                "1/1".into(),
            ));
        }
        let input_shape = spec.input_shape();
        let fact = model.input_fact(0).map_err(unreadable)?;
        check_input_fact(fact, &input_shape).map_err(|got| {
            wrong(
                "input",
                got,
                format!("float32 [N, {}, {}, {}]", input_shape[1], input_shape[2], input_shape[3]),
            )
        })?;
        let input_name = model.node(model.inputs[0].node).name.clone();
        let output_name = model.node(model.outputs[0].node).name.clone();
        let typed = model
            .with_input_fact(0, f32::fact(input_shape).into())
            .and_then(|m| m.into_optimized())
            .map_err(unreadable)?;
        let out_fact = typed.output_fact(0).map_err(unreadable)?;
        let out_shape = out_fact.shape.as_concrete().map(|s| s.to_vec());
        if out_fact.datum_type != f32::datum_type()
            || out_shape.as_deref() != Some(&[1, NUM_ACTIONS][..])
        {
            return Err(wrong(
                "output",
                format!("{:?} {:?}", out_fact.datum_type, out_fact.shape),
                format!("float32 [N, {NUM_ACTIONS}]"),
            ));
        }
        let plan = typed.into_runnable().map_err(unreadable)?;
        let state = plan.spawn().map_err(unreadable)?;
        Ok(Self { plan, state, input_shape, input_name, output_name })
    }

    /// Q-values for one observation (`observation_len` floats, oldest frame first) into `q`.
    pub fn q_values(
        &mut self,
        observation: &[f32],
        q: &mut [f32; NUM_ACTIONS],
    ) -> Result<(), ModelError> {
        let input = Tensor::from_shape(&self.input_shape, observation)
            .map_err(|e| ModelError::Inference(format!("{e:#}")))?;
        let outputs = self
            .state
            .run(tvec!(input.into()))
            .map_err(|e| ModelError::Inference(format!("{e:#}")))?;
        let view =
            outputs[0].try_as_plain_ram().map_err(|e| ModelError::Inference(format!("{e:#}")))?;
        let values = view.as_slice::<f32>().map_err(|e| ModelError::Inference(format!("{e:#}")))?;
        if values.len() != NUM_ACTIONS {
            return Err(ModelError::Inference(format!(
                "{} Q-values, expected {NUM_ACTIONS}",
                values.len()
            )));
        }
        q.copy_from_slice(values);
        Ok(())
    }

    /// Names of the network's input and output nodes, for the start-up log.
    pub fn io_names(&self) -> (&str, &str) {
        (&self.input_name, &self.output_name)
    }

    /// Number of nodes after optimisation, for the start-up log.
    pub fn node_count(&self) -> usize {
        self.plan.model().nodes().len()
    }
}

/// Checks a declared input against `[1, stack, height, width]` float32; the batch may be symbolic.
/// On mismatch returns the declared fact as text.
fn check_input_fact(fact: &InferenceFact, want: &[usize; 4]) -> Result<(), String> {
    let describe = || format!("{fact:?}");
    if fact.datum_type.concretize().is_some_and(|t| t != f32::datum_type()) {
        return Err(describe());
    }
    let dims: Vec<_> = fact.shape.dims().collect();
    if fact.shape.is_open() || dims.len() != 4 {
        return Err(describe());
    }
    for (i, d) in dims.iter().enumerate() {
        let ok = match d.concretize().and_then(|dim| dim.as_i64()) {
            Some(n) => usize::try_from(n).is_ok_and(|n| n == want[i]),
            // An unnamed or symbolic batch is fine; any other dim must be known and equal.
            None => i == 0,
        };
        if !ok {
            return Err(describe());
        }
    }
    Ok(())
}
