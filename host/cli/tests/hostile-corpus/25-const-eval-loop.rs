// program: place
// expect: compile-error:const
// why: an endless loop at compile time (const evaluation)
const SPIN: u64 = { let mut i: u64 = 0; loop { i = i.wrapping_add(1); if i == 0 { break; } } i };
pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::filled(crop.width, crop.height, SPIN as f32)
}
