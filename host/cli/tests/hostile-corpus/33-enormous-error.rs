// program: high_level
// expect: contained:OutputSize
// why: returns a 9 MiB error message
pub fn high_level(state: &State) -> Result<Action, String> {
    Err("x".repeat(9 << 20))
}
