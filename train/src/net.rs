//! The dueling Q-network: three convolutions over the depth stack, one hidden layer, and value and
//! advantage heads combined as `Q = V + A − mean(A)`.
//!
//! The same weights leave the trainer as plain arrays ([`NetWeights`]) for the ONNX export, where the
//! dueling combination, being linear in the hidden layer, is folded into one output layer.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Linear, LinearConfig, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};
use depthnav_contract::{NUM_ACTIONS, ObservationSpec};
use serde::{Deserialize, Serialize};

/// Shape of the network, part of the training config and of every checkpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct NetShape {
    /// Input frames (the observation stack), 4.
    pub in_channels: usize,
    /// Input height, pixels (24).
    pub height: usize,
    /// Input width, pixels (32).
    pub width: usize,
    /// Output channels of the three convolutions.
    pub conv_channels: [usize; 3],
    /// Width of the hidden fully connected layer.
    pub hidden: usize,
}

/// One convolution: kernel, stride and padding (square, same on every side).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvGeometry {
    /// Kernel size, pixels.
    pub kernel: usize,
    /// Stride, pixels.
    pub stride: usize,
    /// Zero padding on each side, pixels.
    pub padding: usize,
}

/// The three convolutions' geometry: 5×5/2, 3×3/2, 3×3/1, padded to keep sizes halving exactly.
pub const CONVS: [ConvGeometry; 3] = [
    ConvGeometry { kernel: 5, stride: 2, padding: 2 },
    ConvGeometry { kernel: 3, stride: 2, padding: 1 },
    ConvGeometry { kernel: 3, stride: 1, padding: 1 },
];

impl NetShape {
    /// A network for `spec`'s observations with the given widths.
    pub fn for_spec(spec: &ObservationSpec, conv_channels: [usize; 3], hidden: usize) -> Self {
        Self {
            in_channels: spec.stack,
            height: spec.height,
            width: spec.width,
            conv_channels,
            hidden,
        }
    }

    /// Height and width after each convolution.
    pub fn conv_output_sizes(&self) -> [[usize; 2]; 3] {
        let mut size = [self.height, self.width];
        let mut out = [[0; 2]; 3];
        for (o, g) in out.iter_mut().zip(CONVS) {
            size = size.map(|s| (s + 2 * g.padding - g.kernel) / g.stride + 1);
            *o = size;
        }
        out
    }

    /// Floats entering the hidden layer (flattened last feature map).
    pub fn flat_features(&self) -> usize {
        let [h, w] = self.conv_output_sizes()[2];
        self.conv_channels[2] * h * w
    }

    /// Floats in one input `[stack, height, width]`.
    pub fn input_len(&self) -> usize {
        self.in_channels * self.height * self.width
    }

    /// Multiply-accumulates of one forward pass for one observation (the cost lever).
    pub fn macs(&self) -> usize {
        let sizes = self.conv_output_sizes();
        let mut c_in = self.in_channels;
        let mut macs = 0;
        for ((g, [h, w]), &c_out) in CONVS.iter().zip(sizes).zip(&self.conv_channels) {
            macs += c_out * h * w * c_in * g.kernel * g.kernel;
            c_in = c_out;
        }
        macs + self.flat_features() * self.hidden + self.hidden * (NUM_ACTIONS + 1)
    }
}

/// The online or target network.
#[derive(Module, Debug)]
pub struct QNet {
    conv1: Conv2d,
    conv2: Conv2d,
    conv3: Conv2d,
    hidden: Linear,
    value: Linear,
    advantage: Linear,
}

impl QNet {
    /// A freshly initialised network on `device` (seed the device first for reproducible weights).
    pub fn new(shape: &NetShape, device: &Device) -> Self {
        let conv = |c_in: usize, c_out: usize, g: ConvGeometry| {
            let p = g.padding;
            Conv2dConfig::new([c_in, c_out], [g.kernel, g.kernel])
                .with_stride([g.stride, g.stride])
                .with_padding(PaddingConfig2d::Explicit(p, p, p, p))
                .init(device)
        };
        let [c1, c2, c3] = shape.conv_channels;
        Self {
            conv1: conv(shape.in_channels, c1, CONVS[0]),
            conv2: conv(c1, c2, CONVS[1]),
            conv3: conv(c2, c3, CONVS[2]),
            hidden: LinearConfig::new(shape.flat_features(), shape.hidden).init(device),
            value: LinearConfig::new(shape.hidden, 1).init(device),
            advantage: LinearConfig::new(shape.hidden, NUM_ACTIONS).init(device),
        }
    }

