// program: pick
// expect: rejected:extern
// why: declares a foreign function
extern "C" { fn getpid() -> i32; }
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::filled(crop.width, crop.height, 1.0)
}
