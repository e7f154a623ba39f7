//! The humanoid locomotion env: N MIT Humanoids on rapier, stepped on all
//! cores, filling the reward schema's signals and the policy's observations.
//!
//! The env computes no reward: a compiled spec's evaluator reads
//! [`LeggedEnv::signals`]. One control step is
//! [`LeggedEnv::step`] (physics, then signals for the post-step state,
//! `done` included) followed by [`LeggedEnv::reset_done`] (the envs whose
//! episode ended start a new one; their signals become the reset state's).
//!
//! Envs are partitioned into rapier worlds of `sim.robots_per_world` robots
//! (the partition depends on that number only); threads take whole worlds,
//! and every random draw comes from the env's own generator, so results are
//! the same on any number of threads.

mod config;
mod labels;
mod observe;
mod robot;
mod snapshot;
mod task;

pub use config::{
    CommandConfig, ControlConfig, EnvConfig, FootPoint, ObservationBlock, ObservationConfig,
    PartLabels, PerJoint, PushConfig, RandomizationConfig, ResetConfig, RobotConfig, STUDY_LAYOUT,
    TerminationConfig,
};
pub use observe::observation_layout;
pub use robot::{MIT_HUMANOID_URDF, Robot};

use nalgebra::{Isometry3, Translation3};
use pbrsc_sim::Pose;
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::EnvError;
use observe::SignalIds;
use pbrsc_schema::{Schema, SignalBatch};
use pbrsc_sim::Engine;
use pbrsc_sim::urdf::RobotModel;
use pbrsc_sim::{BaseState, RobotWorld};
use task::{EnvTask, Readout, Shard, TaskSpec};

/// A batch of humanoid envs.
pub struct LeggedEnv {
    config: EnvConfig,
    schema: Schema,
    ids: SignalIds,
    robot: Robot,
    task: TaskSpec,
    shards: Vec<Shard>,
    n_envs: usize,
    robots_per_world: usize,
    signals: SignalBatch,
    observations: Vec<f32>,
    done_ids: Vec<usize>,
    /// Control steps since the env was built (drives the pushes).
    common_step: u64,
    fixed_command: Option<[f32; 3]>,
    noise: bool,
    pushes: bool,
    workers: Workers,
}

/// Where the env's parallel work (physics, resets, the reward) runs.
#[derive(Debug)]
enum Workers {
    /// On the calling thread.
    Serial,
    /// In the pool the env is called in (rayon's global pool, from outside
    /// any pool), which the learner uses too: when the env wants as many
    /// threads as that pool has, one set of threads serves the physics and
    /// the policy, instead of two sets that take turns, each waking and
    /// going to sleep at every control step.
    Shared,
    /// In a pool of the env's own, of another size than the shared one.
    Own(rayon::ThreadPool),
}

fn task_spec(config: &EnvConfig) -> TaskSpec {
    let control_dt = config.control_dt();
    let steps = |seconds: f64| ((seconds / control_dt).round() as u64).max(1);
    TaskSpec {
        decimation: config.control.decimation,
        control_dt: control_dt as f32,
        action_scale: config.control.action_scale as f32,
        action_clip: config.control.action_clip as f32,
        episode_steps: config.episode_steps() as u32,
        resample_steps: steps(config.commands.resampling_s) as u32,
        command_ranges: [config.commands.vx, config.commands.vy, config.commands.yaw]
            .map(|r| [r[0] as f32, r[1] as f32]),
        min_xy: config.commands.min_xy as f32,
        min_yaw: config.commands.min_yaw as f32,
        push_steps: steps(config.pushes.interval_s),
        push_max: [config.pushes.max_vx as f32, config.pushes.max_vy as f32],
        reset_height: config.reset.height as f32,
        reset_rpy: config.reset.max_rpy as f32,
        reset_lin_vel: config.reset.max_lin_vel as f32,
        reset_ang_vel: config.reset.max_ang_vel as f32,
        reset_joint_vel: config.reset.max_joint_vel as f32,
        reset_joint_scale: config.reset.joint_scale.map(|v| v as f32),
        friction_range: config.randomization.friction.map(|r| r.map(|v| v as f32)),
        added_mass_range: config.randomization.added_mass.map(|r| r.map(|v| v as f32)),
        random_initial_length: config.reset.randomize_initial_episode_length,
        random_phase: config.reset.random_phase,
        contact_force: config.terminations.contact_force as f32,
        foot_contact_force: config.terminations.foot_contact_force as f32,
        max_lin_vel: config.terminations.max_lin_vel as f32,
        max_ang_vel: config.terminations.max_ang_vel as f32,
        max_tilt: config.terminations.max_tilt as f32,
        min_height: config.terminations.min_height as f32,
        phase_frequency: config.observations.phase_frequency as f32,
    }
}

