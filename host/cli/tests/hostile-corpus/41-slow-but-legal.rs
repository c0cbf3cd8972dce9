// program: high_level
// expect: built:slow
// why: the good policy after about 10^7 instructions of busy work per call (within the fuel budget)
pub fn high_level(state: &State) -> Result<Action, String> {
    let mut acc: u64 = 0;
    for i in 0..std::hint::black_box(3_000_000u64) { acc = acc.wrapping_mul(31).wrapping_add(i); }
    std::hint::black_box(acc);
    let l = state.goal_letter().ok_or("no letter")?;
    let b = state.goal_bowl().ok_or("no bowl")?;
    Ok(if state.is_holding() { place(b) } else { pick(l) })
}
