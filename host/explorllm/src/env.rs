//! One environment as the agent sees it: simulator + detector + perception,
//! with the goal, the last action and the policy state kept up to date.

use std::sync::Arc;

use explorllm_api::{
    Detector, Goal, LastAction, ObjectKind, PolicyState, Primitive, SimBackend, SimObservation,
    StepError, StepResult, TaskConfig, TaskKind,
};

use crate::error::{Error, Result};
use crate::perception::{DecodedAction, Perceived, Perception};
use crate::rng::derive_seed;

/// Makes a fresh detector for an episode seed (see
/// [`crate::config::PluginSection::episode_seed_key`]).
pub type DetectorFactory = Arc<dyn Fn(u64) -> Result<Box<dyn Detector>> + Send + Sync>;

/// The outcome of one step.
#[derive(Debug, Clone)]
pub struct EnvStep {
    /// The action as executed.
    pub decoded: DecodedAction,
    /// The simulator's result (next observation, reward, flags, info).
    pub result: StepResult,
}

impl EnvStep {
    /// Whether the step succeeded as its primitive counts success: a pick
    /// that attached, a place without an error (a letter into its bowl).
    pub fn succeeded(&self) -> bool {
        match self.decoded.primitive {
            Primitive::Pick => self.result.info.attached,
            Primitive::Place => self.result.info.error == StepError::None,
        }
    }

    /// Whether the step was a good place.
    pub fn good_place(&self) -> bool {
        self.decoded.primitive == Primitive::Place && self.succeeded()
    }
}

/// Simulator, detector and perception bound together.
pub struct Env {
    sim: Box<dyn SimBackend>,
    detector: Box<dyn Detector>,
    detector_factory: Option<DetectorFactory>,
    perception: Box<dyn Perception>,
    task: TaskConfig,
    obs: SimObservation,
    perceived: Perceived,
    goal: Goal,
    last_action: Option<LastAction>,
}

impl Env {
    /// Binds the parts. With a `detector_factory`, a fresh detector is made
    /// at every reset from the episode seed.
    pub fn new(
        sim: Box<dyn SimBackend>,
        detector: Box<dyn Detector>,
        detector_factory: Option<DetectorFactory>,
        perception: Box<dyn Perception>,
        task: TaskConfig,
    ) -> Self {
        Env {
            sim,
            detector,
            detector_factory,
            perception,
            task,
            obs: SimObservation::default(),
            perceived: Perceived::default(),
            goal: Goal::default(),
            last_action: None,
        }
    }

    /// The task this environment runs.
    pub fn task(&self) -> &TaskConfig {
        &self.task
    }

    /// Changes the task (e.g. the step cap of evaluation episodes).
    pub fn set_task(&mut self, task: TaskConfig) {
        self.task = task;
    }

    /// Starts an episode from `seed`: resets the simulator, detects, and
    /// interprets the instruction into the goal.
    pub fn reset(&mut self, seed: u64) -> Result<()> {
        if let Some(f) = &self.detector_factory {
            self.detector = f(derive_seed(seed, "detector", 0))?;
        }
        self.obs = self
            .sim
            .reset(seed, &self.task)
            .map_err(|e| Error::plugin(format!("sim.reset(seed {seed})"), e))?;
        self.last_action = None;
        self.perceived = self.perceive(Goal::default())?;
        self.goal = self
            .perception
            .interpret(&self.obs.instruction, &self.perceived.objects)
            .map_err(|e| Error::plugin("interpreting the instruction", e))?;
        self.apply_goal();
        Ok(())
    }

    fn perceive(&mut self, goal: Goal) -> Result<Perceived> {
        let labels = self.perception.labels(&self.obs);
        let detections = self.detector.detect(&self.obs, &labels).map_err(|e| {
            Error::plugin(
                format!("detector.detect at episode step {}", self.obs.step),
                e,
            )
        })?;
        self.perception
            .perceive(&self.obs, &detections, goal)
            .map_err(|e| Error::plugin("building the observation", e))
    }

