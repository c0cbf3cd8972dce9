//! `GridSim`: a trivial, exact tabletop for tests and examples.
//!
//! The table is a small top-down image. Letters are filled squares, bowls
//! are square rings; a pick attaches the letter under the point, a place
//! puts the held letter down with its centre at the point. There is no
//! physics: everything is integer pixels, so results are bit-identical on
//! every target. Rewards follow the shape of the research code's short-task
//! reward (DESIGN.md §3) with the same constants.

use crate::SplitMix64;
use explorllm_api::{
    BBox, Goal, ObjectKind, ObjectTruth, PluginError, PluginInfo, Point, Primitive, RgbdImage,
    SimAction, SimBackend, SimObservation, Split, StepError, StepInfo, StepResult, TaskConfig,
    TaskKind,
};

/// Side of the square image, pixels.
const SIZE: u32 = 96;
/// The scene is laid out on a `CELLS × CELLS` grid, one object per cell.
const CELLS: u32 = 6;
/// Side of a letter's square footprint, pixels.
const LETTER_PX: u32 = 6;
/// Side of a bowl's square footprint, pixels (its ring is [`BOWL_RIM_PX`] wide).
const BOWL_PX: u32 = 12;
/// Width of a bowl's rim, pixels.
const BOWL_RIM_PX: u32 = 2;
/// Height of a letter's top and of a bowl's rim above the table, metres.
pub const GRID_OBJECT_HEIGHT_M: [f32; 2] = [0.02, 0.01];
/// Colour of the bare table.
const TABLE_RGB: [u8; 3] = [200, 200, 200];
/// Colours by name: the seen split first, then the unseen one (DESIGN.md §3).
pub const GRID_PALETTE: [(&str, [u8; 3]); 6] = [
    ("yellow", [230, 200, 40]),
    ("green", [40, 170, 70]),
    ("blue", [40, 90, 220]),
    ("cyan", [40, 210, 220]),
    ("orange", [240, 130, 30]),
    ("pink", [240, 120, 180]),
];
/// Letters of the seen and unseen splits (DESIGN.md §3).
const LETTERS: [[&str; 3]; 2] = [["O", "R", "V"], ["T", "G", "E"]];
/// Workspace bounds in metres (DESIGN.md §3), for the `position` field.
const WORKSPACE_X: (f32, f32) = (-0.3, 0.3);
const WORKSPACE_Y: (f32, f32) = (-0.8, -0.2);
/// Penalty for a pick that attaches nothing (research code).
const FAILED_PICK_PENALTY: f32 = -0.1;
/// Penalty for the wrong primitive (research code gives up to −0.2).
const WRONG_PRIMITIVE_PENALTY: f32 = -0.2;
/// Scale of the place penalty −0.2·min(d/100, 1)² (research code).
const PLACE_PENALTY: f32 = -0.2;

#[derive(Debug, Clone)]
struct Object {
    kind: ObjectKind,
    name: String,
    color: usize,
    /// Top-left corner of the footprint, pixels.
    x: i32,
    y: i32,
}

impl Object {
    fn side(&self) -> i32 {
        match self.kind {
            ObjectKind::Letter => LETTER_PX as i32,
            ObjectKind::Bowl => BOWL_PX as i32,
        }
    }

    fn centre(&self) -> Point {
        let h = self.side() as f32 / 2.0;
        Point {
            x: self.x as f32 + h,
            y: self.y as f32 + h,
        }
    }

    fn contains(&self, p: Point) -> bool {
        let s = self.side() as f32;
        p.x >= self.x as f32
            && p.x < self.x as f32 + s
            && p.y >= self.y as f32
            && p.y < self.y as f32 + s
    }

    fn label(&self) -> String {
        let colour = GRID_PALETTE[self.color].0;
        match self.kind {
            ObjectKind::Letter => format!("{colour} letter {}", self.name),
            ObjectKind::Bowl => format!("{colour} bowl"),
        }
    }
}

