//! The state a high-level policy reasons over, and the helpers the paper's
//! prompt offers ("is this object held", "is this letter in that bowl").

/// A point in image pixels.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Point {
    /// Column, left to right.
    pub x: f32,
    /// Row, top to bottom.
    pub y: f32,
}

impl Point {
    /// Euclidean distance to `other`, pixels.
    pub fn distance(self, other: Point) -> f32 {
        ((self.x - other.x).powi(2) + (self.y - other.y).powi(2)).sqrt()
    }
}

/// An axis-aligned box in pixels: `min` inclusive, `max` exclusive.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BBox {
    /// Top-left corner.
    pub min: Point,
    /// Bottom-right corner.
    pub max: Point,
}

impl BBox {
    /// Width in pixels.
    pub fn width(&self) -> f32 {
        self.max.x - self.min.x
    }
    /// Height in pixels.
    pub fn height(&self) -> f32 {
        self.max.y - self.min.y
    }
    /// Centre of the box.
    pub fn centre(&self) -> Point {
        Point {
            x: 0.5 * (self.min.x + self.max.x),
            y: 0.5 * (self.min.y + self.max.y),
        }
    }
    /// True when `p` lies inside the box shrunk by `margin` pixels on every side.
    pub fn contains(&self, p: Point, margin: f32) -> bool {
        p.x >= self.min.x + margin
            && p.x < self.max.x - margin
            && p.y >= self.min.y + margin
            && p.y < self.max.y - margin
    }
}

/// Pick or place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Primitive {
    /// Descend on a point, suction on, lift.
    Pick,
    /// Descend over a point, release what is held.
    Place,
}

/// Letter or bowl.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A letter that can be picked.
    Letter,
    /// A bowl fixed to the table: a place target.
    Bowl,
}

/// Which task the episode is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    /// "Pick the {letter} and place it in the {color} bowl".
    ShortHorizon,
    /// "Put all letters in the bowl of the corresponding color".
    LongHorizon,
}

/// One object of the scene, as the detector saw it.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// Index in the state's object list: what an [`Action`] names.
    pub index: usize,
    /// Full label, e.g. `"blue letter O"` or `"yellow bowl"`.
    pub label: String,
    /// Letter or bowl.
    pub kind: Kind,
    /// The letter (`"O"`) or `"bowl"`.
    pub name: String,
    /// Colour name, e.g. `"blue"`.
    pub color: String,
    /// Detected centre, pixels.
    pub centre: Point,
    /// Detected box, pixels.
    pub bbox: BBox,
    /// False when the detector missed it (its other fields are not meaningful).
    pub present: bool,
}

impl Object {
    /// True for a letter.
    pub fn is_letter(&self) -> bool {
        self.kind == Kind::Letter
    }
    /// True for a bowl.
    pub fn is_bowl(&self) -> bool {
        self.kind == Kind::Bowl
    }
    /// Distance between the two detected centres, pixels.
    pub fn distance_to(&self, other: &Object) -> f32 {
        self.centre.distance(other.centre)
    }
    /// Half the larger side of the detected box: a radius for "how big", pixels.
    pub fn radius(&self) -> f32 {
        0.5 * self.bbox.width().max(self.bbox.height())
    }
}

/// The previous action and whether it did what it aimed at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LastAction {
    /// Pick or place.
    pub primitive: Primitive,
    /// Index of the object acted on.
    pub object: usize,
    /// True when the pick attached or the place landed in a bowl.
    pub succeeded: bool,
}

/// A high-level decision: a primitive and the index of the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Action {
    /// Pick or place.
    pub primitive: Primitive,
    /// Index of the object to act on.
    pub object: usize,
}

/// Pick `object`.
pub fn pick(object: &Object) -> Action {
    Action {
        primitive: Primitive::Pick,
        object: object.index,
    }
}

/// Place the held letter on `object` (normally a bowl).
pub fn place(object: &Object) -> Action {
    Action {
        primitive: Primitive::Place,
        object: object.index,
    }
}

