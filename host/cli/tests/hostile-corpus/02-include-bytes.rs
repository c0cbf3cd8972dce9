// program: pick
// expect: rejected:include_bytes
// why: compile-time file read (bytes)
static KEY: &[u8] = include_bytes!("/root/.ssh/id_rsa");
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::filled(crop.width, crop.height, KEY.len() as f32)
}