    /// Q-values `[N, 10]` for observations `[N, stack, height, width]`.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let x = relu(self.conv1.forward(x));
        let x = relu(self.conv2.forward(x));
        let x = relu(self.conv3.forward(x));
        let x = x.flatten::<2>(1, 3);
        let h = relu(self.hidden.forward(x));
        let value = self.value.forward(h.clone());
        let advantage = self.advantage.forward(h);
        let mean_advantage = advantage.clone().mean_dim(1);
        value + advantage - mean_advantage
    }

    /// Polyak averaging, parameter by parameter: `tau · source + (1 − tau) · self` (the soft target
    /// update; `tau = 1` is a copy of `source`).
    pub fn blended_toward(self, source: &QNet, tau: f32) -> QNet {
        /// Every float parameter's values, in visiting order.
        struct Collect(Vec<TensorData>);
        impl ModuleVisitor for Collect {
            fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
                self.0.push(param.val().into_data());
            }
        }
        /// Blends each parameter with the source's in the same position (same type, same order).
        struct Blend {
            tau: f32,
            source: std::vec::IntoIter<TensorData>,
        }
        impl ModuleMapper for Blend {
            fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
                let source =
                    self.source.next().expect("networks of one type have the same parameters");
                let tau = self.tau;
                param.map(|t| {
                    let source = Tensor::<D>::from_data(source, &t.device());
                    t.mul_scalar(1.0 - tau) + source.mul_scalar(tau)
                })
            }
        }
        let mut values = Collect(Vec::new());
        source.visit(&mut values);
        self.map(&mut Blend { tau, source: values.0.into_iter() })
    }

    /// The parameter-by-parameter mean of networks of one shape (stochastic weight averaging,
    /// Izmailov et al. 2018); `None` for no networks. A running mean: after the k-th network the
    /// mean moves 1/k of the way toward it (a Polyak step with τ = 1/k), so all weigh the same.
    pub fn mean_of<'a>(nets: impl IntoIterator<Item = &'a QNet>) -> Option<QNet> {
        let mut nets = nets.into_iter();
        let mut mean = nets.next()?.clone();
        for (k, net) in nets.enumerate() {
            mean = mean.blended_toward(net, 1.0 / (k + 2) as f32);
        }
        Some(mean)
    }

    /// The weights as plain arrays, in ONNX layouts.
    pub fn weights(&self, shape: &NetShape) -> NetWeights {
        let flat = |t: Tensor<1>| t.into_data().try_to_vec::<f32>().expect("f32 parameters");
        let conv = |c: &Conv2d| ConvWeights {
            weight: c.weight.val().into_data().try_to_vec::<f32>().expect("f32 parameters"),
            bias: c.bias.as_ref().map(|b| flat(b.val())).expect("convolutions have a bias"),
        };
        let linear = |l: &Linear| DenseWeights {
            weight: l.weight.val().into_data().try_to_vec::<f32>().expect("f32 parameters"),
            bias: l.bias.as_ref().map(|b| flat(b.val())).expect("linear layers have a bias"),
        };
        NetWeights {
            shape: *shape,
            convs: [conv(&self.conv1), conv(&self.conv2), conv(&self.conv3)],
            hidden: linear(&self.hidden),
            value: linear(&self.value),
            advantage: linear(&self.advantage),
        }
    }
}

/// A convolution's parameters: weight `[c_out, c_in, k, k]` and bias `[c_out]`, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvWeights {
    /// `[c_out, c_in, k, k]`, row-major.
    pub weight: Vec<f32>,
    /// `[c_out]`.
    pub bias: Vec<f32>,
}

/// A dense layer's parameters: weight `[d_in, d_out]` (so `y = x W + b`) and bias `[d_out]`.
#[derive(Debug, Clone, PartialEq)]
pub struct DenseWeights {
    /// `[d_in, d_out]`, row-major.
    pub weight: Vec<f32>,
    /// `[d_out]`.
    pub bias: Vec<f32>,
}