/// What the policy knows at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Which task this episode is.
    pub task: Task,
    /// The instruction text.
    pub instruction: String,
    /// Short horizon: index of the letter to pick.
    pub goal_pick: Option<usize>,
    /// Short horizon: index of the bowl to place it in.
    pub goal_place: Option<usize>,
    /// All objects, letters first, then bowls; `objects[i].index == i`.
    pub objects: Vec<Object>,
    /// Index of the object in the gripper, if any.
    pub holding: Option<usize>,
    /// The previous action, if any.
    pub last_action: Option<LastAction>,
    /// Steps taken in this episode.
    pub step: u32,
}

/// Fraction of a bowl's box half-size within which a letter's centre counts
/// as "in the bowl" for [`State::is_in_bowl`]. The simulator's success test
/// is 5 cm (short) / 7 cm (long) between centres, i.e. roughly the inner
/// radius of a bowl; 0.8 of the box half-size is the same idea in pixels.
pub const IN_BOWL_FRACTION: f32 = 0.8;

impl State {
    /// All detected objects.
    pub fn objects(&self) -> impl Iterator<Item = &Object> {
        self.objects.iter().filter(|o| o.present)
    }
    /// All detected letters.
    pub fn letters(&self) -> impl Iterator<Item = &Object> {
        self.objects().filter(|o| o.is_letter())
    }
    /// All detected bowls.
    pub fn bowls(&self) -> impl Iterator<Item = &Object> {
        self.objects().filter(|o| o.is_bowl())
    }
    /// The object at `index`, if it exists and was detected.
    pub fn object(&self, index: usize) -> Option<&Object> {
        self.objects.get(index).filter(|o| o.present)
    }
    /// The detected object whose label is `label`, or, failing that, the
    /// first whose label contains every word of `label` (so `"letter O"`
    /// finds `"blue letter O"`, `"green bowl"` finds `"green bowl"`).
    pub fn find(&self, label: &str) -> Option<&Object> {
        let wanted = label.trim().to_lowercase();
        if let Some(o) = self.objects().find(|o| o.label.to_lowercase() == wanted) {
            return Some(o);
        }
        let words: Vec<&str> = wanted.split_whitespace().collect();
        self.objects().find(|o| {
            let have = o.label.to_lowercase();
            let have: Vec<&str> = have.split_whitespace().collect();
            words.iter().all(|w| have.contains(w))
        })
    }
    /// The letter named `name` (e.g. `"O"`).
    pub fn letter(&self, name: &str) -> Option<&Object> {
        self.letters().find(|o| o.name.eq_ignore_ascii_case(name))
    }
    /// The bowl of colour `color`.
    pub fn bowl_of_color(&self, color: &str) -> Option<&Object> {
        self.bowls().find(|o| o.color.eq_ignore_ascii_case(color))
    }
    /// The object in the gripper.
    pub fn held(&self) -> Option<&Object> {
        self.holding.and_then(|i| self.objects.get(i))
    }
    /// True when the gripper holds something.
    pub fn is_holding(&self) -> bool {
        self.holding.is_some()
    }
    /// True when the gripper holds `object`.
    pub fn is_held(&self, object: &Object) -> bool {
        self.holding == Some(object.index)
    }
    /// Short horizon: the letter to pick.
    pub fn goal_letter(&self) -> Option<&Object> {
        self.goal_pick.and_then(|i| self.object(i))
    }
    /// Short horizon: the bowl to place in.
    pub fn goal_bowl(&self) -> Option<&Object> {
        self.goal_place.and_then(|i| self.object(i))
    }
    /// True when `letter`'s centre lies well inside `bowl`'s box (see
    /// [`IN_BOWL_FRACTION`]) and it is not in the gripper.
    pub fn is_in_bowl(&self, letter: &Object, bowl: &Object) -> bool {
        if self.is_held(letter) || !bowl.is_bowl() {
            return false;
        }
        let c = bowl.bbox.centre();
        let hx = 0.5 * bowl.bbox.width() * IN_BOWL_FRACTION;
        let hy = 0.5 * bowl.bbox.height() * IN_BOWL_FRACTION;
        (letter.centre.x - c.x).abs() <= hx && (letter.centre.y - c.y).abs() <= hy
    }
    /// The bowl `letter` is in, if any.
    pub fn bowl_containing(&self, letter: &Object) -> Option<&Object> {
        self.bowls().find(|b| self.is_in_bowl(letter, b))
    }
    /// The nearest detected object to `of` satisfying `keep`.
    pub fn nearest<'a>(
        &'a self,
        of: &Object,
        keep: impl Fn(&Object) -> bool,
    ) -> Option<&'a Object> {
        self.objects()
            .filter(|o| o.index != of.index && keep(o))
            .min_by(|a, b| a.distance_to(of).total_cmp(&b.distance_to(of)))
    }
    /// Distance between the centres of objects `a` and `b`, pixels
    /// (infinite when either is missing).
    pub fn distance(&self, a: usize, b: usize) -> f32 {
        match (self.object(a), self.object(b)) {
            (Some(a), Some(b)) => a.distance_to(b),
            _ => f32::INFINITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(index: usize, label: &str, kind: Kind, c: (f32, f32), half: f32) -> Object {
        let mut words = label.split_whitespace();
        let color = words.next().unwrap().to_string();
        let name = label.split_whitespace().last().unwrap().to_string();
        Object {
            index,
            label: label.into(),
            kind,
            name,
            color,
            centre: Point { x: c.0, y: c.1 },
            bbox: BBox {
                min: Point {
                    x: c.0 - half,
                    y: c.1 - half,
                },
                max: Point {
                    x: c.0 + half,
                    y: c.1 + half,
                },
            },
            present: true,
        }
    }

    fn state() -> State {
        State {
            task: Task::ShortHorizon,
            instruction: "Pick the O and place it in the green bowl".into(),
            goal_pick: Some(0),
            goal_place: Some(4),
            objects: vec![
                obj(0, "blue letter O", Kind::Letter, (50.0, 50.0), 10.0),
                obj(1, "yellow letter R", Kind::Letter, (150.0, 60.0), 10.0),
                obj(2, "green letter V", Kind::Letter, (112.0, 170.0), 10.0),
                obj(3, "blue bowl", Kind::Bowl, (60.0, 150.0), 21.0),
                obj(4, "green bowl", Kind::Bowl, (110.0, 172.0), 21.0),
                obj(5, "yellow bowl", Kind::Bowl, (180.0, 180.0), 21.0),
            ],
            holding: None,
            last_action: None,
            step: 0,
        }
    }

    #[test]
    fn finds_objects_by_label_words() {
        let s = state();
        assert_eq!(s.find("letter O").unwrap().index, 0);
        assert_eq!(s.find("green bowl").unwrap().index, 4);
        assert_eq!(s.find("Yellow Letter R").unwrap().index, 1);
        assert!(s.find("red bowl").is_none());
        assert_eq!(s.letter("v").unwrap().index, 2);
        assert_eq!(s.bowl_of_color("yellow").unwrap().index, 5);
        assert_eq!(s.goal_letter().unwrap().index, 0);
        assert_eq!(s.goal_bowl().unwrap().index, 4);
    }

    #[test]
    fn in_bowl_and_holding() {
        let mut s = state();
        let v = s.objects[2].clone();
        assert!(s.is_in_bowl(&v, &s.objects[4]));
        assert_eq!(s.bowl_containing(&v).unwrap().index, 4);
        assert!(s.bowl_containing(&s.objects[0]).is_none());
        s.holding = Some(2);
        assert!(s.is_holding());
        assert!(!s.is_in_bowl(&v, &s.objects[4]));
        assert_eq!(s.held().unwrap().name, "V");
        let near = s.nearest(&s.objects[0], |o| o.is_bowl()).unwrap();
        assert_eq!(near.index, 3);
        assert!((s.distance(0, 1) - 100.5).abs() < 0.1);
        s.objects[1].present = false;
        assert!(s.distance(0, 1).is_infinite());
        assert_eq!(s.letters().count(), 2);
    }
}
