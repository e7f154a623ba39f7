//! One PPO gradient step on a minibatch: forward, loss, backward, clip, Adam — the hot path.
//!
//! The order within a step is rsl_rl's: forward both networks, estimate the
//! KL to the rollout policy and adapt the learning rate (per minibatch), then
//! the loss and its gradient, the global norm clip, and Adam at the adapted
//! rate. Every buffer lives in the learner and is reused across minibatches.

use super::adam::{self, Adam};
use super::config::{PpoConfig, Schedule};
use super::loss::{self, LossTerms, Minibatch};
use super::mlp::Workspace;
use super::model::ActorCritic;

/// Where a step found a value that is not finite.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepFault {
    /// A loss term (`surrogate`, `value`, `entropy` or `kl`).
    Loss(&'static str),
    GradientNorm,
    /// The std of action `action` left `(0, inf)` after the step.
    ActionStd {
        action: usize,
    },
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
    actor_ws: Workspace,
    critic_ws: Workspace,
    d_mean: Vec<f32>,
    d_values: Vec<f32>,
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
            actor_ws: Workspace::default(),
            critic_ws: Workspace::default(),
            d_mean: Vec::new(),
            d_values: Vec::new(),
        }
    }

    pub fn model(&self) -> &ActorCritic {
        &self.model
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
        let rows = batch.rows;
        let model = &self.model;
        let action_dim = model.action_dim();
        let std_param = &model.params[model.std_range()];
        let std = loss::std_from_param(model.std_type, std_param);
        let mean = model
            .actor
            .forward(model.actor_params(), &batch.obs, rows, &mut self.actor_ws);
        let kl = loss::kl_mean(
            mean,
            &std,
            &batch.old_mean[..rows * action_dim],
            &batch.old_std,
        );
        if adapt_learning_rate && self.config.schedule == Schedule::Adaptive && kl.is_finite() {
            self.learning_rate = adapted_learning_rate(&self.config, self.learning_rate, kl);
        }
        self.d_mean.resize(rows * action_dim, 0.0);
        let (actor_grads, rest) = self.grads.split_at_mut(model.std_range().start);
        let (std_grads, critic_grads) = rest.split_at_mut(action_dim);
        let (surrogate, entropy) = loss::policy_head(
            &self.config,
            model.std_type,
            mean,
            std_param,
            batch,
            &mut self.d_mean,
            std_grads,
        );
        let values =
            model
                .critic
                .forward(model.critic_params(), &batch.obs, rows, &mut self.critic_ws);
        self.d_values.resize(rows, 0.0);
        let value = loss::value_head(&self.config, values, batch, &mut self.d_values);
        model.actor.backward(
            model.actor_params(),
            &batch.obs,
            &mut self.actor_ws,
            &self.d_mean,
            actor_grads,
        );
        model.critic.backward(
            model.critic_params(),
            &batch.obs,
            &mut self.critic_ws,
            &self.d_values,
            critic_grads,
        );
        LossTerms {
            surrogate,
            value,
            entropy,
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
            if !value.is_finite() {
                return Err(StepFault::Loss(name));
            }
        }
        let grad_norm = adam::clip_grad_norm(&mut self.grads, self.config.max_grad_norm);
        if !grad_norm.is_finite() {
            return Err(StepFault::GradientNorm);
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
pub fn adapted_learning_rate(config: &PpoConfig, lr: f64, kl: f64) -> f64 {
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
