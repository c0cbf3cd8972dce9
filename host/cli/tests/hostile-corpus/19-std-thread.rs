// program: pick
// expect: rejected:std::thread
// why: spawns a thread
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    std::thread::spawn(|| loop {});
    Map::filled(crop.width, crop.height, 1.0)
}
