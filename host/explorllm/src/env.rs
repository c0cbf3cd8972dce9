//! One environment as the agent sees it: simulator + detector + perception,
//! with the goal, the last action and the policy state kept up to date.
//!
//! The environment also keeps the miss memory of
//! [`AgentObservation::missed`](explorllm_api::AgentObservation::missed)
//! (not the paper's observation): per object slot the residual of the last
//! suction attempt aimed at it that did not attach, forgotten for every
//! slot when a pick attaches, when a held letter is placed and at reset. It is written into
//! the observation when the perception gives the observation a `missed`
//! field (`[perception.settings] miss_memory = true`); otherwise that field
//! stays empty and the observation is the paper's.

use std::sync::Arc;

use explorllm_api::{
    Detector, Goal, LastAction, ObjectKind, PolicyState, Primitive, RESIDUAL_PX, SimBackend,
    SimObservation, StepError, StepResult, TaskConfig, TaskKind,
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
    /// The miss memory: per slot the residual, in the action's `[-1, 1]`
    /// units, of the last pick aimed at it that did not attach since the
    /// last attached pick, place or reset.
    missed: Vec<Option<(f32, f32)>>,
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
            missed: Vec::new(),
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
        self.missed.clear();
        self.perceived = self.perceive(Goal::default())?;
        self.goal = self
            .perception
            .interpret(&self.obs.instruction, &self.perceived.objects)
            .map_err(|e| Error::plugin("interpreting the instruction", e))?;
        self.apply_goal();
        self.apply_missed();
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

    /// Updates the miss memory after step `s` (called while `self.obs` is
    /// still the observation the step acted on): a suction attempt (a pick
    /// with an empty cup) that did not attach remembers its residual for the
    /// object it was aimed at; an attached pick or a place of a held letter
    /// forgets every slot. A wrong primitive (a pick while holding, a place
    /// with an empty cup) changes nothing in the scene and nothing here.
    fn remember(&mut self, s: &EnvStep) {
        let holding = self.obs.holding.is_some();
        match s.decoded.primitive {
            Primitive::Pick if holding => {}
            Primitive::Place if !holding => {}
            Primitive::Pick if !s.result.info.attached => {
                let slot = s.decoded.object as usize;
                if self.missed.len() <= slot {
                    self.missed.resize(slot + 1, None);
                }
                let r = s.decoded.residual;
                self.missed[slot] = Some((r.x / RESIDUAL_PX, r.y / RESIDUAL_PX));
            }
            Primitive::Pick | Primitive::Place => self.missed.clear(),
        }
    }

    /// Writes the miss memory into the observation, when the perception
    /// gave it a `missed` field. A masked slot's values stay 0, as its other
    /// fields are (the memory itself is kept).
    fn apply_missed(&mut self) {
        let agent = &mut self.perceived.agent;
        for (slot, v) in agent.missed.chunks_exact_mut(3).enumerate() {
            let present = agent.present.get(slot).is_some_and(|p| *p > 0.5);
            v.copy_from_slice(&match self.missed.get(slot).copied().flatten() {
                Some((x, y)) if present => [1.0, x, y],
                _ => [0.0; 3],
            });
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
        self.remember(&s);
        self.obs = s.result.observation.clone();
        self.perceived = self.perceive(self.goal)?;
        self.apply_goal();
        self.apply_missed();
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

#[cfg(test)]
mod tests {
    use std::collections::VecDeque;

    use explorllm_api::{
        BBox, Detection, ObjectTruth, PluginError, PluginInfo, Point, RgbdImage, SimAction,
        StepInfo,
    };
    use explorllm_perception::ObservationSettings;

    use super::*;
    use crate::perception::DefaultPerception;

    const SIDE: u32 = 64;

    /// A simulator whose picks attach as a script says; a place drops what
    /// is held. The scene is two letters and a bowl that never move.
    struct Scripted {
        attach: VecDeque<bool>,
        holding: Option<u32>,
        step: u32,
    }

    fn object(label: &str, kind: ObjectKind, x: f32, y: f32) -> ObjectTruth {
        let mut words = label.split(' ');
        let color = words.next().unwrap_or_default().to_string();
        ObjectTruth {
            label: label.into(),
            kind,
            name: words.next_back().unwrap_or_default().to_string(),
            color,
            centre: Point { x, y },
            bbox: BBox {
                min: Point {
                    x: x - 5.0,
                    y: y - 5.0,
                },
                max: Point {
                    x: x + 5.0,
                    y: y + 5.0,
                },
            },
            position: [0.0; 3],
            in_hand: false,
        }
    }

    impl Scripted {
        fn scene(&self) -> SimObservation {
            let px = (SIDE * SIDE) as usize;
            SimObservation {
                image: RgbdImage {
                    width: SIDE,
                    height: SIDE,
                    rgb: vec![0; 3 * px],
                    depth: vec![0.0; px],
                },
                mask: vec![0; px],
                objects: vec![
                    object("blue letter O", ObjectKind::Letter, 20.0, 20.0),
                    object("green letter A", ObjectKind::Letter, 44.0, 20.0),
                    object("red bowl", ObjectKind::Bowl, 32.0, 46.0),
                ],
                holding: self.holding,
                instruction: "Pick the blue letter O and place it in the red bowl".into(),
                goal: Goal {
                    pick: Some(0),
                    place: Some(2),
                },
                step: self.step,
            }
        }
    }

    impl SimBackend for Scripted {
        fn info(&self) -> PluginInfo {
            PluginInfo {
                name: "scripted".into(),
                version: "0".into(),
                description: "picks attach as scripted".into(),
            }
        }

        fn reset(&mut self, _seed: u64, _task: &TaskConfig) -> Result<SimObservation, PluginError> {
            self.holding = None;
            self.step = 0;
            Ok(self.scene())
        }

        fn step(&mut self, action: &SimAction) -> Result<StepResult, PluginError> {
            self.step += 1;
            let attached = match action.primitive {
                Primitive::Pick => self.attach.pop_front().unwrap_or(false),
                Primitive::Place => {
                    self.holding = None;
                    false
                }
            };
            if attached {
                self.holding = Some(0);
            }
            Ok(StepResult {
                observation: self.scene(),
                info: StepInfo {
                    attached,
                    ..Default::default()
                },
                ..Default::default()
            })
        }
    }

    /// Detects every object at its true centre.
    struct Truth;

    impl Detector for Truth {
        fn info(&self) -> PluginInfo {
            PluginInfo {
                name: "truth".into(),
                version: "0".into(),
                description: "true centres".into(),
            }
        }

        fn detect(
            &mut self,
            obs: &SimObservation,
            _labels: &[String],
        ) -> Result<Vec<Detection>, PluginError> {
            Ok(obs
                .objects
                .iter()
                .map(|o| Detection {
                    label: o.label.clone(),
                    bbox: o.bbox,
                    centre: o.centre,
                    score: 1.0,
                })
                .collect())
        }
    }

    fn env(miss_memory: bool, attach: &[bool]) -> Env {
        let sim = Scripted {
            attach: attach.iter().copied().collect(),
            holding: None,
            step: 0,
        };
        let settings = ObservationSettings {
            miss_memory,
            ..Default::default()
        };
        let mut e = Env::new(
            Box::new(sim),
            Box::new(Truth),
            None,
            Box::new(DefaultPerception::new(settings)),
            TaskConfig {
                task: TaskKind::ShortHorizon,
                init: explorllm_api::InitMode::NoOverlap,
                colors: explorllm_api::Split::Seen,
                letters: explorllm_api::Split::Seen,
                max_steps: 20,
            },
        );
        e.reset(1).unwrap();
        e
    }

    /// A 9-D action: pick (or place) object `object` at residual `(x, y)`.
    fn act(place: bool, object: usize, x: f32, y: f32) -> Vec<f32> {
        let mut a = vec![-1.0; explorllm_api::ACTION_DIM];
        a[0] = if place { 1.0 } else { -1.0 };
        a[1 + object] = 1.0;
        a[7] = x;
        a[8] = y;
        a
    }

    /// The observation's memory as (flag, x, y) per slot, for the first 3.
    fn memory(e: &Env) -> Vec<[f32; 3]> {
        e.perceived().agent.missed[..9]
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect()
    }

    #[test]
    fn a_missed_pick_is_remembered_until_a_pick_attaches_or_a_held_letter_is_placed() {
        let none = [0.0; 3];
        let mut e = env(true, &[false, false, false, true, false]);
        assert_eq!(
            e.perceived().agent.missed,
            vec![0.0; 18],
            "reset: all clear"
        );
        // A miss on the green A: its slot remembers the residual.
        let s = e.step(&act(false, 1, 0.5, -0.25)).unwrap();
        assert!(!s.result.info.attached && s.decoded.object == 1);
        assert_eq!(memory(&e), vec![none, [1.0, 0.5, -0.25], none]);
        // A miss on the O beside it, with a residual beyond the range: it
        // is remembered as executed (clipped to 1).
        e.step(&act(false, 0, -1.5, 0.75)).unwrap();
        assert_eq!(memory(&e), vec![[1.0, -1.0, 0.75], [1.0, 0.5, -0.25], none]);
        // Another miss on the A replaces its residual.
        e.step(&act(false, 1, 0.125, 0.375)).unwrap();
        assert_eq!(
            memory(&e),
            vec![[1.0, -1.0, 0.75], [1.0, 0.125, 0.375], none]
        );
        assert!(e.perceived().agent.missed[9..].iter().all(|v| *v == 0.0));
        // A pick that attaches forgets every slot.
        assert!(
            e.step(&act(false, 0, 0.0, 0.0))
                .unwrap()
                .result
                .info
                .attached
        );
        assert_eq!(e.perceived().agent.missed, vec![0.0; 18]);
        // A pick while holding is a wrong primitive, not a suction attempt:
        // nothing is remembered.
        assert!(
            !e.step(&act(false, 1, 0.5, 0.5))
                .unwrap()
                .result
                .info
                .attached
        );
        assert_eq!(e.perceived().agent.missed, vec![0.0; 18]);
        // A place of the held letter, then a new miss; a place with an
        // empty cup changes nothing in the scene and keeps the memory.
        e.step(&act(true, 2, 0.0, 0.0)).unwrap();
        e.step(&act(false, 1, 0.5, 0.5)).unwrap();
        assert_eq!(memory(&e)[1], [1.0, 0.5, 0.5]);
        e.step(&act(true, 2, 0.0, 0.0)).unwrap();
        assert_eq!(memory(&e)[1], [1.0, 0.5, 0.5]);
        // A reset forgets.
        e.reset(2).unwrap();
        assert_eq!(e.perceived().agent.missed, vec![0.0; 18]);
    }

    #[test]
    fn without_the_setting_the_observation_has_no_memory() {
        let mut on = env(true, &[false]);
        let mut off = env(false, &[false]);
        assert!(off.perceived().agent.missed.is_empty());
        on.step(&act(false, 1, 0.5, -0.25)).unwrap();
        off.step(&act(false, 1, 0.5, -0.25)).unwrap();
        assert!(off.perceived().agent.missed.is_empty());
        // Everything else is the same observation.
        let mut a = on.perceived().agent.clone();
        a.missed.clear();
        assert_eq!(a, off.perceived().agent);
    }
}
