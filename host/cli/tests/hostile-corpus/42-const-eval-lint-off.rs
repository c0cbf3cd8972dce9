// program: place
// expect: rejected:long_running_const_eval
// why: turns off the compiler's guard, so a const loop would spin until the build timeout
#![allow(long_running_const_eval)]
const SPIN: u64 = { let mut i: u64 = 0; loop { i = i.wrapping_add(1); if i == 0 { break; } } i };
pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::filled(crop.width, crop.height, SPIN as f32)
}
