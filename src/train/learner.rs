//! One PPO gradient step on a minibatch: forward, loss, backward, clip, Adam — the hot path.
//!
//! The order within a step is rsl_rl's: forward both networks, estimate the
//! KL to the rollout policy and adapt the learning rate (per minibatch), then
//! the loss and its gradient, the global norm clip, and Adam at the adapted
//! rate. Since rows are independent until the loss is summed, forward, loss
//! and backward run block by block (each block's activations stay in cache),
//! spread over a fixed number of row groups that each sum their own
//! gradients; the groups are then added in order. Every buffer lives in the
//! learner and is reused across minibatches.

use std::ops::Range;

use rayon::prelude::*;

use super::adam::{self, Adam};
use super::bf16::Bf16;
use super::config::{PpoConfig, Precision, Schedule};
use super::loss::{self, HeadSums, LossTerms, Minibatch, PolicyHead};
use super::mlp::{self, Workspace};
use super::model::ActorCritic;

/// Parameters per parallel chunk when the groups' gradients are added.
const REDUCE_CHUNK: usize = 16_384;

/// One row group's buffers and sums.
#[derive(Clone, Debug, Default)]
struct GroupState {
    actor_ws: Workspace,
    critic_ws: Workspace,
    /// Gradient of the actor and critic parameters over the group's rows
    /// (the std's slot is unused: its gradient is summed in `sums`).
    grads: Vec<f32>,
    d_mean: Vec<f32>,
    d_values: Vec<f32>,
    sums: HeadSums,
}

impl GroupState {
    /// Forward, loss and backward over the blocks of `rows`.
    fn run(
        &mut self,
        model: &ActorCritic,
        config: &PpoConfig,
        head: &PolicyHead,
        batch: &Minibatch,
        rows: Range<usize>,
        bf16: Option<Bf16>,
    ) {
        let (obs_dim, action_dim) = (model.obs_dim(), model.action_dim());
        self.grads.resize(model.n_params(), 0.0);
        self.sums.clear(action_dim);
        let (actor_grads, rest) = self.grads.split_at_mut(model.std_range().start);
        let critic_grads = &mut rest[action_dim..];
        for (k, block) in mlp::blocks(rows).enumerate() {
            let n = block.len();
            let obs = &batch.obs[block.start * obs_dim..block.end * obs_dim];
            let mean = model
                .actor
                .forward_block(model.actor_params(), obs, n, &mut self.actor_ws);
            self.d_mean.resize(n * action_dim, 0.0);
            head.add_rows(mean, batch, block.clone(), &mut self.d_mean, &mut self.sums);
            model.actor.backward_block(
                model.actor_params(),
                obs,
                &mut self.actor_ws,
                &self.d_mean,
                actor_grads,
                k > 0,
                bf16,
            );
            let values =
                model
                    .critic
                    .forward_block(model.critic_params(), obs, n, &mut self.critic_ws);
            self.d_values.resize(n, 0.0);
            loss::add_value_rows(
                config,
                values,
                batch,
                block,
                batch.rows,
                &mut self.d_values,
                &mut self.sums,
            );
            model.critic.backward_block(
                model.critic_params(),
                obs,
                &mut self.critic_ws,
                &self.d_values,
                critic_grads,
                k > 0,
                bf16,
            );
        }
    }
}

/// Where a step found a value that is NaN or beyond the range of `f32`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepFault {
    /// A loss term (`surrogate`, `value`, `entropy` or `kl`) and its value.
    Loss(&'static str, f64),
    /// The global gradient norm, and its value.
    GradientNorm(f64),
    /// The std of action `action` left `(0, inf)` after the step.
    ActionStd { action: usize },
}

/// What one gradient step measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    pub losses: LossTerms,
    /// Global gradient norm before clipping.
    pub grad_norm: f64,
    /// The learning rate the step used (after the KL rule).
    pub learning_rate: f64,
}

/// The model with its optimizer and the buffers of its gradient steps.
#[derive(Debug)]
pub struct Learner {
    pub(crate) model: ActorCritic,
    pub(crate) adam: Adam,
    pub(crate) learning_rate: f64,
    config: PpoConfig,
    grads: Vec<f32>,
    groups: Vec<GroupState>,
    /// Set when the config asks for bfloat16 backward products (or `auto`) and the CPU has them.
    bf16: Option<Bf16>,
}

impl Learner {
    /// A learner for a freshly initialized model.
    pub fn new(obs_dim: usize, action_dim: usize, config: &PpoConfig, seed: u64) -> Self {
        Learner::from_model(ActorCritic::new(obs_dim, action_dim, config, seed), config)
    }

    /// A learner for `model`, with a fresh optimizer.
    pub fn from_model(model: ActorCritic, config: &PpoConfig) -> Self {
        let n = model.n_params();
        Learner {
            model,
            adam: Adam::new(n),
            learning_rate: config.learning_rate,
            config: config.clone(),
            grads: vec![0.0; n],
            groups: Vec::new(),
            // `Trainer` refuses bf16 on a CPU without it before it gets here.
            bf16: Bf16::for_precision(config.backward_precision).unwrap_or(None),
        }
    }

    pub fn model(&self) -> &ActorCritic {
        &self.model
    }

    /// What the backward products run in: `auto` resolved on this CPU.
    pub fn backward_precision(&self) -> Precision {
        match self.bf16 {
            Some(_) => Precision::Bf16,
            None => Precision::F32,
        }
    }

    pub fn learning_rate(&self) -> f64 {
        self.learning_rate
    }

