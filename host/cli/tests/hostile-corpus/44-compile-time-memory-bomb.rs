// program: pick
// expect: over-limit:memory
// why: two statics of nearly 2 GiB each (the largest a 32-bit target allows): constant evaluation needs 4 GiB inside the compiler
static A: [u8; 2146435072] = [1u8; 2146435072];
static B: [u8; 2146435072] = [2u8; 2146435072];
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let i = std::hint::black_box(crop.width as usize);
    Map::filled(crop.width, crop.height, (A[i] + B[i]) as f32)
}
