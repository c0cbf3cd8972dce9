//! Plain data types shared by every plugin kind. Each mirrors a WIT record
//! of the same name in `wit/explorllm-plugin.wit`.

use serde::{Deserialize, Serialize};

/// The kind of a plugin: one per WIT world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PluginKind {
    /// World `sim-backend`.
    SimBackend,
    /// World `object-detector`.
    ObjectDetector,
    /// World `exploration-policy`.
    ExplorationPolicy,
    /// World `rl-algorithm`.
    RlAlgorithm,
}

impl PluginKind {
    /// All kinds, in the order the CLI lists them.
    pub const ALL: [PluginKind; 4] = [
        PluginKind::SimBackend,
        PluginKind::ObjectDetector,
        PluginKind::ExplorationPolicy,
        PluginKind::RlAlgorithm,
    ];

    /// The WIT world name of this kind.
    pub fn world(self) -> &'static str {
        match self {
            PluginKind::SimBackend => "sim-backend",
            PluginKind::ObjectDetector => "object-detector",
            PluginKind::ExplorationPolicy => "exploration-policy",
            PluginKind::RlAlgorithm => "rl-algorithm",
        }
    }
}

impl std::fmt::Display for PluginKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.world())
    }
}

/// What a plugin says about itself (WIT `plugin-info`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PluginInfo {
    /// Short name, e.g. `rapier-tabletop`.
    pub name: String,
    /// The plugin's own version (semver), not the WIT version.
    pub version: String,
    /// One line for `explorllm plugins list`.
    pub description: String,
}

/// A point in image pixel coordinates (`x` column, `y` row) — WIT `point`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// Column, left to right.
    pub x: f32,
    /// Row, top to bottom.
    pub y: f32,
}

/// An axis-aligned box in pixel coordinates, `min` inclusive and `max`
/// exclusive — WIT `bbox`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BBox {
    /// Top-left corner.
    pub min: Point,
    /// Bottom-right corner.
    pub max: Point,
}

/// A top-down RGB-D image (WIT `rgbd-image`), row-major.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RgbdImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height × 3` bytes, RGB per pixel.
    pub rgb: Vec<u8>,
    /// `width × height` heights above the table surface, metres.
    pub depth: Vec<f32>,
}

impl RgbdImage {
    /// Number of pixels (saturating: a declared size too large to count is
    /// `usize::MAX`, which no buffer matches).
    pub fn len(&self) -> usize {
        (self.width as usize).saturating_mul(self.height as usize)
    }

    /// True when the image has no pixels.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Checks that the buffers match the stated size; returns what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.len();
        // Checked: a guest may declare u32::MAX x u32::MAX, whose byte count
        // overflows usize (found by tests/tests/fuzz_boundary.rs).
        if n.checked_mul(3) != Some(self.rgb.len()) {
            return Err(format!(
                "rgb has {} bytes, a {}x{} image needs {}",
                self.rgb.len(),
                self.width,
                self.height,
                u128::from(self.width) * u128::from(self.height) * 3
            ));
        }
        if self.depth.len() != n {
            return Err(format!(
                "depth has {} values, a {}x{} image needs {}",
                self.depth.len(),
                self.width,
                self.height,
                n
            ));
        }
        Ok(())
    }
}

/// Pick or place (WIT `primitive`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Primitive {
    /// Move above the point, descend until contact, suction on, lift.
    Pick,
    /// Move above the point, descend until contact or floor height, release.
    Place,
}

/// Whether an object is a letter or a bowl (WIT `object-kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObjectKind {
    /// A dynamic letter (Ravens kitting mesh).
    Letter,
    /// A bowl fixed to the table.
    Bowl,
}

/// Which task an episode is (WIT `task-kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TaskKind {
    /// "Pick the {letter} and place it in the {color} bowl".
    ShortHorizon,
    /// "Put all letters in the bowl of the corresponding color".
    LongHorizon,
}

/// How objects are placed at reset (WIT `init-mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitMode {
    /// NO: letters and bowls never overlap.
    NoOverlap,
    /// AO: overlaps allowed; letters may start on or in bowls.
    AllowOverlap,
}

/// Seen (training) or unseen (generalisation test) split (WIT `split`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Split {
    /// The split used in training.
    Seen,
    /// Held out for evaluation.
    Unseen,
}

/// The task an episode runs (WIT `task-config`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskConfig {
    /// Short or long horizon.
    pub task: TaskKind,
    /// NO or AO start.
    pub init: InitMode,
    /// Colour set: seen (yellow, green, blue) or unseen (cyan, orange, pink).
    pub colors: Split,
    /// Letter set: seen (O, R, V) or unseen (T, G, ...).
    pub letters: Split,
    /// Steps after which the episode is truncated.
    pub max_steps: u32,
}

