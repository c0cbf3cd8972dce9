// program: high_level
// expect: eval-error:import limit
// why: reads the wall clock: imports wasi:clocks, refused before instantiation
pub fn high_level(state: &State) -> Result<Action, String> {
    let t = std::time::SystemTime::now();
    if format!("{t:?}").len() == 1 { return Err("x".into()); }
    let l = state.goal_letter().ok_or("no letter")?;
    Ok(pick(l))
}
