//! The API that LLM-written exploration policies are written against, in
//! the spirit of Code-as-Policies: a handful of plain types and helpers.
//!
//! A generated policy is three functions (the template crate calls them):
//!
//! ```ignore
//! use explorllm_policy_sdk::prelude::*;
//!
//! /// High level: which primitive, on which object.
//! pub fn high_level(state: &State) -> Result<Action, String>;
//! /// Low level, pick: where on the chosen letter's crop to put the suction cup.
//! pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map;
//! /// Low level, place: where on the chosen bowl's crop to release the held letter.
//! pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map;
//! ```
//!
//! The host samples the action's offset from the returned [`Map`] (values
//! need not be normalised; they must be finite and not negative, and not
//! all zero), so a map says "good places", not "the one place".
//!
//! Coordinates are image pixels of the top-down camera: `x` is the column
//! (left to right), `y` the row (top to bottom). In a [`Crop`] the object's
//! detected centre is at `(width / 2, height / 2)`. Heights are metres
//! above the table.

#![forbid(unsafe_code)]

pub mod image;
pub mod state;

pub use image::{Crop, Map, Mask};
pub use state::{Action, BBox, Kind, LastAction, Object, Point, Primitive, State, Task};

/// Everything a generated policy needs, in one `use`.
pub mod prelude {
    pub use crate::image::{Crop, Map, Mask};
    pub use crate::state::{
        Action, BBox, Kind, LastAction, Object, Point, Primitive, State, Task, pick, place,
    };
}