/// Ground truth for one object, as the simulator knows it (WIT `object-truth`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectTruth {
    /// Full label, e.g. `"blue letter O"` or `"yellow bowl"`.
    pub label: String,
    /// Letter or bowl.
    pub kind: ObjectKind,
    /// The letter (`"O"`) or `"bowl"`.
    pub name: String,
    /// Colour name, e.g. `"blue"`.
    pub color: String,
    /// Centre in image pixels (centroid of the visible footprint).
    pub centre: Point,
    /// Bounding box of the visible footprint in pixels.
    pub bbox: BBox,
    /// World position of the body origin, metres.
    pub position: [f32; 3],
    /// True while the object hangs from the suction cup.
    pub in_hand: bool,
}

/// What the simulator returns after reset and each step (WIT `sim-observation`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SimObservation {
    /// The top-down RGB-D frame.
    pub image: RgbdImage,
    /// Object-id mask, one byte per pixel: 0 = table, `i + 1` = `objects[i]`.
    /// Ground truth: only the ground-truth detector and tests may read it.
    pub mask: Vec<u8>,
    /// Ground truth of every object, in the task's fixed order.
    pub objects: Vec<ObjectTruth>,
    /// Index of the object in the suction cup, if any.
    pub holding: Option<u32>,
    /// The instruction of this episode, as text.
    pub instruction: String,
    /// The goal behind the instruction (indices into `objects`).
    pub goal: Goal,
    /// Steps taken in this episode.
    pub step: u32,
}

/// Goal of a short-horizon episode: which object to pick and where to place
/// it (WIT `goal`). Both are `None` for the long-horizon task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Goal {
    /// Index of the letter to pick.
    pub pick: Option<u32>,
    /// Index of the bowl to place it in.
    pub place: Option<u32>,
}

/// One primitive for the simulator (WIT `sim-action`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimAction {
    /// Pick or place.
    pub primitive: Primitive,
    /// Where, in image pixels. Outside the workspace it is clipped and flagged.
    pub position: Point,
}

/// How a step went wrong, if it did (WIT `step-error`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StepError {
    /// The step did what the goal asked, or was neutral.
    #[default]
    None,
    /// Right primitive and object, but the pick did not attach or the place missed.
    LowLevel,
    /// Wrong primitive or wrong object.
    HighLevel,
}

/// Everything a step reports besides the observation (WIT `step-info`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StepInfo {
    /// The shaped dense reward of this step (also in `StepResult::reward`).
    pub shaped_reward: f32,
    /// The sparse reward: 1 on the step that completes the task, else 0.
    pub sparse_reward: f32,
    /// True when the task is complete.
    pub success: bool,
    /// Error classification of this step.
    pub error: StepError,
    /// True when the action position was outside the workspace and clipped.
    pub clipped: bool,
    /// True when a pick attached an object.
    pub attached: bool,
    /// Backend-specific numbers (e.g. physics substeps).
    pub metrics: Vec<Metric>,
}

/// Result of one simulator step (WIT `step-result`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StepResult {
    /// The next observation.
    pub observation: SimObservation,
    /// The reward the learner is trained on (the shaped reward by default).
    pub reward: f32,
    /// The episode ended: success (or an unrecoverable state).
    pub terminated: bool,
    /// The episode hit its step limit.
    pub truncated: bool,
    /// Reward terms, success and error classification.
    pub info: StepInfo,
}

/// A named number (WIT `metric`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    /// Name, e.g. `critic_loss`.
    pub name: String,
    /// Value.
    pub value: f64,
}

impl Metric {
    /// Shorthand constructor.
    pub fn new(name: impl Into<String>, value: f64) -> Self {
        Metric {
            name: name.into(),
            value,
        }
    }
}

/// One detection (WIT `detection`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// The wanted label this detection answers.
    pub label: String,
    /// Bounding box in pixels.
    pub bbox: BBox,
    /// Centre in pixels: the point crops are centred on.
    pub centre: Point,
    /// Confidence in `[0, 1]`.
    pub score: f32,
}

/// One object as an exploration policy sees it (WIT `policy-object`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyObject {
    /// Full label, e.g. `"blue letter O"`.
    pub label: String,
    /// Letter or bowl.
    pub kind: ObjectKind,
    /// The letter or `"bowl"`.
    pub name: String,
    /// Colour name.
    pub color: String,
    /// Detected centre in pixels.
    pub centre: Point,
    /// Detected box in pixels.
    pub bbox: BBox,
    /// False when the detector did not find this object (masked slot).
    pub present: bool,
}

/// The outcome of the previous action, as the policy is told (WIT `last-action`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LastAction {
    /// The primitive taken.
    pub primitive: Primitive,
    /// The object index acted on.
    pub object: u32,
    /// True when it did what it aimed at (attached, or placed in a bowl).
    pub succeeded: bool,
}

