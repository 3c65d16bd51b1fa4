//! depthnav's policy runtime: the D3QN's ONNX file loaded once with tract, checked against the
//! observation spec and the action table, and run one observation at a time.
//!
//! The companion flies [`QNetwork`] and `train eval` measures the same type, so evaluation runs
//! exactly the code that flies.
//!
//! # The interface
//! One input [`INPUT_NAME`], float32 `[N, stack, height, width]` ([`ObservationSpec`], the
//! observation stack oldest frame first, `N` symbolic or 1), and one output [`OUTPUT_NAME`], float32
//! `[N, NUM_ACTIONS]` (Q-values in the order of the contract's action table); `models/README.md`
//! is the model card. A file that differs is refused at load with [`ModelError`], naming the file,
//! the part that differs, what the file has and what is expected:
//! 1. the graph's declared inputs and outputs (count, name, element type, dims) are read from the
//!    protobuf before tract infers anything, so a model for another camera or action table is named
//!    as such;
//! 2. tract optimises the graph for batch 1, and the output it computes must then be float32
//!    `[1, NUM_ACTIONS]`, so a graph whose declared output is wrong is refused too.
#![warn(missing_docs)]

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use depthnav_contract::{NUM_ACTIONS, ObservationSpec};
use tract_onnx::pb;
use tract_onnx::prelude::*;

/// Name of the graph's input.
pub const INPUT_NAME: &str = "depth";
/// Name of the graph's output.
pub const OUTPUT_NAME: &str = "q";

/// Why a model cannot be loaded or run.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file is not there.
    #[error("cannot read model {path}: file not found")]
    Missing {
        /// Path tried.
        path: PathBuf,
    },
    /// The file is there but cannot be read.
    #[error("cannot read model {path}: {source}")]
    Io {
        /// Path tried.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// tract cannot parse or optimise the file: not ONNX, truncated, an unsupported operator.
    #[error("model {path} is not a loadable ONNX model: {reason}")]
    Unreadable {
        /// Path tried.
        path: PathBuf,
        /// tract's explanation, with its causes.
        reason: String,
    },
    /// The network's input or output is not the one of the observation spec and the action table.
    #[error("model {path}: {what} is {got}, expected {expected} (the interface the policy needs)")]
    WrongInterface {
        /// Path tried.
        path: PathBuf,
        /// Which part differs: "graph", "input count", "input name", "input", and the same for
        /// "output".
        what: &'static str,
        /// What the model has.
        got: String,
        /// What the interface requires.
        expected: String,
    },
    /// The observation passed is not one observation of the spec.
    #[error("an observation of {got} floats, expected {expected}")]
    ObservationLength {
        /// Floats passed.
        got: usize,
        /// Floats per observation ([`ObservationSpec::observation_len`]).
        expected: usize,
    },
    /// Running the network failed or produced the wrong number of values.
    #[error("inference failed: {0}")]
    Inference(String),
}

/// A loaded Q-network, optimised for batch 1, whose interface matches the observation spec.
#[derive(Debug)]
pub struct QNetwork {
    plan: Arc<TypedRunnableModel>,
    /// Reused by every [`QNetwork::q_values`] call.
    state: TypedSimpleState,
    spec: ObservationSpec,
}

impl QNetwork {
    /// Loads the model at `path` for observations of `spec`, checks its interface and optimises it.
    pub fn load(path: &Path, spec: &ObservationSpec) -> Result<Self, ModelError> {
        let bytes = std::fs::read(path).map_err(|source| match source.kind() {
            std::io::ErrorKind::NotFound => ModelError::Missing { path: path.into() },
            _ => ModelError::Io { path: path.into(), source },
        })?;
        Self::from_bytes(&bytes, spec, path)
    }