    fn apply_goal(&mut self) {
        let p = &mut self.perceived;
        p.goal = self.goal;
        for slot in 0..p.objects.len() {
            let on = p.objects[slot].present;
            p.agent.goal[slot * 2] = f32::from(on && self.goal.pick == Some(slot as u32));
            p.agent.goal[slot * 2 + 1] = f32::from(on && self.goal.place == Some(slot as u32));
        }
    }

    /// Replaces the goal the observation encodes (the baselines' sub-commands).
    pub fn set_goal(&mut self, goal: Goal) {
        self.goal = goal;
        self.apply_goal();
    }

    /// The goal in force.
    pub fn goal(&self) -> Goal {
        self.goal
    }

    /// Interprets a command over the objects in view (no state change).
    pub fn interpret(&mut self, command: &str) -> Result<Goal> {
        self.perception
            .interpret(command, &self.perceived.objects)
            .map_err(|e| Error::plugin(format!("interpreting `{command}`"), e))
    }

    /// The current perception.
    pub fn perceived(&self) -> &Perceived {
        &self.perceived
    }

    /// The current simulator observation.
    pub fn observation(&self) -> &SimObservation {
        &self.obs
    }

    /// The perception (for the inverse action mapping).
    pub fn perception(&self) -> &dyn Perception {
        self.perception.as_ref()
    }

    /// The state an exploration policy reasons over.
    pub fn policy_state(&self) -> PolicyState {
        PolicyState {
            task: self.task.task,
            instruction: self.obs.instruction.clone(),
            goal: self.goal,
            objects: self.perceived.objects.clone(),
            holding: self.obs.holding,
            last_action: self.last_action,
            step: self.obs.step,
        }
    }

    /// Decodes and executes a 9-D action, then perceives the next frame.
    pub fn step(&mut self, action: &[f32]) -> Result<EnvStep> {
        let decoded = self
            .perception
            .decode(action, &self.perceived)
            .map_err(|e| Error::plugin("decoding the action", e))?;
        let result = self
            .sim
            .step(&decoded.sim)
            .map_err(|e| Error::plugin(format!("sim.step at episode step {}", self.obs.step), e))?;
        let s = EnvStep { decoded, result };
        self.last_action = Some(LastAction {
            primitive: s.decoded.primitive,
            object: s.decoded.object,
            succeeded: s.succeeded(),
        });
        self.obs = s.result.observation.clone();
        self.perceived = self.perceive(self.goal)?;
        self.apply_goal();
        Ok(s)
    }

    /// Inner Monologue's success check, from the detector's view only: the
    /// letter's detected centre lies inside the target bowl's detected box.
    pub fn letter_in_bowl(&self, letter: u32, bowl: u32) -> bool {
        let o = &self.perceived.objects;
        let (Some(l), Some(b)) = (o.get(letter as usize), o.get(bowl as usize)) else {
            return false;
        };
        l.present
            && b.present
            && self.obs.holding != Some(letter)
            && l.centre.x >= b.bbox.min.x
            && l.centre.x < b.bbox.max.x
            && l.centre.y >= b.bbox.min.y
            && l.centre.y < b.bbox.max.y
    }

    /// For the long-horizon task: per slot, true for a letter that the
    /// success check sees in the bowl of its colour.
    pub fn placed_letters(&self) -> Vec<bool> {
        let o = &self.perceived.objects;
        (0..o.len())
            .map(|i| {
                o[i].kind == ObjectKind::Letter
                    && self.task.task == TaskKind::LongHorizon
                    && o.iter().enumerate().any(|(j, b)| {
                        b.kind == ObjectKind::Bowl
                            && b.color == o[i].color
                            && self.letter_in_bowl(i as u32, j as u32)
                    })
            })
            .collect()
    }
}