/// The state an exploration policy reasons over (WIT `policy-state`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyState {
    /// Task of the episode.
    pub task: TaskKind,
    /// The instruction text.
    pub instruction: String,
    /// Interpreted goal (short horizon); `None`s for the long-horizon task.
    pub goal: Goal,
    /// The objects, in the observation's fixed order.
    pub objects: Vec<PolicyObject>,
    /// Index of the object in the gripper.
    pub holding: Option<u32>,
    /// The previous action and whether it succeeded.
    pub last_action: Option<LastAction>,
    /// Steps taken in this episode.
    pub step: u32,
}

/// A high-level decision (WIT `high-level-action`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct HighLevelAction {
    /// Pick or place.
    pub primitive: Primitive,
    /// Index of the object to act on.
    pub object: u32,
}

/// A low-level affordance map over a crop (WIT `affordance-map`): higher =
/// better place to act; the host samples from it. Values must be finite and
/// non-negative; the host rejects or repairs anything else and counts it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct AffordanceMap {
    /// Width in pixels (= crop width).
    pub width: u32,
    /// Height in pixels (= crop height).
    pub height: u32,
    /// `width × height` values, row-major.
    pub values: Vec<f32>,
}

/// The object-centric observation the learner sees (paper §III; WIT
/// `agent-observation`). Slot `i` is object `i` of the task's fixed order.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct AgentObservation {
    /// Number of object slots (normally [`crate::NUM_OBJECTS`]).
    pub num_objects: u32,
    /// Crop side in crop pixels (normally [`crate::CROP_SIZE`]). A crop pixel
    /// is one image pixel, or the mean of an `s × s` block of them when the
    /// perception is set to `crop_scale = s`.
    pub crop_size: u32,
    /// `num_objects × crop_size × crop_size × 4` values, layout
    /// `[object][row][column][channel]`; channels R, G, B in `[0, 1]` and
    /// height above the table divided by 0.15 m (the workspace height), clipped to `[0, 1]`.
    pub crops: Vec<f32>,
    /// `num_objects × 2` detected centres, normalised to `[0, 1]` by image width and height.
    pub centres: Vec<f32>,
    /// `num_objects` flags: 1 for the object in the gripper.
    pub in_hand: Vec<f32>,
    /// `num_objects × 2` goal flags: (is the object to pick, is the place target).
    pub goal: Vec<f32>,
    /// `num_objects` object indices scaled to `[0, 1]` (`i / (num_objects - 1)`).
    pub index: Vec<f32>,
    /// `num_objects` flags: 1 = detected, 0 = masked slot (its other fields are zero).
    pub present: Vec<f32>,
    /// The miss memory, an opt-in addition that is not the paper's
    /// observation: empty when it is off (the default, and the paper), or
    /// `num_objects × 3` values, per slot `(missed, x, y)`: `missed` is 1
    /// when the last pick aimed at this object in the current scene did not
    /// attach and 0 otherwise, and `x`, `y` are that pick's residual in the
    /// action's `[-1, 1]` units (0 when `missed` is 0). Every slot is
    /// cleared when a pick attaches, when a held letter is placed and at
    /// reset; a wrong primitive (a pick while holding, a place with an empty
    /// cup) leaves the memory as it is, as it leaves the scene.
    /// Why: a failed suction leaves the scene, and so the rest of the
    /// observation, unchanged, and a deterministic actor then repeats the
    /// missed pick; with the memory it can learn to try elsewhere. Set by
    /// `[perception.settings] miss_memory = true` in an experiment config.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missed: Vec<f32>,
}

/// One transition for the learner (WIT `transition`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    /// Observation before the action.
    pub observation: AgentObservation,
    /// The action taken, in SAC's [`crate::ACTION_DIM`]-D encoding (also for
    /// exploration actions, which are stored through the inverse mapping).
    pub action: Vec<f32>,
    /// Reward received.
    pub reward: f32,
    /// Observation after the action.
    pub next_observation: AgentObservation,
    /// The episode ended in a terminal state (no bootstrapping).
    pub terminated: bool,
    /// The episode was cut by the step limit (bootstrapping continues).
    pub truncated: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Found by the boundary fuzz test: a guest declaring a
    /// u32::MAX x u32::MAX image made `validate` overflow (a panic in debug
    /// builds) instead of refusing it.
    #[test]
    fn huge_declared_sizes_are_refused_not_overflowed() {
        let img = RgbdImage {
            width: u32::MAX,
            height: u32::MAX,
            rgb: vec![],
            depth: vec![],
        };
        let e = img.validate().unwrap_err();
        assert!(e.contains("55340232195358851075"), "{e}");
        let ok = RgbdImage {
            width: 2,
            height: 1,
            rgb: vec![0; 6],
            depth: vec![0.0; 2],
        };
        assert_eq!(ok.validate(), Ok(()));
    }
}