/// The grid-world backend. Create with `GridSim::default()`, then `reset`.
#[derive(Debug, Clone, Default)]
pub struct GridSim {
    objects: Vec<Object>,
    holding: Option<u32>,
    task: Option<TaskConfig>,
    goal: Goal,
    step: u32,
    done: bool,
}

impl GridSim {
    fn in_bowl(&self, letter: usize, bowl: usize) -> bool {
        self.objects[bowl].contains(self.objects[letter].centre())
            && self.holding != Some(letter as u32)
    }

    fn success(&self) -> bool {
        match self.task.as_ref().map(|t| t.task) {
            Some(TaskKind::ShortHorizon) => match (self.goal.pick, self.goal.place) {
                (Some(p), Some(b)) => self.in_bowl(p as usize, b as usize),
                _ => false,
            },
            Some(TaskKind::LongHorizon) => (0..3).all(|l| {
                (3..6).any(|b| self.objects[b].color == self.objects[l].color && self.in_bowl(l, b))
            }),
            None => false,
        }
    }

    fn instruction(&self) -> String {
        match (
            self.task.as_ref().map(|t| t.task),
            self.goal.pick,
            self.goal.place,
        ) {
            (Some(TaskKind::ShortHorizon), Some(p), Some(b)) => format!(
                "pick the {} and place it in the {}",
                self.objects[p as usize].label(),
                self.objects[b as usize].label()
            ),
            _ => "put all letters in the bowl of the corresponding color".to_string(),
        }
    }

    fn observe(&self) -> SimObservation {
        let n = (SIZE * SIZE) as usize;
        let mut rgb = Vec::with_capacity(n * 3);
        for _ in 0..n {
            rgb.extend_from_slice(&TABLE_RGB);
        }
        let mut depth = vec![0.0f32; n];
        let mut mask = vec![0u8; n];
        // Bowls first, letters on top of them; the held letter is not drawn.
        let order = (3..6).chain(0..3);
        for i in order {
            if self.holding == Some(i as u32) {
                continue;
            }
            let o = &self.objects[i];
            let side = o.side();
            let height = GRID_OBJECT_HEIGHT_M[usize::from(o.kind == ObjectKind::Bowl)];
            for dy in 0..side {
                for dx in 0..side {
                    if o.kind == ObjectKind::Bowl {
                        let rim = BOWL_RIM_PX as i32;
                        let inner = dx >= rim && dx < side - rim && dy >= rim && dy < side - rim;
                        if inner {
                            continue;
                        }
                    }
                    let (px, py) = (o.x + dx, o.y + dy);
                    if px < 0 || py < 0 || px >= SIZE as i32 || py >= SIZE as i32 {
                        continue;
                    }
                    let k = (py as u32 * SIZE + px as u32) as usize;
                    rgb[k * 3..k * 3 + 3].copy_from_slice(&GRID_PALETTE[o.color].1);
                    depth[k] = height;
                    mask[k] = i as u8 + 1;
                }
            }
        }
        let objects = (0..self.objects.len())
            .map(|i| self.truth(i, &mask))
            .collect();
        SimObservation {
            image: RgbdImage {
                width: SIZE,
                height: SIZE,
                rgb,
                depth,
            },
            mask,
            objects,
            holding: self.holding,
            instruction: self.instruction(),
            goal: self.goal,
            step: self.step,
        }
    }

