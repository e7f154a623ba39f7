//! What an iteration reports (for run logs), and the per-env episode bookkeeping behind it.

use serde::Serialize;

use pbrsc_env::TermInfo;

/// Means over the episodes that finished during one iteration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeStats {
    /// Episodes that ended (by failure or time-out) during the iteration.
    pub finished: usize,
    /// Mean undiscounted return (`Step::reward` summed over the episode).
    pub mean_return: f64,
    /// Mean of the baseline terms' summed return (the study's comparison measure).
    pub mean_baseline_return: f64,
    /// Mean return of every reward term, in `VecEnv::terms()` order.
    pub mean_term_returns: Vec<f64>,
    /// Mean episode length in control steps.
    pub mean_length: f64,
    /// Fraction of the finished episodes that ended by failure.
    pub failure_rate: f64,
}

/// Everything one iteration measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IterationStats {
    /// Iterations completed, this one included.
    pub iteration: u64,
    /// Env steps taken since the run began (all envs).
    pub total_env_steps: u64,
    /// `None` when no episode finished during the iteration.
    pub episodes: Option<EpisodeStats>,
    /// The distribution of every term's per-step reward over the
    /// iteration's steps of every env, in `VecEnv::terms()` order (the
    /// study's Fig. 4 shows the shaping terms' over training).
    pub step_terms: Vec<StepMoments>,
    /// The terms whose weight a curriculum moves (indices into
    /// `VecEnv::terms()`) and the weight each applied in this iteration.
    pub weights: Vec<(usize, f64)>,
    /// The constants a curriculum moves, by name, with the value each had
    /// in this iteration.
    pub constants: Vec<(String, f64)>,
    /// Wall time of the rollout (env steps and policy inference).
    pub rollout_seconds: f64,
    /// Wall time inside `VecEnv::step`, part of the rollout.
    pub env_seconds: f64,
    /// Wall time of returns, advantages and the PPO update.
    pub learn_seconds: f64,
    /// Wall time spent keeping the state to roll back to on a numerical fault.
    pub snapshot_seconds: f64,
    /// Env steps of this iteration per second of its whole wall time.
    pub env_steps_per_second: f64,
    /// Means over the iteration's gradient steps.
    pub surrogate_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub kl: f64,
    /// Learning rate after the iteration's last step.
    pub learning_rate: f64,
    /// Mean action std after the update.
    pub mean_action_std: f64,
}

/// Mean and standard deviation of one term's per-step reward.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StepMoments {
    pub mean: f64,
    pub std: f64,
}

/// Running sums of every env's current episode, and the totals of the
/// episodes finished in the current iteration.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct EpisodeTracker {
    pub(crate) n_envs: usize,
    pub(crate) baseline: Vec<bool>,
    /// Current episode's return per env.
    pub(crate) running_return: Vec<f64>,
    /// Current episode's return per term, term-major `n_terms x n_envs`.
    pub(crate) running_terms: Vec<f64>,
    pub(crate) running_length: Vec<u64>,
    finished: usize,
    failures: usize,
    sum_return: f64,
    sum_terms: Vec<f64>,
    sum_length: f64,
    /// Env steps recorded in the period, and each term's sum and sum of
    /// squares over them.
    steps: u64,
    step_sums: Vec<f64>,
    step_squares: Vec<f64>,
}

impl EpisodeTracker {
    pub fn new(n_envs: usize, terms: &[TermInfo]) -> Self {
        EpisodeTracker {
            n_envs,
            baseline: terms.iter().map(|t| t.baseline).collect(),
            running_return: vec![0.0; n_envs],
            running_terms: vec![0.0; terms.len() * n_envs],
            running_length: vec![0; n_envs],
            finished: 0,
            failures: 0,
            sum_return: 0.0,
            sum_terms: vec![0.0; terms.len()],
            sum_length: 0.0,
            steps: 0,
            step_sums: vec![0.0; terms.len()],
            step_squares: vec![0.0; terms.len()],
        }
    }

    fn n_terms(&self) -> usize {
        self.baseline.len()
    }

    /// Adds one step of every env; closes the episodes that ended on it.
    pub fn record(&mut self, reward: &[f32], terms: &[f32], failed: &[bool], timeout: &[bool]) {
        let n = self.n_envs;
        for (running, &r) in self.running_return.iter_mut().zip(reward) {
            *running += f64::from(r);
        }
        self.running_length.iter_mut().for_each(|l| *l += 1);
        for (running, step) in self.running_terms.iter_mut().zip(terms) {
            *running += f64::from(*step);
        }
        self.steps += n as u64;
        for (term, values) in terms.chunks_exact(n).enumerate() {
            let (sum, square) = values.iter().fold((0.0, 0.0), |(s, q), &v| {
                let v = f64::from(v);
                (s + v, q + v * v)
            });
            self.step_sums[term] += sum;
            self.step_squares[term] += square;
        }
        for env in 0..n {
            if !(failed[env] || timeout[env]) {
                continue;
            }
            self.finished += 1;
            self.failures += usize::from(failed[env]);
            self.sum_return += std::mem::take(&mut self.running_return[env]);
            self.sum_length += std::mem::take(&mut self.running_length[env]) as f64;
            for term in 0..self.n_terms() {
                self.sum_terms[term] += std::mem::take(&mut self.running_terms[term * n + env]);
            }
        }
    }

