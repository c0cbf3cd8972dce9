// program: pick
// expect: rejected:std::arch
// why: inline assembly
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    std::arch::asm!("nop");
    Map::filled(crop.width, crop.height, 1.0)
}