    fn truth(&self, i: usize, mask: &[u8]) -> ObjectTruth {
        let o = &self.objects[i];
        let (mut sx, mut sy, mut count) = (0.0f64, 0.0f64, 0u32);
        let (mut min, mut max) = (
            Point {
                x: f32::MAX,
                y: f32::MAX,
            },
            Point {
                x: f32::MIN,
                y: f32::MIN,
            },
        );
        for (k, &m) in mask.iter().enumerate() {
            if m as usize == i + 1 {
                let (x, y) = ((k as u32 % SIZE) as f32, (k as u32 / SIZE) as f32);
                sx += x as f64 + 0.5;
                sy += y as f64 + 0.5;
                count += 1;
                min = Point {
                    x: min.x.min(x),
                    y: min.y.min(y),
                };
                max = Point {
                    x: max.x.max(x + 1.0),
                    y: max.y.max(y + 1.0),
                };
            }
        }
        let (centre, bbox) = if count == 0 {
            let c = o.centre();
            (c, BBox { min: c, max: c })
        } else {
            let c = Point {
                x: (sx / count as f64) as f32,
                y: (sy / count as f64) as f32,
            };
            (c, BBox { min, max })
        };
        let c = o.centre();
        let position = [
            WORKSPACE_X.0 + c.x / SIZE as f32 * (WORKSPACE_X.1 - WORKSPACE_X.0),
            WORKSPACE_Y.1 - c.y / SIZE as f32 * (WORKSPACE_Y.1 - WORKSPACE_Y.0),
            GRID_OBJECT_HEIGHT_M[usize::from(o.kind == ObjectKind::Bowl)],
        ];
        ObjectTruth {
            label: o.label(),
            kind: o.kind,
            name: o.name.clone(),
            color: GRID_PALETTE[o.color].0.to_string(),
            centre,
            bbox,
            position,
            in_hand: self.holding == Some(i as u32),
        }
    }
}

impl SimBackend for GridSim {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "grid-sim".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "trivial exact grid tabletop: square letters and bowls, no physics".into(),
        }
    }

    fn reset(&mut self, seed: u64, task: &TaskConfig) -> Result<SimObservation, PluginError> {
        if task.max_steps == 0 {
            return Err(PluginError::InvalidInput(
                "task.max_steps is 0: give the episode at least one step".into(),
            ));
        }
        let mut rng = SplitMix64::new(seed);
        let colour_base = if task.colors == Split::Seen { 0 } else { 3 };
        let letters = LETTERS[usize::from(task.letters == Split::Unseen)];
        // Six distinct cells of the grid, one per object.
        let mut cells: Vec<u32> = (0..CELLS * CELLS).collect();
        for i in 0..6 {
            let j = i + rng.below(CELLS * CELLS - i as u32) as usize;
            cells.swap(i, j);
        }
        // Bowl colours are a permutation of the letter colours.
        let mut bowl_colours = [0usize, 1, 2];
        for i in 0..2 {
            let j = i + rng.below(3 - i as u32) as usize;
            bowl_colours.swap(i, j);
        }
        let cell = SIZE / CELLS;
        self.objects = (0..6)
            .map(|i| {
                let (kind, name, color) = if i < 3 {
                    (ObjectKind::Letter, letters[i].to_string(), colour_base + i)
                } else {
                    (
                        ObjectKind::Bowl,
                        "bowl".to_string(),
                        colour_base + bowl_colours[i - 3],
                    )
                };
                let side = if i < 3 { LETTER_PX } else { BOWL_PX };
                let (cx, cy) = (cells[i] % CELLS, cells[i] / CELLS);
                let slack = cell - side;
                Object {
                    kind,
                    name,
                    color,
                    x: (cx * cell + rng.below(slack + 1)) as i32,
                    y: (cy * cell + rng.below(slack + 1)) as i32,
                }
            })
            .collect();
        self.goal = match task.task {
            TaskKind::ShortHorizon => Goal {
                pick: Some(rng.below(3)),
                place: Some(3 + rng.below(3)),
            },
            TaskKind::LongHorizon => Goal::default(),
        };
        self.holding = None;
        self.task = Some(task.clone());
        self.step = 0;
        self.done = false;
        Ok(self.observe())
    }

    fn step(&mut self, action: &SimAction) -> Result<StepResult, PluginError> {
        let Some(task) = self.task.clone() else {
            return Err(PluginError::InvalidInput(
                "step before reset: call reset first".into(),
            ));
        };
        if self.done {
            return Err(PluginError::InvalidInput(
                "step after the episode ended: call reset to start a new one".into(),
            ));
        }
        let p = action.position;
        if !p.x.is_finite() || !p.y.is_finite() {
            return Err(PluginError::InvalidInput(format!(
                "action position ({}, {}) is not finite",
                p.x, p.y
            )));
        }
        let max = SIZE as f32 - 1e-3;
        let clipped_p = Point {
            x: p.x.clamp(0.0, max),
            y: p.y.clamp(0.0, max),
        };
        let clipped = clipped_p != p;
        self.step += 1;
        let mut info = StepInfo {
            clipped,
            ..StepInfo::default()
        };
        let mut reward = 0.0;
        match (action.primitive, self.holding) {
            (Primitive::Pick, None) => {
                let hit = (0..3).find(|&i| self.objects[i].contains(clipped_p));
                match hit {
                    Some(i) => {
                        self.holding = Some(i as u32);
                        info.attached = true;
                        if self.goal.pick.is_some_and(|g| g as usize != i) {
                            info.error = StepError::HighLevel;
                        }
                    }
                    None => {
                        reward += FAILED_PICK_PENALTY;
                        info.error = StepError::LowLevel;
                    }
                }
            }
            (Primitive::Place, Some(h)) => {
                let o = &mut self.objects[h as usize];
                let half = LETTER_PX as f32 / 2.0;
                o.x = (clipped_p.x - half).round() as i32;
                o.y = (clipped_p.y - half).round() as i32;
                self.holding = None;
                if let Some(b) = self.goal.place {
                    let d = dist(clipped_p, self.objects[b as usize].centre());
                    reward += PLACE_PENALTY * (d / 100.0).min(1.0).powi(2);
                }
            }
            _ => {
                reward += WRONG_PRIMITIVE_PENALTY;
                info.error = StepError::HighLevel;
            }
        }
        let success = self.success();
        if success {
            reward += 1.0;
            info.sparse_reward = 1.0;
        }
        info.success = success;
        info.shaped_reward = reward;
        let truncated = !success && self.step >= task.max_steps;
        self.done = success || truncated;
        Ok(StepResult {
            observation: self.observe(),
            reward,
            terminated: success,
            truncated,
            info,
        })
    }
}