    /// Every term's per-step moments since the last call, which starts a new
    /// period (empty if no step was recorded).
    pub(crate) fn take_steps(&mut self) -> Vec<StepMoments> {
        let steps = std::mem::take(&mut self.steps);
        let zeros = vec![0.0; self.n_terms()];
        let sums = std::mem::replace(&mut self.step_sums, zeros.clone());
        let squares = std::mem::replace(&mut self.step_squares, zeros);
        if steps == 0 {
            return Vec::new();
        }
        let count = steps as f64;
        sums.iter()
            .zip(&squares)
            .map(|(s, q)| {
                let mean = s / count;
                StepMoments {
                    mean,
                    std: (q / count - mean * mean).max(0.0).sqrt(),
                }
            })
            .collect()
    }

    /// The means of the episodes finished since the last call, which starts a new period.
    pub(crate) fn take_period(&mut self) -> Option<EpisodeStats> {
        let finished = std::mem::take(&mut self.finished);
        let failures = std::mem::take(&mut self.failures);
        let sum_return = std::mem::take(&mut self.sum_return);
        let sum_length = std::mem::take(&mut self.sum_length);
        let zeros = vec![0.0; self.n_terms()];
        let sum_terms = std::mem::replace(&mut self.sum_terms, zeros);
        if finished == 0 {
            return None;
        }
        let count = finished as f64;
        let mean_term_returns: Vec<f64> = sum_terms.iter().map(|s| s / count).collect();
        let mean_baseline_return = mean_term_returns
            .iter()
            .zip(&self.baseline)
            .filter(|(_, b)| **b)
            .map(|(m, _)| m)
            .sum();
        Some(EpisodeStats {
            finished,
            mean_return: sum_return / count,
            mean_baseline_return,
            mean_term_returns,
            mean_length: sum_length / count,
            failure_rate: failures as f64 / count,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn terms() -> Vec<TermInfo> {
        vec![
            TermInfo {
                name: "task".into(),
                baseline: true,
            },
            TermInfo {
                name: "shaping".into(),
                baseline: false,
            },
        ]
    }

    #[test]
    fn episodes_are_summed_per_env_and_averaged_when_they_end() {
        let mut tracker = EpisodeTracker::new(2, &terms());
        // Step 1: env 0 fails after one step.
        tracker.record(
            &[3.0, 1.0],
            &[2.0, 1.0, 1.0, 0.0],
            &[true, false],
            &[false, false],
        );
        // Step 2: env 1 times out after two steps; env 0 starts over.
        tracker.record(
            &[5.0, 1.0],
            &[4.0, 1.0, 1.0, 0.0],
            &[false, false],
            &[false, true],
        );
        let stats = tracker.take_period().expect("two episodes ended");
        assert_eq!(stats.finished, 2);
        assert_eq!(stats.failure_rate, 0.5);
        assert_eq!(stats.mean_length, 1.5);
        assert_eq!(stats.mean_return, (3.0 + 2.0) / 2.0);
        assert_eq!(
            stats.mean_term_returns,
            vec![(2.0 + 2.0) / 2.0, (1.0 + 0.0) / 2.0]
        );
        assert_eq!(stats.mean_baseline_return, 2.0);
        assert_eq!(
            tracker.running_return,
            vec![5.0, 0.0],
            "env 0's new episode carries over"
        );
        assert_eq!(tracker.take_period(), None);
    }

    #[test]
    fn per_step_moments_cover_every_step_of_every_env() {
        let mut tracker = EpisodeTracker::new(2, &terms());
        let none = [false, false];
        // Term 0 takes 1, 3, 5, 7 over two steps of two envs; term 1 is constant.
        tracker.record(&[0.0, 0.0], &[1.0, 3.0, 2.0, 2.0], &none, &none);
        tracker.record(&[0.0, 0.0], &[5.0, 7.0, 2.0, 2.0], &[true, false], &none);
        let moments = tracker.take_steps();
        assert_eq!(moments.len(), 2);
        assert_eq!(moments[0].mean, 4.0);
        assert!((moments[0].std - 5.0f64.sqrt()).abs() < 1e-12);
        assert_eq!(
            moments[1],
            StepMoments {
                mean: 2.0,
                std: 0.0
            }
        );
        assert_eq!(tracker.take_steps(), vec![], "a new period starts empty");
    }
}
