//! The PPO trainer: policy and critic, rollout storage, GAE, the update, checkpoints.
