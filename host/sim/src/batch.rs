//! Many environments stepped at once on worker threads.

use crate::config::SimSettings;
use crate::error::SimError;
use crate::tabletop::RapierTabletop;
use explorllm_api::{SimAction, SimObservation, StepResult, TaskConfig};
use rayon::prelude::*;

/// A batch of independent [`RapierTabletop`]s on a thread pool of its own.
/// Each environment stays deterministic; the batch only runs them side by side.
pub struct TabletopBatch {
    envs: Vec<RapierTabletop>,
    pool: rayon::ThreadPool,
}

impl std::fmt::Debug for TabletopBatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TabletopBatch")
            .field("envs", &self.envs.len())
            .field("threads", &self.pool.current_num_threads())
            .finish()
    }
}

impl TabletopBatch {
    /// `n` environments with `settings`, stepped on `threads` worker threads.
    pub fn new(
        n: usize,
        threads: usize,
        settings: &SimSettings,
    ) -> Result<TabletopBatch, SimError> {
        if n == 0 || threads == 0 {
            return Err(SimError::Settings(
                "a batch needs at least one environment and one thread".into(),
            ));
        }
        let envs = (0..n)
            .map(|_| RapierTabletop::with_settings(settings.clone()))
            .collect::<Result<Vec<_>, _>>()?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| {
                SimError::Settings(format!("cannot start {threads} worker threads: {e}"))
            })?;
        Ok(TabletopBatch { envs, pool })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// True when the batch has no environments (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The environments, e.g. to read one's camera.
    pub fn envs(&self) -> &[RapierTabletop] {
        &self.envs
    }

    /// Resets environment `i` with `seeds[i]`, all in parallel.
    pub fn reset_all(
        &mut self,
        seeds: &[u64],
        task: &TaskConfig,
    ) -> Vec<Result<SimObservation, SimError>> {
        if seeds.len() != self.envs.len() {
            return vec![Err(SimError::Task(format!(
                "{} seeds for {} environments",
                seeds.len(),
                self.envs.len()
            )))];
        }
        let envs = &mut self.envs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(seeds.par_iter())
                .map(|(e, s)| e.reset_episode(*s, task))
                .collect()
        })
    }

    /// Resets environment `i` alone (on the calling thread).
    pub fn reset_one(
        &mut self,
        i: usize,
        seed: u64,
        task: &TaskConfig,
    ) -> Result<SimObservation, SimError> {
        let n = self.envs.len();
        self.envs
            .get_mut(i)
            .ok_or_else(|| SimError::Task(format!("environment {i} of {n} does not exist")))?
            .reset_episode(seed, task)
    }

    /// Steps environment `i` with `actions[i]`, all in parallel.
    pub fn step_all(&mut self, actions: &[SimAction]) -> Vec<Result<StepResult, SimError>> {
        if actions.len() != self.envs.len() {
            return vec![Err(SimError::Task(format!(
                "{} actions for {} environments",
                actions.len(),
                self.envs.len()
            )))];
        }
        let envs = &mut self.envs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(actions.par_iter())
                .map(|(e, a)| e.step_episode(a))
                .collect()
        })
    }
}