fn dist(a: Point, b: Point) -> f32 {
    ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use explorllm_api::InitMode;

    fn short() -> TaskConfig {
        TaskConfig {
            task: TaskKind::ShortHorizon,
            init: InitMode::NoOverlap,
            colors: Split::Seen,
            letters: Split::Seen,
            max_steps: 10,
        }
    }

    #[test]
    fn picking_the_goal_letter_and_placing_it_in_the_goal_bowl_succeeds() {
        let mut sim = GridSim::default();
        let obs = sim.reset(3, &short()).unwrap();
        let (p, b) = (
            obs.goal.pick.unwrap() as usize,
            obs.goal.place.unwrap() as usize,
        );
        let r = sim
            .step(&SimAction {
                primitive: Primitive::Pick,
                position: obs.objects[p].centre,
            })
            .unwrap();
        assert!(r.info.attached && r.observation.holding == Some(p as u32));
        let r = sim
            .step(&SimAction {
                primitive: Primitive::Place,
                position: obs.objects[b].centre,
            })
            .unwrap();
        assert!(
            r.info.success && r.terminated && r.reward > 0.9,
            "{:?}",
            r.info
        );
    }

    #[test]
    fn a_pick_on_bare_table_fails_with_the_penalty() {
        let mut sim = GridSim::default();
        let obs = sim.reset(5, &short()).unwrap();
        let empty = (0..SIZE * SIZE)
            .find(|&k| obs.mask[k as usize] == 0)
            .unwrap();
        let pos = Point {
            x: (empty % SIZE) as f32 + 0.5,
            y: (empty / SIZE) as f32 + 0.5,
        };
        let r = sim
            .step(&SimAction {
                primitive: Primitive::Pick,
                position: pos,
            })
            .unwrap();
        assert_eq!(r.reward, FAILED_PICK_PENALTY);
        assert_eq!(r.info.error, StepError::LowLevel);
    }

    #[test]
    fn same_seed_same_scene() {
        let a = GridSim::default().reset(11, &short()).unwrap();
        let b = GridSim::default().reset(11, &short()).unwrap();
        assert_eq!(a, b);
        a.image.validate().unwrap();
        assert_ne!(a, GridSim::default().reset(12, &short()).unwrap());
    }
}