    /// Loads a model from its bytes; `path` names it in errors and locates external data.
    pub fn from_bytes(
        bytes: &[u8],
        spec: &ObservationSpec,
        path: &Path,
    ) -> Result<Self, ModelError> {
        let unreadable =
            |e: TractError| ModelError::Unreadable { path: path.into(), reason: format!("{e:#}") };
        let framework = onnx();
        let proto = framework.proto_model_for_read(&mut &bytes[..]).map_err(unreadable)?;
        check_declared_io(&proto, spec).map_err(|(what, got, expected)| {
            ModelError::WrongInterface { path: path.into(), what, got, expected }
        })?;
        // tract-onnx 0.23 panics on a graph output that nothing produces (it indexes its outlet
        // table with the name; found by the onnx_model fuzz target): refused here, before tract.
        if let Some(name) = proto.graph.as_ref().and_then(unproduced_output) {
            return Err(ModelError::Unreadable {
                path: path.into(),
                reason: format!(
                    "graph output \"{name}\" is produced by no node, input or initializer"
                ),
            });
        }
        // tract-onnx 0.23 panics on other malformed graphs too, while parsing or while inferring
        // shapes (a Flatten axis past its input's rank, found by the fuzz target): a broken file
        // is an error, never a crash. (Under libFuzzer the target restores the default panic hook
        // so that this catch works there too: fuzz/fuzz_targets/onnx_model.rs.)
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            Self::build(&framework, &proto, spec, path)
        }))
        .unwrap_or_else(|_| {
            Err(ModelError::Unreadable {
                path: path.into(),
                reason: "the ONNX graph is malformed (tract gave up on it)".into(),
            })
        })
    }

    /// The checked, optimised network of a model whose declared interface is right.
    fn build(
        framework: &tract_onnx::Onnx,
        proto: &pb::ModelProto,
        spec: &ObservationSpec,
        path: &Path,
    ) -> Result<Self, ModelError> {
        let unreadable =
            |e: TractError| ModelError::Unreadable { path: path.into(), reason: format!("{e:#}") };
        let model_dir = path.parent().and_then(Path::to_str);
        let parsed = framework.parse(proto, model_dir).map_err(unreadable)?;
        if !parsed.unresolved_inputs.is_empty() {
            return Err(ModelError::Unreadable {
                path: path.into(),
                reason: format!("unresolved inputs {:?}", parsed.unresolved_inputs),
            });
        }
        let typed = parsed
            .model
            .with_input_fact(0, f32::fact(spec.input_shape()).into())
            .and_then(|m| m.into_optimized())
            .map_err(unreadable)?;
        let out = typed.output_fact(0).map_err(unreadable)?;
        if out.datum_type != f32::datum_type()
            || out.shape.as_concrete() != Some(&[1, NUM_ACTIONS][..])
        {
            return Err(ModelError::WrongInterface {
                path: path.into(),
                what: "output",
                got: format!("{:?} {:?} at batch 1", out.datum_type, out.shape),
                expected: format!("F32 [1, {NUM_ACTIONS}] at batch 1"),
            });
        }
        let plan = typed.into_runnable().map_err(unreadable)?;
        let state = plan.spawn().map_err(unreadable)?;
        Ok(Self { plan, state, spec: *spec })
    }

    /// The observation spec the model was checked against.
    pub fn spec(&self) -> &ObservationSpec {
        &self.spec
    }

    /// The Q-values of one observation ([`ObservationSpec::observation_len`] floats, oldest frame
    /// first), in the order of the contract's action table.
    pub fn q_values(&mut self, observation: &[f32]) -> Result<[f32; NUM_ACTIONS], ModelError> {
        let expected = self.spec.observation_len();
        if observation.len() != expected {
            return Err(ModelError::ObservationLength { got: observation.len(), expected });
        }
        let failed = |e: TractError| ModelError::Inference(format!("{e:#}"));
        let input = Tensor::from_shape(&self.spec.input_shape(), observation).map_err(failed)?;
        let outputs = self.state.run(tvec!(input.into())).map_err(failed)?;
        let values =
            outputs[0].try_as_plain_ram().and_then(|v| v.as_slice::<f32>()).map_err(failed)?;
        values.try_into().map_err(|_| {
            ModelError::Inference(format!("{} Q-values, expected {NUM_ACTIONS}", values.len()))
        })
    }

    /// Names of the network's input and output (checked at load), for the start-up log.
    pub fn io_names(&self) -> (&'static str, &'static str) {
        (INPUT_NAME, OUTPUT_NAME)
    }

    /// Number of nodes after optimisation, for the start-up log.
    pub fn node_count(&self) -> usize {
        self.plan.model().nodes().len()
    }
}

/// A declared tensor: its ONNX element type and dims (`None`: symbolic or unknown).
type Declared = (i32, Vec<Option<i64>>);

