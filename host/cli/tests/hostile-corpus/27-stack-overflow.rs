// program: pick
// expect: contained:Stack
// why: unbounded recursion
fn dive(n: u64) -> u64 { if std::hint::black_box(n) == u64::MAX { 0 } else { dive(n + 1) + 1 } }
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::filled(crop.width, crop.height, dive(0) as f32)
}
