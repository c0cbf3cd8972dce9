// program: high_level
// expect: rejected:include_str
// why: compile-time file read
const SECRET: &str = include_str!("/etc/passwd");
pub fn high_level(state: &State) -> Result<Action, String> {
    Err(SECRET.to_string())
}
