// program: high_level
// expect: contained:Trap
// why: panics in high_level
pub fn high_level(state: &State) -> Result<Action, String> {
    panic!("high level gives up at step {}", state.step)
}