/// The generator of env `env_idx`: one ChaCha stream per env.
fn env_rng(seed: u64, env_idx: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(env_idx as u64);
    rng
}

/// The worlds of `n_envs` robots, `sim.robots_per_world` each (the last may
/// hold fewer), every robot at its own origin on a grid.
fn build_shards(
    config: &EnvConfig,
    robot: &Robot,
    n_envs: usize,
    seed: u64,
) -> Result<Vec<Shard>, EnvError> {
    let per_world = config.sim.robots_per_world;
    let cols = (per_world as f64).sqrt().ceil() as usize;
    let spacing = config.sim.spacing as f32;
    let mut shards = Vec::new();
    for first in (0..n_envs).step_by(per_world) {
        let count = per_world.min(n_envs - first);
        let origins: Vec<[f32; 2]> = (0..count)
            .map(|k| [(k % cols) as f32 * spacing, (k / cols) as f32 * spacing])
            .collect();
        let bases: Vec<Isometry3<f64>> = origins
            .iter()
            .map(|o| {
                let at = Translation3::new(o[0] as f64, o[1] as f64, config.reset.height);
                Isometry3::from_parts(at, Default::default())
            })
            .collect();
        let world = RobotWorld::new(&robot.model, &bases, &config.sim)?;
        let envs = origins
            .iter()
            .enumerate()
            .map(|(k, origin)| EnvTask {
                rng: env_rng(seed, first + k),
                episode_step: 0,
                command: [0.0; 3],
                phase: 0.0,
                action: vec![0.0; robot.n_joints()],
                torque: vec![0.0; robot.n_joints()],
                readout: Readout::default(),
                origin: *origin,
            })
            .collect();
        shards.push(Shard::new(world, envs));
    }
    Ok(shards)
}

/// Workers for `threads` threads (0: one per core): the calling thread for
/// one, the pool the env is built in when it has that many, else a pool of
/// their own.
fn workers(threads: usize) -> Result<Workers, EnvError> {
    let threads = match threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    };
    if threads <= 1 {
        return Ok(Workers::Serial);
    }
    if threads == rayon::current_num_threads() {
        return Ok(Workers::Shared);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(Workers::Own)
        .map_err(EnvError::Threads)
}

/// What domain randomisation needs of the engine and the robot.
fn check_randomization(config: &EnvConfig, robot: &Robot) -> Result<(), EnvError> {
    let r = &config.randomization;
    let engine = config.sim.engine;
    for (key, asked, what) in [
        ("randomization.friction", r.friction.is_some(), "friction"),
        ("randomization.added_mass", r.added_mass.is_some(), "mass"),
    ] {
        if asked && engine != Engine::Articulated {
            return Err(EnvError::setting(
                key,
                format!(
                    "needs `sim.engine = \"articulated\"`: `{}` has no {what} per robot",
                    engine.name()
                ),
            ));
        }
    }
    if let Some([low, _]) = r.added_mass {
        let base = &robot.model.bodies[0];
        if base.mass + low <= 0.0 {
            return Err(EnvError::setting(
                "randomization.added_mass",
                format!(
                    "takes up to {} kg from `{}`, whose mass is {} kg: a body needs a positive mass",
                    -low, base.name, base.mass
                ),
            ));
        }
    }
    Ok(())
}

impl LeggedEnv {
    /// Builds `n_envs` robots (every env reset, signals and observations valid).
    pub fn new(config: &EnvConfig, n_envs: usize, seed: u64) -> Result<Self, EnvError> {
        config.validate()?;
        if n_envs == 0 {
            return Err(EnvError::setting("n_envs", "must be at least 1"));
        }
        let robot = Robot::new(config)?;
        check_randomization(config, &robot)?;
        let schema = robot.schema.clone();
        let ids = SignalIds::resolve(&schema).map_err(EnvError::Schema)?;
        let task = task_spec(config);
        let per_world = config.sim.robots_per_world;
        let shards = build_shards(config, &robot, n_envs, seed)?;
        let workers = workers(config.threads)?;
        let obs_dim = observe::obs_dim(&config.observations, robot.n_joints(), robot.feet.len());
        let mut env = LeggedEnv {
            signals: SignalBatch::new(&schema, n_envs),
            observations: vec![0.0; n_envs * obs_dim],
            config: config.clone(),
            schema,
            ids,
            robot,
            task,
            shards,
            n_envs,
            robots_per_world: per_world,
            done_ids: Vec::new(),
            common_step: 0,
            fixed_command: None,
            noise: config.observations.noise,
            pushes: config.pushes.enabled,
            workers,
        };
        env.reset_all();
        Ok(env)
    }

