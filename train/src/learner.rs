//! One gradient step, for every learner in the trainer: the D3QN update (the n-step double-DQN
//! Huber loss, DQfD's large-margin term on demonstrated rows) and distillation's regression onto a
//! teacher's Q-values, both through the same Adam with the run's gradient clipping.

use burn::module::Module;
use burn::nn::loss::{HuberLoss, HuberLossConfig, Reduction};
use burn::optim::{
    AdamConfig, GradientsParams, ModuleOptimizer, grad_clipping::GradientClippingConfig,
};
use burn::tensor::activation::{log_softmax, softmax};
use burn::tensor::{Device, Int, Tensor, TensorData};
use depthnav_contract::NUM_ACTIONS;

use crate::config::Config;
use crate::net::{NetShape, QNet, observations_tensor};
use crate::replay::{Batch, NO_LABEL};

/// What a gradient step needs beside the networks and the batch: Adam (with the run's gradient
/// clipping), the Huber loss, the network's shape and the two devices (plain for the target and
/// the double-DQN pick, autodiff for the online network). The training loop, `train bench` and
/// the tests step through the same one.
pub struct Learner {
    /// Adam's state, saved in every checkpoint.
    pub optimizer: ModuleOptimizer,
    huber: HuberLoss,
    shape: NetShape,
    device: Device,
    ad_device: Device,
}

impl Learner {
    /// A fresh Adam and the loss for `config`, on `device` (and its autodiff twin).
    pub fn new(config: &Config, device: Device) -> Self {
        Self {
            optimizer: AdamConfig::new()
                .with_grad_clipping(Some(GradientClippingConfig::Norm(config.max_grad_norm)))
                .init(),
            huber: HuberLossConfig::new(config.huber_delta).init(),
            shape: config.net_shape(),
            ad_device: device.clone().autodiff(),
            device,
        }
    }

    /// The autodiff device of the online network.
    pub fn ad_device(&self) -> &Device {
        &self.ad_device
    }

    /// One gradient step on one minibatch at `learning_rate`; returns the new online network, the
    /// loss and the mean `Q(s, a)` of the batch. With prioritised replay each row's TD loss is
    /// weighted by `batch.weights` and its TD error written to `batch.td_errors`.
    pub fn update(
        &mut self,
        online: QNet,
        target: &QNet,
        learning_rate: f64,
        batch: &mut Batch,
        config: &Config,
    ) -> (QNet, f32, f32) {
        let Self { optimizer, huber, shape, device, ad_device } = self;
        let (shape, device, ad_device) = (&*shape, &*device, &*ad_device);
        let b = batch.size;
        // ALGO LOGIC: double-DQN target, no gradient: the online net picks a', the target net
        // scores it.
        let next = observations_tensor(&batch.next_obs, b, shape, device);
        let next_actions = online.valid().forward(next.clone()).argmax(1);
        let next_q = target.forward(next).gather(1, next_actions);
        let next_q = next_q.into_data().try_to_vec::<f32>().expect("f32 Q-values");
        let y: Vec<f32> =
            (0..b).map(|k| batch.rewards[k] + batch.discounts[k] * next_q[k]).collect();

        let obs = observations_tensor(&batch.obs, b, shape, ad_device);
        let actions =
            Tensor::<2, Int>::from_data(TensorData::new(batch.actions.clone(), [b, 1]), ad_device);
        let q_all = online.forward(obs);
        let q_sa = q_all.clone().gather(1, actions);
        if config.prioritized() {
            let q = q_sa.clone().inner().into_data().try_to_vec::<f32>().expect("f32 Q-values");
            for ((td, y), q) in batch.td_errors.iter_mut().zip(&y).zip(q) {
                *td = y - q;
            }
        }
        let y = Tensor::<2>::from_data(TensorData::new(y, [b, 1]), ad_device);
        let mut loss = if config.prioritized() {
            // Importance-sampling weights undo the bias of drawing by priority (Schaul et al.).
            let weights = TensorData::new(batch.weights.clone(), [b, 1]);
            let weights = Tensor::<2>::from_data(weights, ad_device);
            (huber.forward_no_reduction(q_sa.clone(), y) * weights).mean()
        } else {
            huber.forward(q_sa.clone(), y, Reduction::Mean)
        };
        // DQfD's large-margin term on the rows the teacher labelled (its demonstrations, and with
        // `label_own_steps` the learner's own steps): the teacher's action leads by the margin.
        let labelled = batch.labels.iter().filter(|&&l| l != NO_LABEL).count();
        if labelled > 0 && config.demo_margin_weight > 0.0 {
            let margins: Vec<f32> = batch
                .labels
                .iter()
                .flat_map(|&l| {
                    (0..NUM_ACTIONS as i64).map(move |i| {
                        if l == NO_LABEL || i == l { 0.0 } else { config.demo_margin }
                    })
                })
                .collect();
            let margins =
                Tensor::<2>::from_data(TensorData::new(margins, [b, NUM_ACTIONS]), ad_device);
            let mask: Vec<f32> =
                batch.labels.iter().map(|&l| (l != NO_LABEL) as u8 as f32).collect();
            let mask = Tensor::<2>::from_data(TensorData::new(mask, [b, 1]), ad_device);
            let labels: Vec<i64> = batch.labels.iter().map(|&l| l.max(0)).collect();
            let labels = Tensor::<2, Int>::from_data(TensorData::new(labels, [b, 1]), ad_device);
            let q_teacher = q_all.clone().gather(1, labels);
            let best_other = (q_all + margins).max_dim(1);
            let margin_loss = ((best_other - q_teacher) * mask).sum().div_scalar(labelled as f32);
            loss = loss + margin_loss.mul_scalar(config.demo_margin_weight);
        }
        let mean_q = q_sa.inner().mean().into_scalar_f32();
        let loss_value = loss.clone().inner().into_scalar_f32();

        let grads = GradientsParams::from_grads(loss.backward(), &online);
        let online = optimizer.step(learning_rate, online, grads);
        (online, loss_value, mean_q)
    }
}

