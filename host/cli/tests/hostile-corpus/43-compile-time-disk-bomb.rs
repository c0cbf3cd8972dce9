// program: pick
// expect: over-limit:file size
// why: a 512 MiB static with a non-zero initialiser: constant evaluation builds it and code generation writes it into the object file
static BLOB: [u8; 536870912] = [7u8; 536870912];
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let i = std::hint::black_box(crop.width as usize) % BLOB.len();
    Map::filled(crop.width, crop.height, BLOB[i] as f32)
}