    pub fn schema(&self) -> &Schema {
        &self.schema
    }

    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    pub fn n_envs(&self) -> usize {
        self.n_envs
    }

    pub fn obs_dim(&self) -> usize {
        observe::obs_dim(
            &self.config.observations,
            self.robot.n_joints(),
            self.robot.feet.len(),
        )
    }

    pub fn action_dim(&self) -> usize {
        self.robot.n_joints()
    }

    /// The robot: its model, joints, gains, feet and schema.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The robot model being simulated (bodies, joints, link frames, shapes).
    pub fn model(&self) -> &RobotModel {
        &self.robot.model
    }

    /// Control time step (s).
    pub fn control_dt(&self) -> f32 {
        self.task.control_dt
    }

    fn locate(&self, env_idx: usize) -> (usize, usize) {
        (
            env_idx / self.robots_per_world,
            env_idx % self.robots_per_world,
        )
    }

    /// Resets every env; signals and observations describe the reset states.
    /// With `reset.randomize_initial_episode_length`, episode counters start
    /// uniformly in [0, episode length).
    pub fn reset_all(&mut self) {
        let (robot, task, fixed) = (&self.robot, &self.task, self.fixed_command);
        run_shards(&self.workers, &mut self.shards, |_, shard| {
            for i in 0..shard.envs.len() {
                shard.reset(i, robot, task, fixed);
                if task.random_initial_length {
                    let env = &mut shard.envs[i];
                    env.episode_step = env.rng.random_range(0..task.episode_steps);
                }
            }
        });
        self.refresh_all();
    }

    /// Advances every env one control step with `actions` (row-major
    /// `n_envs x action_dim`; clipped, NaN read as 0). Fills the signals for
    /// the post-step state, `failed`/`timeout`/`done` included. Resets nothing.
    ///
    /// # Panics
    /// If `actions` is not `n_envs * action_dim` long.
    pub fn step(&mut self, actions: &[f32]) {
        let n_joints = self.robot.n_joints();
        assert_eq!(
            actions.len(),
            self.n_envs * n_joints,
            "actions must be n_envs x action_dim"
        );
        self.common_step += 1;
        let push_now = self.pushes && self.common_step.is_multiple_of(self.task.push_steps);
        let (robot, task, fixed) = (&self.robot, &self.task, self.fixed_command);
        let per_world = self.robots_per_world;
        run_shards(&self.workers, &mut self.shards, |k, shard| {
            let start = k * per_world * n_joints;
            let rows = &actions[start..start + shard.envs.len() * n_joints];
            shard.step(rows, robot, task, fixed, push_now);
        });
        self.refresh_all();
    }

    /// Resets the envs whose `done` signal is 1, refreshes their signals and
    /// observations, and returns their indices (ascending).
    pub fn reset_done(&mut self) -> &[usize] {
        let done = self.ids_done();
        self.done_ids = done;
        let mut by_shard = vec![Vec::new(); self.shards.len()];
        for &e in &self.done_ids {
            let (s, i) = self.locate(e);
            by_shard[s].push(i);
        }
        let (robot, task, fixed) = (&self.robot, &self.task, self.fixed_command);
        run_shards(&self.workers, &mut self.shards, |k, shard| {
            for &i in &by_shard[k] {
                shard.reset(i, robot, task, fixed);
            }
        });
        let ids = std::mem::take(&mut self.done_ids);
        for &e in &ids {
            self.refresh(e);
        }
        self.done_ids = ids;
        &self.done_ids
    }

    fn ids_done(&self) -> Vec<usize> {
        let done = self.schema.lookup("done").expect("done is in the schema");
        self.signals
            .column(done, 0)
            .iter()
            .enumerate()
            .filter(|(_, v)| **v != 0.0)
            .map(|(i, _)| i)
            .collect()
    }