    pub fn config(&self) -> &PpoConfig {
        &self.config
    }

    /// Adam steps taken so far.
    pub fn optimizer_steps(&self) -> u64 {
        self.adam.steps_taken()
    }

    /// The loss on `batch` and its gradient w.r.t. every parameter (flat, in
    /// the model's layout), without changing the model. Also adapts the
    /// learning rate when `adapt_learning_rate` (the KL is only known after
    /// the forward pass).
    fn loss_and_gradients(&mut self, batch: &Minibatch, adapt_learning_rate: bool) -> LossTerms {
        let model = &self.model;
        let config = &self.config;
        let bf16 = self.bf16;
        let head = PolicyHead::new(
            config,
            model.std_type,
            &model.params[model.std_range()],
            batch.rows,
        );
        let ranges = mlp::row_groups(batch.rows);
        if self.groups.len() < ranges.len() {
            self.groups.resize_with(ranges.len(), GroupState::default);
        }
        let groups = &mut self.groups[..ranges.len()];
        ranges
            .into_par_iter()
            .zip(groups.par_iter_mut())
            .for_each(|(rows, group)| group.run(model, config, &head, batch, rows, bf16));
        // Add the groups' gradients in group order, parameter chunks in parallel.
        let groups = &*groups;
        self.grads
            .par_chunks_mut(REDUCE_CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| {
                let span = c * REDUCE_CHUNK..c * REDUCE_CHUNK + chunk.len();
                chunk.copy_from_slice(&groups[0].grads[span.clone()]);
                for group in &groups[1..] {
                    for (g, &x) in chunk.iter_mut().zip(&group.grads[span.clone()]) {
                        *g += x;
                    }
                }
            });
        let mut total = HeadSums::default();
        total.clear(model.action_dim());
        for group in groups {
            total.surrogate += group.sums.surrogate;
            total.value += group.sums.value;
            total.kl_quad += group.sums.kl_quad;
            for (t, g) in total.d_std.iter_mut().zip(&group.sums.d_std) {
                *t += g;
            }
        }
        head.std_param_grad(&total.d_std, &mut self.grads[model.std_range()]);
        let rows = batch.rows as f64;
        let kl = head.kl(total.kl_quad, &batch.old_std);
        if adapt_learning_rate && config.schedule == Schedule::Adaptive && kl.is_finite() {
            self.learning_rate = adapted_learning_rate(config, self.learning_rate, kl);
        }
        LossTerms {
            surrogate: total.surrogate / rows,
            value: total.value / rows,
            entropy: head.entropy(),
            kl,
        }
    }

    /// The loss on `batch` and its gradient (flat, in the model's layout),
    /// leaving the model and the learning rate as they are.
    pub fn gradients(&mut self, batch: &Minibatch) -> (LossTerms, &[f32]) {
        let losses = self.loss_and_gradients(batch, false);
        (losses, &self.grads)
    }

    /// One full PPO step on `batch`. On a fault the model is left unchanged
    /// (the check runs before Adam), except for an action std that the step
    /// itself drove out of range.
    pub fn gradient_step(&mut self, batch: &Minibatch) -> Result<StepStats, StepFault> {
        let losses = self.loss_and_gradients(batch, true);
        for (name, value) in [
            ("surrogate", losses.surrogate),
            ("value", losses.value),
            ("entropy", losses.entropy),
            ("kl", losses.kl),
        ] {
            // Sums run in f64, but a loss beyond f32's range is as broken as
            // it would be in PyTorch's f32 arithmetic.
            if !(value as f32).is_finite() {
                return Err(StepFault::Loss(name, value));
            }
        }
        let grad_norm = adam::clip_grad_norm(&mut self.grads, self.config.max_grad_norm);
        if !(grad_norm as f32).is_finite() {
            return Err(StepFault::GradientNorm(grad_norm));
        }
        self.adam.step(
            &mut self.model.params,
            &self.grads,
            self.learning_rate,
            self.config.weight_decay,
        );
        if let Some(action) = self
            .model
            .action_std()
            .iter()
            .position(|s| !(s.is_finite() && *s > 0.0))
        {
            return Err(StepFault::ActionStd { action });
        }
        Ok(StepStats {
            losses,
            grad_norm,
            learning_rate: self.learning_rate,
        })
    }
}

/// rsl_rl's adaptive-KL rule for one minibatch.
pub(crate) fn adapted_learning_rate(config: &PpoConfig, lr: f64, kl: f64) -> f64 {
    if kl > config.desired_kl * 2.0 {
        (lr / 1.5).max(config.min_learning_rate)
    } else if kl < config.desired_kl / 2.0 && kl > 0.0 {
        (lr * 1.5).min(config.max_learning_rate)
    } else {
        lr
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kl_rule_moves_the_rate_by_one_and_a_half_within_bounds() {
        let config = PpoConfig::default();
        assert_eq!(adapted_learning_rate(&config, 1e-3, 0.05), 1e-3 / 1.5);
        assert_eq!(adapted_learning_rate(&config, 1e-3, 0.001), 1e-3 * 1.5);
        assert_eq!(adapted_learning_rate(&config, 1e-3, 0.01), 1e-3);
        assert_eq!(adapted_learning_rate(&config, 1e-5, 0.05), 1e-5);
        assert_eq!(adapted_learning_rate(&config, 9e-3, 0.0001), 1e-2);
        assert_eq!(
            adapted_learning_rate(&config, 1e-3, 0.0),
            1e-3,
            "rsl_rl needs kl > 0 to grow"
        );
    }
}