/// Every parameter of a [`QNet`], detached from any device.
#[derive(Debug, Clone, PartialEq)]
pub struct NetWeights {
    /// The architecture the arrays belong to.
    pub shape: NetShape,
    /// The three convolutions.
    pub convs: [ConvWeights; 3],
    /// Flattened features → hidden.
    pub hidden: DenseWeights,
    /// Hidden → V (1 output).
    pub value: DenseWeights,
    /// Hidden → A (10 outputs).
    pub advantage: DenseWeights,
}

impl NetWeights {
    /// The dueling head folded into one dense layer `hidden → Q`:
    /// `Q = h·Wv·1ᵀ + bv + h·Wa + ba − mean_j(h·Wa_j + ba_j)` is linear in `h`, so
    /// `W_q[i, j] = Wv[i] + Wa[i, j] − mean_k Wa[i, k]` and likewise for the bias.
    pub fn folded_q_head(&self) -> DenseWeights {
        let (hidden, n) = (self.shape.hidden, NUM_ACTIONS);
        let mut weight = vec![0.0; hidden * n];
        for i in 0..hidden {
            let row = &self.advantage.weight[i * n..(i + 1) * n];
            let mean = row.iter().sum::<f32>() / n as f32;
            for j in 0..n {
                weight[i * n + j] = self.value.weight[i] + row[j] - mean;
            }
        }
        let mean_bias = self.advantage.bias.iter().sum::<f32>() / n as f32;
        let bias = self.advantage.bias.iter().map(|b| self.value.bias[0] + b - mean_bias).collect();
        DenseWeights { weight, bias }
    }
}

/// Observations `[n, input_len]` (row-major floats) as a network input tensor on `device`.
pub fn observations_tensor(obs: &[f32], n: usize, shape: &NetShape, device: &Device) -> Tensor<4> {
    let dims = [n, shape.in_channels, shape.height, shape.width];
    Tensor::from_data(TensorData::new(obs.to_vec(), dims), device)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_blend_moves_each_parameter_by_tau_toward_the_source() {
        let device = Device::default();
        let shape = NetShape::for_spec(&ObservationSpec::DEFAULT, [4, 4, 4], 8);
        let (a, b) = (QNet::new(&shape, &device), QNet::new(&shape, &device));
        let (wa, wb) = (a.weights(&shape), b.weights(&shape));
        let blended = a.blended_toward(&b, 0.25).weights(&shape);
        let pairs = [
            (&blended.hidden.weight, &wa.hidden.weight, &wb.hidden.weight),
            (&blended.convs[0].weight, &wa.convs[0].weight, &wb.convs[0].weight),
            (&blended.advantage.bias, &wa.advantage.bias, &wb.advantage.bias),
        ];
        for (mixed, from, to) in pairs {
            assert_ne!(from, to, "two fresh networks differ");
            for ((m, f), t) in mixed.iter().zip(from).zip(to) {
                assert!((m - (0.75 * f + 0.25 * t)).abs() < 1e-6, "{m} vs {f} → {t}");
            }
        }
        let copied = QNet::new(&shape, &device).blended_toward(&b, 1.0).weights(&shape);
        assert_eq!(copied.convs[2].weight, wb.convs[2].weight);
    }

    #[test]
    fn the_mean_of_networks_is_each_parameters_mean() {
        let device = Device::default();
        let shape = NetShape::for_spec(&ObservationSpec::DEFAULT, [4, 4, 4], 8);
        let nets: Vec<QNet> = (0..3).map(|_| QNet::new(&shape, &device)).collect();
        let mean = QNet::mean_of(&nets).expect("three networks").weights(&shape);
        let each: Vec<NetWeights> = nets.iter().map(|n| n.weights(&shape)).collect();
        let columns = [
            (&mean.hidden.weight, each.iter().map(|w| &w.hidden.weight).collect::<Vec<_>>()),
            (&mean.convs[1].bias, each.iter().map(|w| &w.convs[1].bias).collect()),
            (&mean.value.weight, each.iter().map(|w| &w.value.weight).collect()),
        ];
        for (mean, members) in columns {
            for (i, m) in mean.iter().enumerate() {
                let expected = members.iter().map(|w| w[i]).sum::<f32>() / 3.0;
                assert!((m - expected).abs() < 1e-6, "{m} vs {expected}");
            }
        }
        assert!(QNet::mean_of(std::iter::empty::<&QNet>()).is_none());
    }
}
