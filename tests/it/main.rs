//! The integration tests, as one crate (one link of rapier and candle): a
//! module per subject, and `support` for what several of them share.

mod support;

mod cli;
mod cli_e2e;
mod cli_play;
mod diagnostics;
mod docs;
mod durability;
mod dynamics_pinocchio;
mod env_model;
mod env_physics;
mod env_randomization;
mod env_task;
mod eval_reference;
mod events;
mod export;
mod fuzz;
mod hostile;
mod lang_hostile;
mod mjcf_mujoco;
mod no_alloc;
mod ownership;
mod ports;
mod props;
mod python_reward;
mod robots;
mod robots_shipped;
mod sim_joints;
mod sim_to_sim;
mod spec_env;
mod specs;
mod study;
mod study_records;
mod study_resume;
mod study_weights;
mod terms;
mod tidy;
mod train_checkpoint;
mod train_config;
mod train_curriculum;
mod train_gradients;
mod train_learning;
mod train_nonfinite;
mod train_optimizer;
mod urdf_meshes;
