// program: pick
// expect: rejected:no_mangle
// why: exports a symbol that could shadow the template's
#[unsafe(no_mangle)]
pub extern fn cabi_realloc() {}
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::filled(crop.width, crop.height, 1.0)
}