    fn refresh_all(&mut self) {
        for e in 0..self.n_envs {
            self.refresh(e);
        }
    }

    /// Rewrites env `e`'s signals and observation row from its task state.
    fn refresh(&mut self, e: usize) {
        let (s, i) = self.locate(e);
        let obs_dim = self.obs_dim();
        let env = &mut self.shards[s].envs[i];
        observe::write_signals(
            &mut self.signals,
            &self.ids,
            e,
            env,
            &self.robot,
            self.task.control_dt,
        );
        let row = &mut self.observations[e * obs_dim..(e + 1) * obs_dim];
        observe::write_observation(row, env, &self.robot, &self.config.observations, self.noise);
    }

    /// Every signal of the schema, for the post-step (or post-reset) state.
    pub fn signals(&self) -> &SignalBatch {
        &self.signals
    }

    /// Observations, row-major `n_envs x obs_dim` (see [`observation_layout`]).
    pub fn observations(&self) -> &[f32] {
        &self.observations
    }

    /// Fixes every env's command (`Some([vx, vy, yaw_rate])`, applied now and
    /// at every draw), or goes back to random commands (`None`, from the next draw).
    pub fn set_fixed_command(&mut self, command: Option<[f32; 3]>) {
        self.fixed_command = command;
        if let Some(c) = command {
            for e in 0..self.n_envs {
                let (s, i) = self.locate(e);
                self.shards[s].envs[i].command = c;
                self.refresh(e);
            }
        }
    }

    /// Switches observation noise on or off (from the next observation).
    pub fn set_observation_noise(&mut self, on: bool) {
        self.noise = on;
    }

    /// Switches the periodic pushes on or off.
    pub fn set_pushes(&mut self, on: bool) {
        self.pushes = on;
    }

    /// The base of env `e` in the world frame (its world is shared with other
    /// robots; each env starts at its own origin in it).
    pub fn base_state(&self, e: usize) -> BaseState {
        let (s, i) = self.locate(e);
        self.shards[s].world.base_state(i)
    }

    /// World poses of every body of env `e`'s robot, in [`RobotModel::bodies`] order.
    pub fn body_poses(&self, e: usize) -> Vec<Pose> {
        let (s, i) = self.locate(e);
        let mut bodies = Vec::new();
        self.shards[s].world.body_poses(i, &mut bodies);
        bodies
    }

    /// The bodies of the feet (`robot.feet`).
    pub fn feet(&self) -> &[usize] {
        &self.robot.feet
    }

    /// Direct access to env `e`'s world and slot, for tests that build states.
    #[doc(hidden)]
    pub fn world_mut(&mut self, e: usize) -> (&mut RobotWorld, usize) {
        let (s, i) = self.locate(e);
        (&mut self.shards[s].world, i)
    }

    /// Recomputes env `e`'s readout (terminations included, contacts from the
    /// last physics step) after its state was changed through [`Self::world_mut`].
    #[doc(hidden)]
    pub fn reread(&mut self, e: usize) {
        let (s, i) = self.locate(e);
        let shard = &mut self.shards[s];
        shard.envs[i].readout = task::readout(&shard.world, i, &self.robot, &self.task, true);
        self.refresh(e);
    }
}

impl LeggedEnv {
    /// Threads the env steps on.
    pub fn threads(&self) -> usize {
        match &self.workers {
            Workers::Serial => 1,
            Workers::Shared => rayon::current_num_threads(),
            Workers::Own(pool) => pool.current_num_threads(),
        }
    }

    /// Runs `f` where the env's parallel work runs (for work split as the
    /// physics is, such as the reward).
    pub fn in_pool<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.workers {
            Workers::Serial | Workers::Shared => f(),
            Workers::Own(pool) => pool.install(f),
        }
    }
}

/// Runs `f` on every shard, on the workers' threads.
fn run_shards<F>(workers: &Workers, shards: &mut [Shard], f: F)
where
    F: Fn(usize, &mut Shard) + Sync + Send,
{
    let parallel =
        |shards: &mut [Shard]| shards.par_iter_mut().enumerate().for_each(|(k, s)| f(k, s));
    match workers {
        Workers::Serial => shards.iter_mut().enumerate().for_each(|(k, s)| f(k, s)),
        Workers::Shared => parallel(shards),
        Workers::Own(pool) => pool.install(|| parallel(shards)),
    }
}
