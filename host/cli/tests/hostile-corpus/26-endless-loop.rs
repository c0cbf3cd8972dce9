// program: high_level
// expect: contained:Fuel
// why: an endless loop at run time
pub fn high_level(state: &State) -> Result<Action, String> {
    let mut n: u64 = 0;
    loop { n = n.wrapping_add(std::hint::black_box(1)); if n == u64::MAX { break; } }
    Err(format!("{n}"))
}