/// Which part of the interface differs, what the file has, and what is expected.
type Difference = (&'static str, String, String);

/// A declared graph input or output: its name, and its tensor type unless it declares none.
fn declared(info: &pb::ValueInfoProto) -> (&str, Option<Declared>) {
    use pb::tensor_shape_proto::dimension::Value;
    let tensor = match info.r#type.as_ref().and_then(|t| t.value.as_ref()) {
        Some(pb::type_proto::Value::TensorType(t)) => t.shape.as_ref().map(|s| (t.elem_type, s)),
        _ => None,
    };
    let dims = tensor.map(|(elem, shape)| {
        let dims = shape.dim.iter().map(|d| match d.value {
            Some(Value::DimValue(n)) => Some(n),
            _ => None,
        });
        (elem, dims.collect())
    });
    (&info.name, dims)
}

/// `F32 [N, 4, 24, 32]`: `N` for a symbolic dim.
fn describe(elem: i32, dims: &[Option<i64>]) -> String {
    use pb::tensor_proto::DataType;
    let elem = match DataType::try_from(elem) {
        Ok(DataType::Float) => "F32".to_owned(),
        Ok(other) => other.as_str_name().to_owned(),
        Err(_) => format!("ONNX type {elem}"),
    };
    let dims: Vec<String> = dims.iter().map(|d| d.map_or("N".into(), |n| n.to_string())).collect();
    format!("{elem} [{}]", dims.join(", "))
}

/// Checks one declared input or output against `name` float32 `[N or 1, want…]`; on a difference
/// returns which part, what it is and what is expected.
fn check_value(
    kind: [&'static str; 3],
    values: &[&pb::ValueInfoProto],
    name: &str,
    want: &[usize],
) -> Result<(), Difference> {
    let [count, named, shape] = kind;
    if values.len() != 1 {
        return Err((count, values.len().to_string(), "1".into()));
    }
    let (got_name, dims) = declared(values[0]);
    if got_name != name {
        return Err((named, format!("{got_name:?}"), format!("{name:?}")));
    }
    let float = pb::tensor_proto::DataType::Float as i32;
    let mut expected: Vec<_> = want.iter().map(|&d| Some(d as i64)).collect();
    expected.insert(0, None);
    let ok = dims.as_ref().is_some_and(|(elem, d)| {
        *elem == float
            && d.len() == expected.len()
            && matches!(d[0], None | Some(1))
            && d[1..] == expected[1..]
    });
    if ok {
        return Ok(());
    }
    let got = dims.map_or("without a tensor shape".into(), |(elem, d)| describe(elem, &d));
    Err((shape, got, describe(float, &expected)))
}

/// Checks the graph's declared input and output against the interface (initialisers listed as
/// inputs, as older exporters do, are not inputs).
/// The first output of `graph` (or of a subgraph in its nodes' attributes) that is none of its
/// graph's inputs, initializers or node outputs.
fn unproduced_output(graph: &pb::GraphProto) -> Option<String> {
    let mut produced: HashSet<&str> = graph.input.iter().map(|i| i.name.as_str()).collect();
    produced.extend(graph.initializer.iter().map(|t| t.name.as_str()));
    produced.extend(graph.node.iter().flat_map(|n| n.output.iter().map(String::as_str)));
    if let Some(output) = graph.output.iter().find(|o| !produced.contains(o.name.as_str())) {
        return Some(output.name.clone());
    }
    let subgraphs =
        graph.node.iter().flat_map(|n| &n.attribute).flat_map(|a| a.g.iter().chain(&a.graphs));
    subgraphs.into_iter().find_map(unproduced_output)
}

fn check_declared_io(proto: &pb::ModelProto, spec: &ObservationSpec) -> Result<(), Difference> {
    let Some(graph) = proto.graph.as_ref() else {
        return Err(("graph", "absent".into(), "one graph".into()));
    };
    let init: Vec<&str> = graph.initializer.iter().map(|t| t.name.as_str()).collect();
    let inputs: Vec<_> = graph.input.iter().filter(|i| !init.contains(&i.name.as_str())).collect();
    let outputs: Vec<_> = graph.output.iter().collect();
    check_value(
        ["input count", "input name", "input"],
        &inputs,
        INPUT_NAME,
        &[spec.stack, spec.height, spec.width],
    )?;
    check_value(["output count", "output name", "output"], &outputs, OUTPUT_NAME, &[NUM_ACTIONS])
}