impl Learner {
    /// One gradient step of distillation ([`crate::distill`]) toward `targets`, a teacher's
    /// Q-values (`NUM_ACTIONS` a row) for `obs`. With `temperature` 0: the Huber loss on every
    /// action's Q-value. Above 0: Rusu et al.'s KL divergence between the teacher's and the
    /// student's `softmax(Q / temperature)`, which weighs the differences between actions (the
    /// choice) and not their level, plus the Huber loss on each row's mean Q, so the outputs stay
    /// the teacher's Q-values up to the regression error. Returns the new network and the loss.
    pub fn regress(
        &mut self,
        online: QNet,
        obs: &[f32],
        targets: &[f32],
        temperature: f32,
        learning_rate: f64,
    ) -> (QNet, f32) {
        let b = targets.len() / NUM_ACTIONS;
        let q = online.forward(observations_tensor(obs, b, &self.shape, &self.ad_device));
        let targets = Tensor::<2>::from_data(
            TensorData::new(targets.to_vec(), [b, NUM_ACTIONS]),
            &self.ad_device,
        );
        let loss = if temperature > 0.0 {
            let p_teacher = softmax(targets.clone().div_scalar(temperature), 1);
            let log_p_teacher = log_softmax(targets.clone().div_scalar(temperature), 1);
            let log_p_student = log_softmax(q.clone().div_scalar(temperature), 1);
            let kl = (p_teacher * (log_p_teacher - log_p_student)).sum_dim(1).mean();
            let level = self.huber.forward(q.mean_dim(1), targets.mean_dim(1), Reduction::Mean);
            kl + level
        } else {
            self.huber.forward(q, targets, Reduction::Mean)
        };
        let loss_value = loss.clone().inner().into_scalar_f32();
        let grads = GradientsParams::from_grads(loss.backward(), &online);
        (self.optimizer.step(learning_rate, online, grads), loss_value)
    }
}

trait IntoScalarF32 {
    fn into_scalar_f32(self) -> f32;
}

impl IntoScalarF32 for Tensor<1> {
    fn into_scalar_f32(self) -> f32 {
        self.into_data().try_to_vec::<f32>().expect("f32 scalar")[0]
    }
}
